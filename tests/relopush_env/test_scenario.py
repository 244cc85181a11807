import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.geometry import rects_overlap
from relopush_env.scenario import (
    BOSS_WORKSPACE,
    FAMILIES,
    ICRA_WORKSPACE,
    GeneratorConfig,
    Scenario,
    at_goal,
    benchmarks_dir,
    generate_scenario,
    load_scenario,
    load_scenarios,
    parse_legacy_line,
    read_legacy_file,
    save_scenario,
)

DATA = Path(__file__).resolve().parents[1] / "data"

LINE = (
    "mo:b1,1.0,2.0,0.1,4;b2,2.5,3.0,1.02e-06,4!robot:0.5,0.4,0!goal:d1,3.0,1.0,0.5,4;d2,0.6,4.6,0,4!assign:b1,d2;b2,d1"
)


def test_families_ship_with_provenance():
    assert set(FAMILIES) == {
        "icra-2", "icra-3", "icra-4", "icra-5", "icra-6", "icra-8", "boss-8", "boss-10", "boss-12", "boss-13",
    }  # fmt: skip
    assert (benchmarks_dir() / "README.md").is_file()
    assert (benchmarks_dir() / "reference" / "results.csv").is_file()
    for fam in FAMILIES.values():
        assert fam.path.is_file(), fam.path


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_every_family_loads_100_instances(name):
    scenarios = load_scenarios(name)
    assert len(scenarios) == 100
    n = int(name.split("-")[1])
    fam = FAMILIES[name]
    for i, sc in enumerate(scenarios):
        assert sc.name == f"{name}#{i}"
        assert len(sc.objects) == n
        assert sc.workspace == fam.workspace
        assert sc.robot.spec == fam.robot_spec


def test_boss_families_are_valid_and_icra2_goals_stick_out():
    for name in ("boss-8", "boss-10", "boss-12", "boss-13"):
        assert all(sc.is_valid for sc in load_scenarios(name)), name
    probs = load_scenario("icra-2#0").problems()
    assert probs
    assert all("partly outside the workspace" in p for p in probs)
    assert load_scenarios("icra-8")[0].workspace == ICRA_WORKSPACE


def test_boss_instance_matches_file():
    sc = load_scenario("boss-8#0")
    assert sc.robot.pose == (0.5, 0.4, 0.0)
    assert sc.box("b1").pose == pytest.approx((1.0649958772587855, 2.6380284931979907, -0.005679566176883505))
    assert sc.goal_of("b1").pose == pytest.approx((0.6303310089360937, 2.952404971240815, 0.849213528561515))
    assert sc.workspace == BOSS_WORKSPACE


def test_legacy_line_assignment_and_exponents():
    sc = parse_legacy_line(LINE, "t#0")
    assert sc.ids == ("b1", "b2")
    assert sc.goal_of("b1").pose == (0.6, 4.6, 0.0)
    assert sc.goal_of("b2").pose == (3.0, 1.0, 0.5)
    assert sc.box("b2").pose.yaw == pytest.approx(1.02e-6)


@pytest.mark.parametrize(
    ("line", "pattern"),
    [
        ("", "empty line"),
        ("mo:b1,1,2,0,4!robot:0,0,0!goal:d1,1,1,0,4", "expected sections"),
        (LINE.replace("b1,1.0,2.0,0.1,4", "b1,1.0,2.0,4"), "expected 5 comma-separated fields"),
        (LINE.replace("2.5,3.0", "2.5,abc"), "mo 'b2': expected a number, got 'abc'"),
        (LINE.replace("b1,d2;b2,d1", "b1,d2;b2,d9"), "no goal named 'd9'"),
        (LINE.replace("b1,d2;b2,d1", "b1,d2;b2,d2"), "assigned twice"),
        (LINE.replace("b1,d2;b2,d1", "b1,d2"), "object 'b2' has no goal"),
        (LINE.replace("0.1,4;", "0.1,3;"), "4 pushing sides"),
        (LINE.replace("robot:0.5,0.4,0", "robot:0.5,0.4"), "robot: expected x,y,yaw"),
        (LINE.replace("2.5,3.0", "2.5,inf"), "finite"),
        (LINE.replace("2.5,3.0", "2.5," + "1" * 400), r"mo 'b2': expected a finite number, got '1111"),
        (LINE.replace("2.5,3.0", "2.5,-2e6"), r"mo 'b2': expected a number of magnitude at most 1e\+06, got '-2e6'"),
    ],
)
def test_legacy_errors_are_named(line, pattern):
    with pytest.raises(ScenarioError, match=pattern):
        parse_legacy_line(line, "t#0")


