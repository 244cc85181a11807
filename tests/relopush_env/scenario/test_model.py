import json
import math

import numpy as np
import pytest
from helpers import DATA, LEGACY_LINE, one_box_data, one_line, write_scenario

from relopush_env.errors import ScenarioError
from relopush_env.scenario import Scenario, at_goal, load_scenario, parse_legacy_line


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
        load_scenario(write_scenario(tmp_path, data))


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


# --------------------------------------------------------------------------------------------------- hostile input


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
    path = write_scenario(tmp_path, raw)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert one_line(info).startswith(f"{path}: ")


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
    data = one_box_data()
    mutate(data)
    with pytest.raises(ScenarioError, match=field + ": expected ") as info:
        load_scenario(write_scenario(tmp_path, data))
    one_line(info)


def test_ids_are_checked_in_every_constructor_and_legacy_line():
    from relopush_env.geometry import Pose
    from relopush_env.scenario import Box, Goal

    with pytest.raises(ScenarioError, match="object id: expected a non-blank name"):
        Box(" ", Pose(0.0, 0.0, 0.0))
    with pytest.raises(ScenarioError, match="goal object: expected a non-blank name"):
        Goal("b\x00", Pose(0.0, 0.0, 0.0))
    with pytest.raises(ScenarioError, match=r"t#0: mo entry 0: id: expected a non-blank name.*'b\\x07'"):
        parse_legacy_line(LEGACY_LINE.replace("mo:b1,", "mo:b\x07,").replace("assign:b1,", "assign:b\x07,"), "t#0")
    with pytest.raises(ScenarioError, match=r"t#0: mo 'b2': expected a number of magnitude at most 1e\+06"):
        parse_legacy_line(LEGACY_LINE.replace("2.5,3.0", "2.5,1e308"), "t#0")


def test_workspaces_beyond_a_kilometre_are_refused_naming_file_and_field(tmp_path):
    data = one_box_data()
    data["workspace"]["x_max"] = 1500.0
    path = write_scenario(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert one_line(info) == (
        f"{path}: workspace.x_max: the workspace is 1500 m from x_min to x_max; at most 1000 m is supported"
    )
    data["workspace"]["x_max"] = -1.0
    with pytest.raises(ScenarioError) as info:
        load_scenario(path := write_scenario(tmp_path, data))
    assert one_line(info) == f"{path}: workspace.x_max: x_max (-1.0) must exceed x_min (0.0)"
    data["workspace"]["x_max"] = 1000.0  # the largest room is fine (the boxes stay where they are)
    assert load_scenario(write_scenario(tmp_path, data)).workspace.width == 1000.0


def test_an_unknown_robot_spec_names_the_file_and_the_field(tmp_path):
    data = one_box_data()
    data["robot"]["spec"] = "mushrr"
    path = write_scenario(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert one_line(info).startswith(f"{path}: robot.spec: no robot configuration 'mushrr' (a YAML file, or one of:")
    # A scenario built in code names itself and the field.
    from dataclasses import replace

    from relopush_env.errors import ConfigError
    from relopush_env.scenario import RobotStart

    sc = load_scenario(DATA / "one_box.json")
    odd = replace(sc, robot=RobotStart(sc.robot.pose, "mushrr"))
    with pytest.raises(ConfigError, match=r"^one-box: robot\.spec: no robot configuration 'mushrr'"):
        _ = odd.robot_spec
    assert odd.problems()[-1].startswith("robot.spec: no robot configuration 'mushrr'")
