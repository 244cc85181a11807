"""Every output of every command is checked before the work, and no file system error is a traceback."""

import errno
import os
import stat
import tempfile

import pytest
from helpers import DATA

from scripts.cli import main

STRAIGHT = str(DATA / "straight_push.json")


@pytest.fixture(scope="module")
def plan_json(tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    assert main(["plan", STRAIGHT, "--out", str(path)]) == 0
    return str(path)


@pytest.fixture
def specials(tmp_path):
    """A symbolic link to a file, a FIFO and a folder, each refused as an output."""
    target = tmp_path / "target"
    target.write_text("keep")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    (tmp_path / "folder").mkdir()
    return tmp_path, target


def _special(tmp_path, kind, suffix):
    """A special file named with ``suffix``: a symlink to ``target``, a FIFO, or a folder."""
    path = tmp_path / f"{kind}{suffix}"
    if kind == "link":
        path.symlink_to(tmp_path / "target")
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    return path


KINDS = {"link": "is a symbolic link", "fifo": "is not a regular file", "folder": "is a directory"}


def _refused(capsys, path, what):
    """One line on stderr naming the path, and nothing done (no line on stdout)."""
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith(f"relopush: error: {path}: "), captured.err
    assert what in captured.err
    assert captured.out == ""


def _untouched(tmp_path, path, kind):
    assert (tmp_path / "target").read_text() == "keep"
    if kind == "link":
        assert path.is_symlink()
    elif kind == "fifo":
        assert stat.S_ISFIFO(path.lstat().st_mode)
    else:
        assert path.is_dir()


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_plan_outputs(specials, capsys, kind):
    tmp_path, _ = specials
    for flag, suffix in (("--out", ".json"), ("--png", ".png")):
        outs = {"--out": tmp_path / "p.json", "--png": tmp_path / "p.png"}
        outs[flag] = path = _special(tmp_path, kind, suffix)
        assert main(["plan", STRAIGHT, "--out", str(outs["--out"]), "--png", str(outs["--png"])]) == 2
        _refused(capsys, path, KINDS[kind])
        _untouched(tmp_path, path, kind)
    assert not (tmp_path / "p.json").exists()
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_scenario_show_output(specials, capsys, kind):
    tmp_path, _ = specials
    path = _special(tmp_path, kind, ".png")
    assert main(["scenario", "show", STRAIGHT, "--out", str(path)]) == 2
    _refused(capsys, path, KINDS[kind])
    _untouched(tmp_path, path, kind)


@pytest.mark.parametrize(
    "command", [["scenario", "show", STRAIGHT, "--out"], ["plan", STRAIGHT, "--out", "p.json", "--png"]]
)
def test_unsupported_picture_suffixes_are_refused_by_the_parser(tmp_path, capsys, command):
    with pytest.raises(SystemExit) as info:
        main([*command, str(tmp_path / "picture.txt")])
    assert info.value.code == 2
    assert "expected a .png, .pdf or .svg file name, got" in capsys.readouterr().err
    assert not (tmp_path / "picture.txt").exists()


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_validate_picture(specials, capsys, plan_json, kind):
    tmp_path, _ = specials
    path = _special(tmp_path, kind, ".png")
    assert main(["validate", STRAIGHT, plan_json, "--png", str(path)]) == 2
    _refused(capsys, path, KINDS[kind])
    _untouched(tmp_path, path, kind)


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("flag", ["--gif", "--mp4"])
def test_execute_animations_are_checked_before_the_episode(specials, capsys, plan_json, kind, flag):
    tmp_path, _ = specials
    path = _special(tmp_path, kind, "." + flag[2:])
    assert main(["execute", STRAIGHT, plan_json, flag, str(path)]) == 2
    _refused(capsys, path, KINDS[kind])
    _untouched(tmp_path, path, kind)


@pytest.mark.parametrize("name", ["plan.json", "plan.png", "episode.gif"])
def test_demo_outputs_are_checked_before_planning(tmp_path, capsys, name):
    out = tmp_path / "demo"
    out.mkdir()
    fifo = out / name
    os.mkfifo(fifo)
    assert main(["demo", "--scenario", STRAIGHT, "--out", str(out)]) == 2
    _refused(capsys, fifo, "is not a regular file")
    assert sorted(p.name for p in out.iterdir()) == [name]


def test_a_parent_that_cannot_be_a_folder_is_refused_before_the_work(tmp_path, capsys):
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    out = plain / "sub" / "plan.json"
    assert main(["plan", STRAIGHT, "--out", str(out)]) == 2
    _refused(capsys, out, f"{plain} is not a folder")
    assert main(["demo", "--scenario", STRAIGHT, "--out", str(plain)]) == 2
    _refused(capsys, plain / "plan.json", f"{plain} is not a folder")
    assert plain.read_text() == "x"


@pytest.mark.parametrize(
    ("target", "error"),
    [
        ("replace", OSError(errno.ENOSPC, "No space left on device")),
        ("mkstemp", PermissionError(errno.EACCES, "Permission denied")),
        ("fsync", OSError(errno.EROFS, "Read-only file system")),
    ],
)
def test_file_system_refusals_are_one_line(tmp_path, capsys, monkeypatch, target, error):
    def refuse(*args, **kwargs):
        raise error

    monkeypatch.setattr(tempfile if target == "mkstemp" else os, target, refuse)
    out = tmp_path / "s.png"
    assert main(["scenario", "show", STRAIGHT, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"relopush: error: {out}: cannot write: {error.strerror}\n"
    assert not out.exists()


def test_other_os_errors_are_one_line_naming_the_file(capsys, monkeypatch, tmp_path):
    import relopush_env.render

    def refuse(scenario, path):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(relopush_env.render, "save_scenario_picture", refuse)
    out = tmp_path / "s.png"
    assert main(["scenario", "show", STRAIGHT, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"relopush: error: {out}: Permission denied\n"
