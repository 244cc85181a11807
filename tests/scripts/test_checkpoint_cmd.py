"""``relopush checkpoint``: list, export, record and replace from the command line; bad input in one line."""

import json

import pytest

from scripts.cli import main

pytest.importorskip("stable_baselines3")

from agents.learning import checkpoints

TRAIN = ["--kind", "sac", "--description", "A tiny SAC.", "--command", "relopush train-sac --steps 10",
         "--wall-s", "2", "--cpu-s", "1", "--machine", "a test machine"]  # fmt: skip


def test_replace_exports_evaluates_and_records_in_one_command(tiny_sac_run, package, tmp_path, capsys):
    split = tmp_path / "three.yaml"
    split.write_text(json.dumps({"name": "three", "level": "low", "description": "Three seeds.",
                                 "seeds": {"first": 2_000_000, "count": 3}}))  # fmt: skip
    assert main(["checkpoint", "list"]) == 0
    assert capsys.readouterr().out == ""
    args = ["checkpoint", "replace", "tiny-sac", "--model", str(tiny_sac_run), *TRAIN, "--split", str(split),
            "--evaluation", str(tmp_path / "eval"), "--reference", "straight", "--units", "2"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "policy.pt" in out
    assert "tiny-sac: " in out
    found = checkpoints.read_checkpoint(package / "tiny-sac")
    evaluation = found.evaluation
    assert evaluation["command"] == (f"relopush evaluate --split {split} --agents straight,tiny-sac --reference "
                                     f"straight --jobs 1 --out {tmp_path / 'eval'}")  # fmt: skip
    assert (evaluation["units"], len(evaluation["recorded"]), evaluation["paired"]["reference"]) == (3, 2, "straight")
    assert main(["checkpoint", "list"]) == 0
    assert capsys.readouterr().out.split()[:2] == ["tiny-sac", "SAC"]
    # Replaced again from the same folder: the same weights, so the rows resume and the record is the same.
    assert main(args) == 0
    assert checkpoints.read_checkpoint(package / "tiny-sac").evaluation == evaluation


def test_bad_input_is_one_line(tiny_sac_run, package, tmp_path, capsys):
    replace = ["checkpoint", "replace", "--model", str(tiny_sac_run), *TRAIN, "--evaluation", str(tmp_path / "e")]
    assert main([*replace, "Bad_Name", "--split", "push-one"]) != 0
    assert "Bad_Name: a checkpoint's name is lower-case letters" in capsys.readouterr().err
    assert main([*replace, "tiny", "--split", "rooms-6-8"]) != 0
    assert "--split rooms-6-8: not a low-level split (a SAC + HER checkpoint)" in capsys.readouterr().err
    assert not list(package.iterdir())
    export = ["checkpoint", "export", "--model", str(tiny_sac_run), *TRAIN, "--out", str(tmp_path / "x"), "--wall-s",
              "3"]  # fmt: skip
    assert main(export) != 0
    assert "give one --wall-s and one --cpu-s per --command (1 commands, 2 and 1 times)" in capsys.readouterr().err
