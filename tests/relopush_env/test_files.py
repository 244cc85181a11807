import os
import stat

import pytest

from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_bytes, atomic_write_text, exclusive


def test_atomic_write_creates_parents_and_replaces(tmp_path):
    p = tmp_path / "a" / "b" / "out.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [x.name for x in p.parent.iterdir()] == ["out.txt"]


def test_atomic_write_respects_umask(tmp_path):
    old = os.umask(0o022)
    try:
        p = atomic_write_bytes(tmp_path / "x.bin", b"\x00")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_failed_write_leaves_no_temporary(tmp_path, monkeypatch):
    p = tmp_path / "keep.txt"
    atomic_write_text(p, "original")

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_text(p, "new")
    assert p.read_text() == "original"
    assert [x.name for x in tmp_path.iterdir()] == ["keep.txt"]


def test_exclusive_refuses_a_second_holder_and_releases(tmp_path):
    import subprocess
    import sys

    table = tmp_path / "results.csv"
    with exclusive(table):
        # Another process (flock locks are per open file, so a second process is the real case).
        code = (
            "import sys; from relopush_env.files import exclusive; from relopush_env.errors import RelopushError\n"
            "try:\n    exclusive(sys.argv[1]).__enter__()\nexcept RelopushError as e:\n    print(e); sys.exit(3)\n"
        )
        res = subprocess.run([sys.executable, "-c", code, str(table)], capture_output=True, text=True, check=False)
        assert res.returncode == 3
        assert "being written by another run" in res.stdout
        assert str(table) in res.stdout
    with exclusive(table):
        pass
    # Two open files of the lock in one process conflict too.
    with pytest.raises(RelopushError), exclusive(table), exclusive(table):
        pass
