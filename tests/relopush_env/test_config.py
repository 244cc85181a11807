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


def test_from_mapping_converts_losslessly():
    s = from_mapping(Sample, {"name": "x", "ratio": 2, "pair": [1, 2], "many": [1, 2, 3], "inner": {"gain": 3}})
    assert s == Sample("x", ratio=2.0, pair=(1.0, 2.0), many=(1, 2, 3), inner=Inner(3.0))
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