def test_selectors(tmp_path):
    assert [s.name for s in load_scenarios("boss-8#3:6")] == ["boss-8#3", "boss-8#4", "boss-8#5"]
    assert load_scenario("boss-13#7").name == "boss-13#7"
    with pytest.raises(ScenarioError, match="no instance #100"):
        load_scenario("boss-8#100")
    with pytest.raises(ScenarioError, match="bad instance selector"):
        load_scenario("boss-8#x")
    with pytest.raises(ScenarioError, match="select one with #i"):
        load_scenario("boss-8")
    with pytest.raises(ScenarioError, match="unknown scenario target 'boss-9'"):
        load_scenarios("boss-9")
    f = tmp_path / "mine.txt"
    f.write_text(LINE + "\n" + LINE + "\n\n")
    got = load_scenarios(f"{f}")
    assert [s.name for s in got] == ["mine#0", "mine#1"]
    assert load_scenario(f"{f}#1").name == "mine#1"


@pytest.mark.parametrize(
    ("target", "message"),
    [
        # Negative indices never wrap: #-1 is not the last instance.
        ("boss-8#-1", r"^boss-8#-1: no instance #-1 \(there are 100, #0 to #99\)$"),
        ("boss-8#100", r"^boss-8#100: no instance #100 \(there are 100, #0 to #99\)$"),
        ("boss-8#-3:", r"^boss-8#-3:: instance numbers count from 0 and never from the end, got -3"),
        ("boss-8#0:-1", "count from 0 and never from the end, got -1"),
        # An empty slice names nothing: an error, not an empty list (the environment would draw random instances).
        ("boss-8#5:2", r"^boss-8#5:2: the selection would name no instance \(there are 100, #0 to #99\)$"),
        ("boss-8#100:", "would name no instance"),
        ("boss-8#3:3", "would name no instance"),
        ("gen-eval-8#0:0", r"^gen-eval-8#0:0: the selection would name no instance \(there are 1000, #0 to #999\)$"),
        ("gen-eval-8#-1", r"^gen-eval-8#-1: no instance #-1 \(there are 1000, #0 to #999\)$"),
        ("gen-eval-8#1000", "no instance #1000"),
    ],
)
def test_selections_that_name_nothing_or_count_from_the_end_are_errors(target, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenarios(target)


def test_a_slice_may_end_beyond_the_family():
    assert [s.name for s in load_scenarios("boss-8#98:500")] == ["boss-8#98", "boss-8#99"]
    assert [s.name for s in load_scenarios("gen-eval-8#998:")] == ["gen-eval-8#998", "gen-eval-8#999"]


def test_empty_legacy_files_are_errors(tmp_path):
    for text in ("", "\n\n  \n"):
        f = tmp_path / "empty.txt"
        f.write_text(text)
        with pytest.raises(ScenarioError, match=r"empty\.txt: holds no instance \(the file is empty\)"):
            load_scenarios(str(f))
        with pytest.raises(ScenarioError, match="holds no instance"):
            read_legacy_file(f)
        with pytest.raises(ScenarioError, match=r"no instance #0 \(there are none\)"):
            load_scenarios(f"{f}#0")


def test_empty_selections_make_the_environment_fail_clearly(tmp_path):
    import gymnasium as gym

    import relopush_env  # noqa: F401 -- registers the environments

    empty = tmp_path / "none.txt"
    empty.write_text("")
    for target in ("boss-8#5:2", str(empty), "boss-8#-1"):
        with pytest.raises(ScenarioError, match=r"no instance"):
            gym.make("relopush/Push-v0", scenario=target)
    env = gym.make("relopush/Push-v0", scenario="boss-8#3")
    with pytest.raises(ScenarioError, match="would name no instance"):
        env.reset(options={"scenario": "boss-8#5:2"})
    env.close()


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


def _write(tmp_path, data, name="s.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    [
        (lambda d: d.update(colour="red"), "unknown key 'colour'"),
        (lambda d: d["objects"][0].update(mass=1), r"objects\[0\]: unknown key 'mass'"),
        (lambda d: d["objects"][0].update(pose=[1, 2]), r"objects\[0\]\.pose: expected a list of 3 numbers"),
        (lambda d: d["objects"][0].update(pose=[1, "x", 0]), r"objects\[0\]\.pose\[1\]: expected a number, got 'x'"),
        (lambda d: d["objects"][0].update(size=[0.15, 0]), r"objects\[0\]\.size: both sides must be > 0"),
        (lambda d: d["goals"].clear(), "object 'b1' has no goal"),
        (lambda d: d["goals"][0].update(object="zz"), r"goals\[0\]: object 'zz' is not one of"),
        (lambda d: d["objects"].append(dict(d["objects"][0])), r"objects\[1\]: duplicate object id 'b1'"),
        (lambda d: d["workspace"].update(x_max=-1.0), "x_max"),
        (lambda d: d["robot"].pop("pose"), "robot: missing key 'pose'"),
        (lambda d: d.update(objects={}), "objects: expected a list"),
        (lambda d: d["objects"].clear(), "at least one object"),
        (lambda d: d["robot"].update(pose=[0.5, 0.4, True]), r"robot\.pose\[2\]: expected a number"),
    ],
)
def test_bad_fields_are_named(tmp_path, mutate, pattern):
    data = json.loads((DATA / "one_box.json").read_text())
    mutate(data)
    with pytest.raises(ScenarioError, match=pattern):
        load_scenario(_write(tmp_path, data))


