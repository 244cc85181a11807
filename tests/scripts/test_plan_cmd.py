"""relopush plan: a flag the planner would ignore is refused, a scorer that cannot load is one line."""

import pytest
from helpers import DATA

from scripts.cli import main

STRAIGHT = str(DATA / "straight_push.json")


def test_a_scorer_for_a_planner_without_one_is_refused(tmp_path, capsys):
    (tmp_path / "scorer").mkdir()
    assert main(["plan", STRAIGHT, "--planner", "boss", "--scorer", str(tmp_path / "scorer"), "--out", "p.json"]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"relopush: error: --scorer {tmp_path / 'scorer'}: not used by boss (a learned scorer orders the search of "
        "lazy: learned planners, such as boss-learned)\n"
    )
    assert not (tmp_path / "p.json").exists()


def test_a_corrupt_scorer_is_one_line(tmp_path, capsys):
    pytest.importorskip("torch")
    import shutil

    from agents.learning.scorer import default_model_dir

    shutil.copytree(default_model_dir(), tmp_path / "scorer")
    (tmp_path / "scorer" / "scorer.pt").write_bytes(b"\x00" * 64)
    argv = ["plan", STRAIGHT, "--planner", "boss-learned", "--scorer", str(tmp_path / "scorer"), "--out", "p.json"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"relopush: error: {tmp_path / 'scorer' / 'scorer.pt'}: unreadable learned scorer: ")
    assert err.count("\n") == 1
