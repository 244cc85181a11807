import numpy as np
import pytest
from helpers import assert_valid, data_scenario

from planner.mp_only import pushing_spec
from planner.registry import plan
from relopush_env.robot import load_robot_spec


def test_pushing_spec_covers_robot_and_box():
    spec = load_robot_spec("mushr")
    both = pushing_spec(spec, np.array([0.15, 0.2]), 1)
    assert both.front_overhang == pytest.approx(spec.front_overhang + 0.2)
    assert both.width == pytest.approx(spec.width)
    assert both.r_free == pytest.approx(spec.r_push)


@pytest.mark.parametrize("name", ["straight_push", "blocker"])
def test_mp_only_plans_are_valid_and_forward(name):
    sc = data_scenario(name)
    result = plan(sc, "mp-only", time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert result.metrics.n_prerelocations == 0
    for step in result.steps:
        if step.kind == "push":
            d = np.diff(step.path[:, :2], axis=0)
            along = d[:, 0] * np.cos(step.path[:-1, 2]) + d[:, 1] * np.sin(step.path[:-1, 2])
            assert (along > -1e-9).all()


def test_mp_only_gives_a_reason_when_stuck():
    sc = data_scenario("dead_end")
    result = plan(sc, "mp-only", time_limit_s=10)
    assert not result.success
    assert "no box can be pushed to its goal" in (result.reason or "")
    assert_valid(sc, result)


def test_mp_only_in_a_large_room_plans_within_bounded_grids():
    # The straight push in a 100 x 100 m room: every world the planner builds covers the neighbourhood of the box,
    # its goal and the robot (within 6 m), not the room.
    from dataclasses import replace

    from planner.mp_only import MPOnly
    from planner.registry import load_planner_config
    from relopush_env.scenario import Workspace

    sc = data_scenario("straight_push")
    big = replace(sc, workspace=Workspace(0.0, 0.0, 100.0, 100.0))
    planner = MPOnly(big, load_planner_config("mp-only"))
    result = planner.run()
    assert result.success, result.reason
    assert_valid(big, result)
    worlds = list(planner.transits._worlds.values())
    assert worlds
    for world in worlds:
        assert world.region.x_max <= 9.0
        assert world.region.y_max <= 8.6
        assert np.prod(world.cspace.shape) <= world.config.max_grid_cells


def test_mp_only_holds_its_time_limit_inside_searches():
    sc = data_scenario("blocker")
    result = plan(sc, "mp-only", time_limit_s=1e-3)
    assert not result.success
    assert result.reason == "time limit of 0.001 s reached"
    assert_valid(sc, result)