def test_syntax_errors_have_line_and_column(tmp_path):
    with pytest.raises(ScenarioError, match=r"invalid JSON at line 2, column \d+"):
        load_scenario(_write(tmp_path, '{"name": "x",\n "workspace": }'))
    with pytest.raises(ScenarioError, match=r"invalid YAML at line \d+, column \d+"):
        load_scenario(_write(tmp_path, "name: [x\nrobot: {", "s.yaml"))
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.json")
    with pytest.raises(ScenarioError, match="drop the #selector"):
        load_scenario(f"{DATA / 'one_box.json'}#2")


def test_problems_name_objects_and_amounts():
    base = load_scenario(DATA / "one_box.json")
    d = base.to_dict()
    d["objects"].append({"id": "b2", "pose": [1.6, 2.6, 0.0]})
    d["goals"].append({"object": "b2", "pose": [3.96, 1.0, 0.0]})
    sc = Scenario.from_dict(d)
    probs = sc.problems()
    assert "objects 'b1' and 'b2' overlap (by 0.050 m)" in probs
    assert "goal of 'b2' is partly outside the workspace (by 0.035 m)" in probs
    with pytest.raises(ScenarioError, match="invalid scenario"):
        sc.require_valid()
    on_robot = base.with_state(robot_pose=[1.1, 2.6, 0.0])
    assert any("robot footprint overlaps object 'b1'" in p for p in on_robot.problems())
    out = base.with_state(robot_pose=[0.05, 2.6, 0.0])
    assert any("robot footprint is partly outside" in p for p in out.problems())


def test_at_goal_respects_symmetry_and_tolerance():
    g = np.array([1.0, 1.0, 0.0])
    assert at_goal([1.02, 1.0, math.pi / 2 + 0.05], g, math.pi / 2)
    assert not at_goal([1.02, 1.0, math.pi / 2 + 0.05], g, math.pi)
    assert not at_goal([1.04, 1.0, 0.0], g)
    assert at_goal([1.0, 1.0, math.pi - 0.05], g, math.pi)
    sc = load_scenario(DATA / "one_box.json")
    assert not sc.at_goals().any()
    assert sc.with_state(box_poses=sc.goal_poses()).at_goals().all()


def test_with_state_checks_shape():
    sc = load_scenario(DATA / "one_box.json")
    with pytest.raises(ScenarioError, match="expected shape"):
        sc.with_state(box_poses=np.zeros((2, 3)))


