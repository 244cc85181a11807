import json
import math
from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from helpers import data_scenario

import relopush_env.families as families
from planner.plans import load_plan
from relopush_env.geometry import Pose
from relopush_env.witnessed import WitnessedInstance, WitnessPush, read_witnessed
from scripts.cli import main

TINY_YAML = """\
name: tiny-witnessed
purpose: evaluation
seed: 99
size: 2
n_boxes: [3, 4]
rooms: [[4.0, 5.2]]
witness: {twice: 0.5}
"""


def test_list_names_every_family_and_its_kind(capsys):
    assert main(["families", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert any(
        line.startswith("dense-20: evaluation, 100 instances, 20-20 boxes") and "witnessed" in line for line in out
    )
    assert any(line.startswith("gen-eval-20: evaluation") and line.endswith("drawn") for line in out)


def test_show_prints_settings_and_a_witnessed_familys_statistics(capsys):
    assert main(["families", "show", "dense-16", "gen-eval-8"]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert shown["dense-16"]["settings"]["witness"]["twice"] == 0.3
    stats = shown["dense-16"]["stats"]
    assert stats["instances"] == 100
    assert stats["boxes"][:2] == [16, 16]
    assert "stats" not in shown["gen-eval-8"]


def test_certify_counts_and_names_unsolvable_draws(capsys):
    assert main(["families", "certify", "gen-eval-6", "--limit", "5"]) == 0
    assert capsys.readouterr().out.splitlines() == ["gen-eval-6: 0 of the first 5 proven unsolvable"]


def test_generate_a_family_of_a_file_resumes_and_validates(tmp_path, capsys):
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY_YAML)
    out = tmp_path / "tiny.json.gz"
    args = ["families", "generate", str(config), "--out", str(out), "--work", str(tmp_path / "work"), "--no-progress"]
    assert main(args) == 0
    assert capsys.readouterr().out.startswith(f"2 generated, 0 already done; wrote {out}")
    data = read_witnessed(out, "tiny-witnessed", "mushr")
    assert [i.scenario.name for i in data.instances] == ["tiny-witnessed#0", "tiny-witnessed#1"]
    assert sorted(p.name for p in (tmp_path / "work" / "tiny-witnessed").iterdir()) == ["0.json", "1.json"]
    assert main(args) == 0
    assert capsys.readouterr().out.startswith("0 generated, 2 already done")
    assert read_witnessed(out, "tiny-witnessed", "mushr") == data


def test_generate_refuses_drawn_families_and_unshipped_files_without_out(tmp_path, capsys):
    assert main(["families", "generate", "gen-eval-8", "--work", str(tmp_path)]) == 2
    assert "gen-eval-8: not a witnessed family" in capsys.readouterr().err
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY_YAML)
    assert main(["families", "generate", str(config), "--work", str(tmp_path)]) == 2
    assert "a family of a file is not shipped: name the file to write with --out" in capsys.readouterr().err


def _pair_witness() -> WitnessedInstance:
    sc = data_scenario("witness_pair")
    pushes = (WitnessPush(0, 1, 2.0, 3.0, math.pi / 2, False), WitnessPush(1, 0, 2.6, 2.0, 0.0, True))
    return WitnessedInstance(sc, pushes, 0, 0.0)


@pytest.fixture
def pair_is_witnessed(monkeypatch):
    """Make tests/data/witness_pair.json a witnessed instance (as if it came from a family file)."""
    instance = _pair_witness()
    monkeypatch.setattr(families, "witness_of", lambda sc: instance if sc.name == instance.scenario.name else None)
    return instance


def test_check_rebuilds_validates_and_writes_witnesses(tmp_path, capsys, pair_is_witnessed):
    target = str(Path(__file__).resolve().parents[1] / "data" / "witness_pair.json")
    assert main(["scenario", "check", target, "--witness-out", str(tmp_path / "w")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(
        "witness-pair: witness of 2 pushes (boxes pushed 2 once; 1 pushes made possible by earlier moves): "
        "valid: 4 steps, "
    )
    assert out[1].endswith("1 scenario(s) loaded, 0 invalid, 0 proven unsolvable; 1 witness(es) rebuilt, 1 valid")
    plan = load_plan(tmp_path / "w" / "witness-pair.json")
    assert plan.planner == "witness"
    assert plan.success
    assert main(["scenario", "check", "-q", "--no-witness", target]) == 0
    assert capsys.readouterr().out == ""


def test_check_reports_a_witness_that_does_not_reach_the_goals(monkeypatch, capsys):
    good = _pair_witness()
    sc = good.scenario
    moved = replace(sc, goals=(sc.goals[0], replace(sc.goals[1], pose=Pose(2.5, 2.0, 0.0))))
    bad = replace(good, scenario=moved)
    monkeypatch.setattr(families, "witness_of", lambda s: bad)
    path = Path(__file__).resolve().parents[1] / "data" / "witness_pair.json"
    data = json.loads(path.read_text())
    data["goals"][1]["pose"][0] = 2.5
    target = Path("moved.json")
    target.write_text(json.dumps(data))
    assert main(["scenario", "check", "-q", str(target)]) == 1
    out = capsys.readouterr().out
    assert "INVALID" in out
    assert "end-goal" in out


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dense-16", "dense-20", "dense-24", "dense-train"])
def test_every_shipped_witness_validates(name, capsys):
    assert main(["scenario", "check", "-q", name]) == 0, capsys.readouterr().out
