from dataclasses import dataclass, field
from typing import Literal

import pytest

from relopush_env.config import available_configs, from_mapping, load_config, to_mapping
from relopush_env.errors import ConfigError
from relopush_env.robot import RobotSpec


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0


@dataclass(frozen=True)
class Sample:
    name: str
    count: int = 3
    ratio: float = 0.5
    flag: bool = False
    mode: Literal["a", "b"] = "a"
    pair: tuple[float, float] = (0.0, 1.0)
    many: tuple[int, ...] = ()
    maybe: float | None = None
    inner: Inner = field(default_factory=Inner)
    section: Inner | None = None


def test_from_mapping_converts_losslessly():
    s = from_mapping(Sample, {"name": "x", "ratio": 2, "pair": [1, 2], "many": [1, 2, 3], "inner": {"gain": 3}})
    assert s == Sample("x", ratio=2.0, pair=(1.0, 2.0), many=(1, 2, 3), inner=Inner(3.0))
    assert from_mapping(Sample, {"name": "x", "section": {"gain": 2}}).section == Inner(2.0)
    assert from_mapping(Sample, {"name": "x", "section": None}).section is None
    assert isinstance(s.ratio, float)
    assert to_mapping(s)["pair"] == [1.0, 2.0]


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        ({"name": "x", "colour": 1}, r"unknown key 'colour' for Sample \(known keys: count, flag"),
        ({}, "missing key 'name'"),
        ({"name": 3}, "key 'name': expected str, got int 3"),
        ({"name": "x", "count": 1.5}, "key 'count': expected int, got float 1.5"),
        ({"name": "x", "count": True}, "key 'count': expected int, got bool True"),
        ({"name": "x", "ratio": "0.5"}, "key 'ratio': expected float, got str '0.5'"),
        ({"name": "x", "ratio": float("nan")}, "finite"),
        ({"name": "x", "flag": 1}, "key 'flag': expected bool"),
        ({"name": "x", "mode": "c"}, "key 'mode': expected 'a' or 'b'"),
        ({"name": "x", "pair": [1.0]}, "key 'pair': expected list of 2 values"),
        ({"name": "x", "many": [1, "2"]}, r"key 'many'\[1\]: expected int"),
        ({"name": "x", "inner": {"gian": 1.0}}, "unknown key 'gian' for Inner"),
        ({"name": "x", "maybe": "no"}, "key 'maybe': expected float or null"),
        # An optional section that is given reports its own bad key, not "expected Inner or null".
        ({"name": "x", "section": {"gian": 1.0}}, "cfg.yaml: key 'section': unknown key 'gian' for Inner"),
        ({"name": "x", "section": 3}, "key 'section': expected Inner, got int 3"),
    ],
)
def test_from_mapping_rejects_with_named_key(data, pattern):
    with pytest.raises(ConfigError, match=pattern):
        from_mapping(Sample, data, where="cfg.yaml")


def test_error_names_the_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: mushr\nwheelbase: fast\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: key 'wheelbase': expected float, got str 'fast'"):
        load_config(RobotSpec, "robot", p)


def test_yaml_syntax_error_is_one_line(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="invalid YAML") as info:
        load_config(RobotSpec, "robot", p)
    assert "\n" not in str(info.value)


def test_top_level_must_be_mapping(tmp_path):
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_config(RobotSpec, "robot", p)


def test_every_shipped_robot_config_loads():
    names = available_configs("robot")
    assert {"mushr", "mushr-icra"} <= set(names)
    for name in names:
        spec = load_config(RobotSpec, "robot", name)
        assert spec.name == name


def test_overrides_are_checked():
    spec = load_config(RobotSpec, "robot", "mushr", speed_push=0.2)
    assert spec.speed_push == 0.2
    with pytest.raises(ConfigError, match="speed_push"):
        load_config(RobotSpec, "robot", "mushr", speed_push="slow")


@pytest.mark.parametrize(
    ("kwargs", "value", "message"),
    [
        ({"low": 0.0, "high": 0.05, "open_low": True}, 0.1, r"c: f must be a number in \(0, 0.05\], got 0.1"),
        ({"low": 0.0, "high": 0.05, "open_low": True}, 0.0, r"in \(0, 0.05\], got 0.0"),
        ({"low": 1, "integer": True}, 0, "c: f must be an integer >= 1, got 0"),
        ({"low": 1, "integer": True}, 2.0, "an integer >= 1, got 2.0"),
        ({"low": 0.0, "open_low": True}, float("nan"), "a number > 0, got nan"),
        ({"high": 1.0, "open_high": True}, True, "a number < 1, got True"),
        ({}, float("inf"), "must be a finite number, got inf"),
    ],
)
def test_check_range_names_field_value_and_range(kwargs, value, message):
    from relopush_env.config import check_range

    with pytest.raises(ConfigError, match=message):
        check_range("c", "f", value, **kwargs)


