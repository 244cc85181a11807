import numpy as np
import pytest

from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.geometry import rects_overlap
from relopush_env.scenario import GeneratorConfig, generate_scenario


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
