import json
from pathlib import Path

from scripts.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"


def test_check_valid_family(capsys):
    assert main(["scenario", "check", "boss-8", "boss-13#0:3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "boss-8: 100 scenario(s) loaded, 0 invalid, 0 proven unsolvable",
        "boss-13#0:3: 3 scenario(s) loaded, 0 invalid, 0 proven unsolvable",
    ]


def test_check_names_invalid_published_instances(capsys):
    assert main(["scenario", "check", "icra-2#0:2"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("icra-2#0: goal of 'b1' is partly outside the workspace (by ")
    assert out[-1] == "icra-2#0:2: 2 scenario(s) loaded, 2 invalid, 0 proven unsolvable"


def test_check_malformed_files_one_line_each(tmp_path, capsys):
    bad_json = tmp_path / "bad.json"
    bad_json.write_text('{"name": ')
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("objects: [\n")
    bad_txt = tmp_path / "bad.txt"
    bad_txt.write_text("mo:b1,1,2,0,4!robot:0,0\n")
    unknown = tmp_path / "unknown.json"
    data = json.loads((DATA / "one_box.json").read_text())
    data["objects"][0]["colour"] = "red"
    unknown.write_text(json.dumps(data))
    targets = [str(p) for p in (bad_json, bad_yaml, bad_txt, unknown)] + ["nowhere.json", "boss-99"]
    assert main(["scenario", "check", "-q", *targets]) == 1
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(targets)
    assert "invalid JSON at line 1" in out[0]
    assert "invalid YAML" in out[1]
    assert "section" in out[2] or "expected" in out[2]
    assert "unknown key 'colour'" in out[3]
    assert "no such file" in out[4]
    assert "unknown scenario target 'boss-99'" in out[5]
    assert all("Traceback" not in line for line in out)


def test_show_writes_png(tmp_path, capsys):
    out = tmp_path / "s.png"
    assert main(["scenario", "show", "boss-13#7", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out


def test_show_bad_target_is_one_line_error(tmp_path, capsys):
    assert main(["scenario", "show", "boss-8", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["relopush: error: boss-8: names 100 scenarios; select one with #i"]


def test_check_of_selections_naming_nothing_fails(tmp_path, capsys):
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    assert main(["scenario", "check", str(empty), "boss-8#-1", "boss-8#5:2", "gen-eval-8#0:0"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out == [
        f"{empty}: error: {empty}: holds no instance (the file is empty)",
        "boss-8#-1: error: boss-8#-1: no instance #-1 (there are 100, #0 to #99)",
        "boss-8#5:2: error: boss-8#5:2: the selection would name no instance (there are 100, #0 to #99)",
        "gen-eval-8#0:0: error: gen-eval-8#0:0: the selection would name no instance (there are 1000, #0 to #999)",
    ]


def test_check_reports_instances_proven_unsolvable(capsys):
    targets = [str(DATA / f"{n}.json") for n in ("unsolvable_goal_corner", "near_corner")]
    assert main(["scenario", "check", *targets]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("unsolvable-goal-corner: unsolvable: b1 cannot end a push at its goal")
    assert out[1].endswith("unsolvable_goal_corner.json: 1 scenario(s) loaded, 0 invalid, 1 proven unsolvable")
    assert out[2].endswith("near_corner.json: 1 scenario(s) loaded, 0 invalid, 0 proven unsolvable")