def test_check_choice_names_field_choices_and_value():
    from relopush_env.config import check_choice

    check_choice("c", "f", "b", ("a", "b"))
    with pytest.raises(ConfigError, match=r"^c: f must be one of a, b, got 'x'$"):
        check_choice("c", "f", "x", ("a", "b"))
    with pytest.raises(ConfigError, match=r"^c: f must be one of 0, 1, got True$"):
        check_choice("c", "f", True, (0, 1))


def test_check_range_accepts_the_bounds_it_includes():
    from relopush_env.config import check_range

    check_range("c", "f", 0.05, 0.0, 0.05, open_low=True)
    check_range("c", "f", 1, 1, integer=True)
    check_range("c", "f", 3, 0.0)


# --------------------------------------------------------------------------------------------------- hostile input


def _config_file(tmp_path, text, name="robot.yaml"):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


MUSHR = (
    "name: mine\nwheelbase: 0.29\nwidth: 0.285\nrear_overhang: 0.12\nfront_overhang: 0.375\n"
    "steer_limit_free: 0.28\nsteer_limit_push: 0.2\nprepush_distance: 0.46\n"
)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name: caf\xe9\n".encode("latin-1"), "not UTF-8 text: byte 0xe9 at position 9$"),
        ("a: " + "[" * 100_000 + "]" * 100_000 + "\n", "invalid YAML: lists or mappings nested too deeply$"),
        ("a: " + "1" * 5000 + "\n", "invalid YAML: a number has too many digits$"),
        (MUSHR.replace("0.29\n", "1" * 400 + "\n", 1), "key 'wheelbase': expected a finite number, got int 1111"),
        (MUSHR + "speed_push: 1e400\n", "key 'speed_push': expected a finite number, got float inf$"),
    ],
)
def test_hostile_config_files_are_one_line_naming_the_file(tmp_path, text, message):
    path = _config_file(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(RobotSpec, "robot", path)
    assert str(info.value).startswith(f"{path}: ")
    assert "\n" not in str(info.value)


def test_integers_beyond_64_bits_are_refused():
    with pytest.raises(ConfigError, match=r"cfg\.yaml: key 'count': expected an integer of magnitude below 2\*\*63"):
        from_mapping(Sample, {"name": "x", "count": 2**63}, where="cfg.yaml")
    assert from_mapping(Sample, {"name": "x", "count": 2**63 - 1}).count == 2**63 - 1


def test_check_range_refuses_integers_beyond_the_float_range():
    from relopush_env.config import check_range

    with pytest.raises(ConfigError, match="c: f must be an integer >= 1, got 1111"):
        check_range("c", "f", int("1" * 400), 1, integer=True)


def test_errors_of_the_class_checks_name_the_file(tmp_path):
    # RobotSpec.__post_init__ raises the error; the loader adds the file it came from.
    path = _config_file(tmp_path, MUSHR.replace("width: 0.285", "width: -1.0"))
    with pytest.raises(ConfigError) as info:
        load_config(RobotSpec, "robot", path)
    assert str(info.value) == f"{path}: robot 'mine': width must be a number > 0, got -1.0"
    # ... also for a nested configuration, named by its key.
    from planner.registry import load_planner_config

    planner = _config_file(tmp_path, "name: p\nalgorithm: pt-graph\ntransit:\n  heading_bins: 0\n", "planner.yaml")
    with pytest.raises(ConfigError) as info:
        load_planner_config(planner)
    assert str(info.value) == (f"{planner}: key 'transit': transit: heading_bins must be an integer >= 1, got 0")


def test_yaml_exponent_floats_are_numbers(tmp_path):
    # YAML 1.1 reads 1e9 and 1.0e9 as strings (its floats need a dot and a signed exponent); the loader reads them
    # as numbers for float fields, and integers stay integers.
    path = _config_file(tmp_path, MUSHR + "speed_push: 28e-2\nspeed_forward: 3.5E-1\nspeed_reverse: .3e0\n")
    spec = load_config(RobotSpec, "robot", path)
    assert (spec.speed_push, spec.speed_forward, spec.speed_reverse) == (0.28, 0.35, 0.3)
    from planner.registry import load_planner_config

    planner = _config_file(
        tmp_path, "name: p\nalgorithm: pt-graph\ntime_limit_s: 1e9\ntransit:\n  max_expansions: 100\n", "p.yaml"
    )
    config = load_planner_config(planner)
    assert config.time_limit_s == 1e9
    assert config.transit.max_expansions == 100
    assert isinstance(config.transit.max_expansions, int)
    quoted = _config_file(tmp_path, "name: p\nalgorithm: mp-only\ntime_limit_s: '1e9'\n", "q.yaml")
    with pytest.raises(ConfigError, match="key 'time_limit_s': expected float, got str '1e9'"):
        load_planner_config(quoted)