@pytest.mark.parametrize("goals", ["walls", "inside", "mixed"])
def test_generator_is_valid_and_deterministic(goals):
    cfg = GeneratorConfig(n_boxes=10, goals=goals, clearance=0.25)
    a = generate_scenario(np.random.default_rng(7), cfg)
    b = generate_scenario(np.random.default_rng(7), cfg)
    assert a == b
    assert a.is_valid
    assert len(a.objects) == 10
    c = a.box_poses()
    corners = np.stack([bx.corners() for bx in a.objects])
    close = rects_overlap(corners[:, None], corners[None], 0.25 - 1e-9)
    assert not close[~np.eye(10, dtype=bool)].any()
    assert not np.allclose(c, generate_scenario(np.random.default_rng(8), cfg).box_poses())
    if goals == "walls":
        g = a.goal_poses()
        ws = a.workspace
        dist = np.minimum.reduce([g[:, 0] - ws.x_min, ws.x_max - g[:, 0], g[:, 1] - ws.y_min, ws.y_max - g[:, 1]])
        assert np.all(dist <= cfg.wall_margin + 0.075 + cfg.wall_band + 1e-9)


def test_generator_reports_impossible_density():
    cfg = GeneratorConfig(n_boxes=200, clearance=0.5, max_attempts=50)
    with pytest.raises(ScenarioError, match="could not place"):
        generate_scenario(np.random.default_rng(0), cfg)


def test_generator_fixed_robot_pose():
    cfg = GeneratorConfig(n_boxes=3, robot_pose=(0.5, 0.4, 0.0))
    sc = generate_scenario(np.random.default_rng(1), cfg)
    assert sc.robot.pose == (0.5, 0.4, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_boxes": 0}, "generator: n_boxes must be an integer >= 1, got 0"),
        ({"n_boxes": 2.0}, "generator: n_boxes must be an integer >= 1, got 2.0"),
        ({"clearance": -0.1}, "generator: clearance must be a number >= 0, got -0.1"),
        ({"box_size": (0.15, 0.0)}, "generator: box_size[1] must be a number > 0, got 0.0"),
        ({"goals": "corners"}, "generator: goals must be one of walls, inside, mixed, got 'corners'"),
        ({"max_attempts": 0}, "generator: max_attempts must be an integer >= 1, got 0"),
    ],
)
def test_generator_config_names_field_range_and_value(kwargs, message):
    with pytest.raises(ConfigError) as info:
        GeneratorConfig(**kwargs)
    assert str(info.value) == message


# --------------------------------------------------------------------------------------------------- hostile input


def _one_box():
    return json.loads((DATA / "one_box.json").read_text())


def _one_line(exc_info):
    text = str(exc_info.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # A 400-digit integer is no float (OverflowError inside float()).
        ('"pose": [' + "1" * 400 + ", 2.6, 0.0]", r"objects\[0\]\.pose\[0\]: expected a finite number, got 1111"),
        ('"pose": [1e308, 2.6, 0.0]', r"objects\[0\]\.pose\[0\]: expected a number of magnitude at most 1e\+06"),
        ('"pose": [1e400, 2.6, 0.0]', r"objects\[0\]\.pose\[0\]: expected a finite number, got inf"),
        # Python refuses to convert integers of more than 4300 digits.
        ('"pose": [' + "1" * 5000 + ", 2.6, 0.0]", "invalid JSON: a number has too many digits"),
    ],
)
def test_numbers_out_of_range_are_one_line_naming_the_field(tmp_path, text, message):
    raw = (DATA / "one_box.json").read_text().replace('"pose": [1.5, 2.6, 0.0]', text)
    path = _write(tmp_path, raw)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert _one_line(info).startswith(f"{path}: ")


def test_deep_nesting_and_bad_encodings_are_one_line(tmp_path):
    deep = "[" * 100_000 + "]" * 100_000
    for name in ("deep.json", "deep.yaml"):
        path = _write(tmp_path, deep, name)
        with pytest.raises(ScenarioError, match="nested too deeply") as info:
            load_scenario(path)
        assert _one_line(info).startswith(f"{path}: invalid ")
    # Nesting the parser accepts is then refused by the model, naming the field (and shown shortened).
    data = _one_box()
    data["objects"][0]["pose"] = json.loads("[" * 500 + "]" * 500)
    with pytest.raises(ScenarioError, match=r"objects\[0\]\.pose: expected a list of 3 numbers, got 1: \[\[\[\["):
        load_scenario(_write(tmp_path, data))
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


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: (d["objects"][0].update(id="b\x01"), d["goals"][0].update(object="b\x01")), r"objects\[0\]\.id"),
        (lambda d: (d["objects"][0].update(id="  "), d["goals"][0].update(object="  ")), r"objects\[0\]\.id"),
        (lambda d: (d["objects"][0].update(id=" b1"), d["goals"][0].update(object=" b1")), r"objects\[0\]\.id"),
        (lambda d: d["objects"][0].update(id="b1\u202e"), r"objects\[0\]\.id"),  # a bidirectional override
        (lambda d: d["goals"][0].update(object="\t"), r"goals\[0\]\.object"),
        (lambda d: d.update(name="one\nbox"), "name"),
        (lambda d: d.update(name=""), "name"),
        (lambda d: d["robot"].update(spec=" "), r"robot\.spec"),
    ],
)
def test_blank_ids_and_control_characters_are_refused(tmp_path, mutate, field):
    data = _one_box()
    mutate(data)
    with pytest.raises(ScenarioError, match=field + ": expected ") as info:
        load_scenario(_write(tmp_path, data))
    _one_line(info)


