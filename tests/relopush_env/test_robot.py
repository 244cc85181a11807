import math

import numpy as np
import pytest

from relopush_env.errors import ConfigError
from relopush_env.robot import RobotSpec, load_robot_spec, simple_car_step


def test_mushr_spec_values():
    spec = load_robot_spec("mushr")
    assert spec.r_free == pytest.approx(0.29 / math.tan(0.28))
    assert spec.r_free == pytest.approx(1.01, abs=0.005)
    assert spec.r_push == pytest.approx(1.43, abs=0.005)
    assert spec.contact_offset(0.075) == pytest.approx(0.45)
    assert spec.prepush_offset(0.075) == pytest.approx(0.46)
    assert spec.prepush_gap == pytest.approx(0.01)
    fp = spec.footprint
    assert fp.length == pytest.approx(0.495)
    assert fp.offset == pytest.approx(0.1275)


def test_icra_spec_values():
    spec = load_robot_spec("mushr-icra")
    assert spec.steer_limit_push == pytest.approx(0.185)
    assert spec.prepush_distance == pytest.approx(0.625)
    assert spec.r_push == pytest.approx(0.29 / math.tan(0.185))


def test_spec_rejects_bad_values():
    base = load_robot_spec("mushr")
    kwargs = {f: getattr(base, f) for f in base.__dataclass_fields__}
    with pytest.raises(ConfigError, match=r"^robot 'mushr': wheelbase must be a number > 0, got 0\.0$"):
        RobotSpec(**{**kwargs, "wheelbase": 0.0})
    with pytest.raises(
        ConfigError, match=r"^robot 'mushr': steer_limit_push must be a number in \(0, 1.5708\), got 2.0"
    ):
        RobotSpec(**{**kwargs, "steer_limit_push": 2.0})
    with pytest.raises(ConfigError, match=r"^robot 'mushr': speed_reverse must be a number > 0, got nan"):
        RobotSpec(**{**kwargs, "speed_reverse": float("nan")})
    with pytest.raises(ConfigError, match=r"^robot 'mushr': prepush_distance must be >= front_overhang \+ nominal_box"):
        RobotSpec(**{**kwargs, "prepush_distance": 0.3})


def test_unknown_spec_name_lists_choices():
    with pytest.raises(ConfigError, match="mushr"):
        load_robot_spec("no-such-robot")


def test_simple_car_step_is_exact_arc():
    L = 0.29
    delta = 0.2
    r = L / math.tan(delta)
    # A quarter circle to the left from the origin ends at (r, r) heading +pi/2.
    s = 0.5 * math.pi * r
    end = simple_car_step([0.0, 0.0, 0.0], s, delta, L, 1.0)
    assert np.allclose(end, [r, r, math.pi / 2], atol=1e-12)
    # Many small steps agree with one big step.
    p = np.array([0.0, 0.0, 0.0])
    for _ in range(100):
        p = simple_car_step(p, s / 100, delta, L, 1.0)
    assert np.allclose(p, end, atol=1e-9)
    # Reverse retraces the arc.
    back = simple_car_step(end, -s, delta, L, 1.0)
    assert np.allclose(back, [0.0, 0.0, 0.0], atol=1e-12)
    # Straight line.
    assert np.allclose(simple_car_step([1.0, 2.0, math.pi / 2], 0.3, 0.0, L, 2.0), [1.0, 2.6, math.pi / 2])
