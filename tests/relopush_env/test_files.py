import errno
import os
import stat
import tempfile

import pytest

from relopush_env.errors import RelopushError
from relopush_env.files import (
    OutputError,
    atomic_write_bytes,
    atomic_write_text,
    check_output_file,
    exclusive,
    prepare_dir,
)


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
    with pytest.raises(OutputError) as info:
        atomic_write_text(p, "new")
    assert str(info.value) == f"{p}: cannot write: disk full"
    assert isinstance(info.value, OSError)  # what it reports, for callers that catch OSError
    assert p.read_text() == "original"
    assert [x.name for x in tmp_path.iterdir()] == ["keep.txt"]


@pytest.mark.parametrize(
    ("where", "error"),
    [
        ("mkstemp", PermissionError(errno.EACCES, "Permission denied")),  # a read-only folder, for root too
        ("fsync", OSError(errno.ENOSPC, "No space left on device")),
        ("fsync", OSError(errno.EROFS, "Read-only file system")),
    ],
)
def test_file_system_refusals_are_one_line_naming_the_path(tmp_path, monkeypatch, where, error):
    p = tmp_path / "out.json"
    p.write_text("original")

    def refuse(*args, **kwargs):
        raise error

    monkeypatch.setattr(tempfile if where == "mkstemp" else os, where, refuse)
    with pytest.raises(OutputError) as info:
        atomic_write_text(p, "new")
    assert str(info.value) == f"{p}: cannot write: {error.strerror}"
    assert p.read_text() == "original"
    assert [x.name for x in tmp_path.iterdir()] == ["out.json"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders (simulated above)")
def test_read_only_folder_is_refused_before_writing(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(RelopushError, match=r"ro/out\.json: the folder .*ro is not writable"):
            check_output_file(folder / "out.json")
        with pytest.raises(RelopushError, match="cannot write"):
            atomic_write_text(folder / "sub" / "out.json", "x")
    finally:
        folder.chmod(0o755)


def test_special_files_are_never_replaced(tmp_path):
    target = tmp_path / "target.txt"
    target.write_text("keep")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    fifo = tmp_path / "fifo.txt"
    os.mkfifo(fifo)
    for path, what in ((link, "is a symbolic link"), (fifo, "is not a regular file"), (tmp_path, "is a directory")):
        with pytest.raises(RelopushError, match=what):
            check_output_file(path)
        with pytest.raises(RelopushError, match=what):
            atomic_write_text(path, "new")
    assert link.is_symlink()
    assert target.read_text() == "keep"
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_parents_that_cannot_be_folders_are_refused(tmp_path):
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    with pytest.raises(RelopushError, match=r"plain\.txt/a/out\.json: .*plain\.txt is not a folder"):
        check_output_file(plain / "a" / "out.json")
    with pytest.raises(RelopushError, match=r"plain\.txt: exists and is not a folder"):
        prepare_dir(plain)
    with pytest.raises(OutputError, match=r"plain\.txt/sub: cannot create the folder: Not a directory"):
        prepare_dir(plain / "sub")
    assert plain.read_text() == "x"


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
    assert not (tmp_path / "results.csv.lock").exists()


def test_exclusive_leaves_no_lock_file_and_a_removed_lock_is_taken_anew(tmp_path, monkeypatch):
    import relopush_env.files as files

    table = tmp_path / "results.csv"
    lock = tmp_path / "results.csv.lock"
    with exclusive(table):
        assert lock.exists()
    assert not lock.exists()
    # Another run removed the lock file between our open and our flock: the file we locked is stale, so the lock is
    # taken on the new file at the path (else two runs could each hold "the" lock).
    real_same = files._same_file
    calls = []

    def stale_once(fh, path):
        calls.append(path)
        if len(calls) == 1:
            return False
        return real_same(fh, path)

    monkeypatch.setattr(files, "_same_file", stale_once)
    with exclusive(table):
        assert lock.exists()
        assert len(calls) == 2
    assert not lock.exists()


def test_a_folder_is_replaced_as_a_whole(tmp_path):
    from relopush_env.files import replaced_folder

    target = tmp_path / "model"
    target.mkdir()
    (target / "weights").write_text("old")
    (target / "extra").write_text("old")  # a file the new run does not write is not kept beside the new ones
    with replaced_folder(target, ["weights", "extra"]) as build:
        assert build.parent == tmp_path
        assert (target / "weights").read_text() == "old"  # nothing replaced until the folder is complete
        (build / "weights").write_text("new")
    assert sorted(p.name for p in target.iterdir()) == ["weights"]
    assert (target / "weights").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]


def test_a_folder_whose_writing_failed_is_left_as_it_was(tmp_path):
    from relopush_env.files import replaced_folder

    target = tmp_path / "model"
    target.mkdir()
    (target / "weights").write_text("old")

    def train_and_fail():
        with replaced_folder(target) as build:
            (build / "weights").write_text("half")
            raise ValueError("training failed")

    with pytest.raises(ValueError, match="training failed"):
        train_and_fail()
    assert (target / "weights").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]


def test_a_folder_that_cannot_be_replaced_whole_is_refused_before_the_work(tmp_path):
    from relopush_env.files import check_output_folder

    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with pytest.raises(RelopushError, match=r"link: is a symbolic link; refusing to replace it"):
        check_output_folder(tmp_path / "link")
    (tmp_path / "file").write_text("x")
    with pytest.raises(RelopushError, match=r"file: exists and is not a folder"):
        check_output_folder(tmp_path / "file")
    (real / "notes.txt").write_text("mine")
    with pytest.raises(RelopushError, match=r"notes\.txt: not one of the files this command writes \(a, b\)"):
        check_output_folder(real, ["a", "b"])
    (real / "notes.txt").unlink()
    (real / "a").symlink_to(tmp_path / "file")
    with pytest.raises(RelopushError, match=r"real/a: is a symbolic link"):
        check_output_folder(real, ["a", "b"])
    (real / "a").unlink()
    os.mkfifo(real / "b")
    with pytest.raises(RelopushError, match=r"real/b: is not a regular file"):
        check_output_folder(real, ["a", "b"])
    (real / "b").unlink()
    (real / ".a.x1y2.tmp").write_text("a write that was interrupted")
    assert check_output_folder(real, ["a", "b"]) == real
    assert check_output_folder(tmp_path / "new" / "model", ["a"]) == tmp_path / "new" / "model"