def test_ids_are_checked_in_every_constructor_and_legacy_line():
    from relopush_env.geometry import Pose
    from relopush_env.scenario import Box, Goal

    with pytest.raises(ScenarioError, match="object id: expected a non-blank name"):
        Box(" ", Pose(0.0, 0.0, 0.0))
    with pytest.raises(ScenarioError, match="goal object: expected a non-blank name"):
        Goal("b\x00", Pose(0.0, 0.0, 0.0))
    with pytest.raises(ScenarioError, match=r"t#0: mo entry 0: id: expected a non-blank name.*'b\\x07'"):
        parse_legacy_line(LINE.replace("mo:b1,", "mo:b\x07,").replace("assign:b1,", "assign:b\x07,"), "t#0")
    with pytest.raises(ScenarioError, match=r"t#0: mo 'b2': expected a number of magnitude at most 1e\+06"):
        parse_legacy_line(LINE.replace("2.5,3.0", "2.5,1e308"), "t#0")


def test_workspaces_beyond_a_kilometre_are_refused_naming_file_and_field(tmp_path):
    data = _one_box()
    data["workspace"]["x_max"] = 1500.0
    path = _write(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert _one_line(info) == (
        f"{path}: workspace.x_max: the workspace is 1500 m from x_min to x_max; at most 1000 m is supported"
    )
    data["workspace"]["x_max"] = -1.0
    with pytest.raises(ScenarioError) as info:
        load_scenario(path := _write(tmp_path, data))
    assert _one_line(info) == f"{path}: workspace.x_max: x_max (-1.0) must exceed x_min (0.0)"
    data["workspace"]["x_max"] = 1000.0  # the largest room is fine (the boxes stay where they are)
    assert load_scenario(_write(tmp_path, data)).workspace.width == 1000.0


def test_an_unknown_robot_spec_names_the_file_and_the_field(tmp_path):
    data = _one_box()
    data["robot"]["spec"] = "mushrr"
    path = _write(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert _one_line(info).startswith(f"{path}: robot.spec: no robot configuration 'mushrr' (a YAML file, or one of:")
    # A scenario built in code names itself and the field.
    from dataclasses import replace

    from relopush_env.errors import ConfigError
    from relopush_env.scenario import RobotStart

    sc = load_scenario(DATA / "one_box.json")
    odd = replace(sc, robot=RobotStart(sc.robot.pose, "mushrr"))
    with pytest.raises(ConfigError, match=r"^one-box: robot\.spec: no robot configuration 'mushrr'"):
        _ = odd.robot_spec
    assert odd.problems()[-1].startswith("robot.spec: no robot configuration 'mushrr'")


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path):
    # YAML 1.1 (PyYAML) reads 1e0 and 2.6e0 as strings; the loader reads them as YAML 1.2 does.
    text = (DATA / "one_box.json").read_text().replace("[1.5, 2.6, 0.0]", "[15e-1, 2.6e0, 0E0]")
    sc = load_scenario(_write(tmp_path, text, "s.yaml"))
    assert sc.box("b1").pose == (1.5, 2.6, 0.0)
    # Quoted, it stays a string, and the message names the field.
    quoted = text.replace("15e-1", "'15e-1'")
    with pytest.raises(ScenarioError, match=r"objects\[0\]\.pose\[0\]: expected a number, got '15e-1'"):
        load_scenario(_write(tmp_path, quoted, "q.yaml"))
