import json
import os

import pytest
from helpers import DATA, one_box_data, one_line, write_scenario

from relopush_env.errors import ScenarioError
from relopush_env.scenario import load_scenario, load_scenarios, save_scenario


def test_json_and_yaml_round_trip(tmp_path):
    sc = load_scenario(DATA / "two_boxes.yaml")
    assert sc.ids == ("a", "b")
    assert sc.goal_of("a").pose == (0.6, 4.6, 0.0)  # goals are stored in object order
    assert sc.box("b").size == (0.2, 0.15)
    for suffix in (".json", ".yaml"):
        path = save_scenario(sc, tmp_path / f"out{suffix}")
        assert load_scenario(path) == sc
    one = load_scenario(DATA / "one_box.json")
    assert one.name == "one-box"
    assert one.is_valid


def test_syntax_errors_have_line_and_column(tmp_path):
    with pytest.raises(ScenarioError, match=r"invalid JSON at line 2, column \d+"):
        load_scenario(write_scenario(tmp_path, '{"name": "x",\n "workspace": }'))
    with pytest.raises(ScenarioError, match=r"invalid YAML at line \d+, column \d+"):
        load_scenario(write_scenario(tmp_path, "name: [x\nrobot: {", "s.yaml"))
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.json")
    with pytest.raises(ScenarioError, match="drop the #selector"):
        load_scenario(f"{DATA / 'one_box.json'}#2")


# --------------------------------------------------------------------------------------------------- hostile input


def test_deep_nesting_and_bad_encodings_are_one_line(tmp_path):
    deep = "[" * 100_000 + "]" * 100_000
    for name in ("deep.json", "deep.yaml"):
        path = write_scenario(tmp_path, deep, name)
        with pytest.raises(ScenarioError, match="nested too deeply") as info:
            load_scenario(path)
        assert one_line(info).startswith(f"{path}: invalid ")
    # Nesting the parser accepts is then refused by the model, naming the field (and shown shortened).
    data = one_box_data()
    data["objects"][0]["pose"] = json.loads("[" * 500 + "]" * 500)
    with pytest.raises(ScenarioError, match=r"objects\[0\]\.pose: expected a list of 3 numbers, got 1: \[\[\[\["):
        load_scenario(write_scenario(tmp_path, data))
    latin = tmp_path / "latin.yaml"
    latin.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"latin\.yaml: not UTF-8 text: byte 0xe9 at position 9$"):
        load_scenario(latin)
    with pytest.raises(ScenarioError, match=r"latin\.txt: not UTF-8 text"):
        load_scenarios(str(latin.rename(tmp_path / "latin.txt")))


def test_inputs_that_are_not_regular_files_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)  # reading it would wait for a writer forever
    with pytest.raises(ScenarioError, match=r"pipe\.json: is not a regular file"):
        load_scenario(fifo)
    folder = tmp_path / "dir.json"
    folder.mkdir()
    with pytest.raises(ScenarioError, match=r"dir\.json: is a folder, not a file"):
        load_scenario(folder)


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path):
    # YAML 1.1 (PyYAML) reads 1e0 and 2.6e0 as strings; the loader reads them as YAML 1.2 does.
    text = (DATA / "one_box.json").read_text().replace("[1.5, 2.6, 0.0]", "[15e-1, 2.6e0, 0E0]")
    sc = load_scenario(write_scenario(tmp_path, text, "s.yaml"))
    assert sc.box("b1").pose == (1.5, 2.6, 0.0)
    # Quoted, it stays a string, and the message names the field.
    quoted = text.replace("15e-1", "'15e-1'")
    with pytest.raises(ScenarioError, match=r"objects\[0\]\.pose\[0\]: expected a number, got '15e-1'"):
        load_scenario(write_scenario(tmp_path, quoted, "q.yaml"))
