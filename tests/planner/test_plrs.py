"""plRS-Push: depth-first search over box orders, blocking boxes pushed to buffers (DESIGN 5.8)."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario

from planner.motion.collision import CollisionConfig
from planner.plrs import PlrsPushConfig
from planner.plrs.buffers import BufferSampler, first_in_way, swept_corners
from planner.plrs.search import PlrsSearch
from planner.pushing import make_pushes
from planner.registry import plan, resolve_planner
from planner.world import Problem
from relopush_env.errors import ConfigError
from relopush_env.geometry import overlap_depth, rect_corners


def _config(**plrs):
    return replace(resolve_planner("plrs-push", 60), **plrs)


def _pushes(result):
    return [s for s in result.steps if s.kind == "push"]


def _assert_delivered_boxes_stay(result):
    """After its delivery a box is never pushed again (plRS's rule)."""
    delivered = set()
    for step in _pushes(result):
        assert step.object not in delivered, f"{step.object} pushed after its delivery"
        if step.role == "delivery":
            delivered.add(step.object)


# --------------------------------------------------------------------------------------------------- buffers


def test_a_swap_needs_a_buffer():
    # a must go east through b's place and b west through a's: neither can go first without a buffer.
    sc = data_scenario("buffer_swap")
    monotone = plan(sc, _config(max_depth=0))
    assert not monotone.success
    assert "blocked by" in (monotone.reason or "")
    assert_valid(sc, monotone)
    result = plan(sc, "plrs-push", time_limit_s=60)
    assert result.success, result.reason
    assert_valid(sc, result)
    _assert_delivered_boxes_stay(result)
    pushes = _pushes(result)
    assert result.metrics.n_relocations == 1
    assert [s.role for s in pushes] == ["relocation", "delivery", "delivery"]
    moved, first = pushes[0].object, pushes[1].object
    assert moved != first
    # The buffer is off the path of the delivery it made way for: at the buffer the moved box is clear of the
    # swept robot and box of that delivery (an independent overlap check on the plan's own samples).
    buffer = rect_corners(np.array(pushes[0].object_end), 0.15, 0.15)[None]
    problem = Problem.from_scenario(sc)
    robot = problem.spec.footprint.corners(pushes[1].path)
    assert overlap_depth(robot, buffer).max() < 0.0


def test_every_returned_plan_is_valid_and_keeps_delivered_boxes():
    for name in ("blocker", "straight_push", "two_straight", "goal_occupied", "nonmonotone", "buffer_swap"):
        sc = data_scenario(name)
        result = plan(sc, "plrs-push", time_limit_s=60)
        assert result.success, (name, result.reason)
        assert_valid(sc, result)
        _assert_delivered_boxes_stay(result)
        assert result.planner == "plrs-push"


def test_a_box_without_a_direct_push_goes_to_a_buffer_of_its_own():
    # goal_occupied: b stands on a's goal and neither has a direct push at the start.
    sc = data_scenario("goal_occupied")
    search = PlrsSearch(sc, resolve_planner("plrs-push"))
    state = search.problem.initial_state()
    assert all(not search.options(state, box) for box in range(search.problem.n))
    result = search.run()
    assert result.success, result.reason
    assert_valid(sc, result)
    roles = [(s.object, s.role) for s in _pushes(result)]
    # Each box: its own buffer first, then straight on to its goal.
    assert roles.count(("a", "prerelocation")) == roles.count(("b", "prerelocation")) == 1
    assert [r for r in roles if r[1] == "delivery"] == [("b", "delivery"), ("a", "delivery")]


def test_buffer_candidates_keep_clear_of_the_path_and_are_seeded():
    sc = data_scenario("buffer_swap")
    problem = Problem.from_scenario(sc)
    config = PlrsPushConfig("plrs-push")
    sampler = BufferSampler(problem, CollisionConfig(), config, 0.4)
    state = problem.initial_state()
    a_push = make_pushes(problem, [0], [0], state.poses[0][None], problem.goals[0][None], [0.0]).push(0)
    zone = swept_corners(problem, a_push, 0.02)
    batch = sampler.candidates(state, 1, np.ones(4, dtype=bool), zone)
    assert batch is not None
    assert len(batch) > 0
    ends = rect_corners(batch.box_end, 0.15, 0.15)
    # Every buffer keeps keep_out_clearance from the swept path (overlap depth is minus the gap).
    assert (overlap_depth(ends[:, None], zone[None]).max(axis=1) <= -config.keep_out_clearance + 1e-9).all()
    assert np.array_equal(BufferSampler(problem, CollisionConfig(), config, 0.4).samples, sampler.samples)
    other = BufferSampler(problem, CollisionConfig(), replace(config, seed=1), 0.4)
    assert not np.array_equal(other.samples, sampler.samples)
    b = problem.bounds
    assert ((sampler.samples[:, 0] >= b.x_min) & (sampler.samples[:, 0] <= b.x_max)).all()
    assert ((sampler.samples[:, 1] >= b.y_min) & (sampler.samples[:, 1] <= b.y_max)).all()


def test_the_first_blocker_is_the_one_reached_first():
    sc = data_scenario("buffer_swap")
    problem = Problem.from_scenario(sc)
    poses = np.array([[1.0, 2.6, 0.0], [2.6, 2.6, 0.0]])
    # Pushing a east along y = 2.6 from x = 1.0 meets a box at x = 2.0 before one at x = 2.6.
    push = make_pushes(problem, [0], [0], poses[0][None], np.array([[3.5, 2.6]]), [0.0]).push(0)
    sizes = np.array([[0.15, 0.15]] * 3)
    problem3 = replace(problem, sizes=sizes)
    three = np.array([[1.0, 2.6, 0.0], [2.6, 2.6, 0.0], [2.0, 2.6, 0.0]])
    assert first_in_way(problem3, push, (1, 2), three, 0.02) == 2
    assert first_in_way(problem3, push, (2, 1), three, 0.02) == 2
    with pytest.raises(ValueError, match="at least one blocker"):
        first_in_way(problem3, push, (), three, 0.02)


# --------------------------------------------------------------------------------------------------- contract


def test_plrs_is_deterministic():
    sc = data_scenario("buffer_swap")
    one = plan(sc, "plrs-push", time_limit_s=60).to_dict()
    two = plan(sc, "plrs-push", time_limit_s=60).to_dict()
    for d in (one, two):
        d.pop("planning_time_s")
    assert one == two


def test_plrs_fails_with_a_reason():
    sc = data_scenario("dead_end")
    result = plan(sc, "plrs-push", time_limit_s=30)
    assert not result.success
    assert (result.reason or "").startswith("no feasible rearrangement found")
    assert_valid(sc, result)


def test_plrs_honours_its_time_budget():
    sc = data_scenario("buffer_swap")
    result = plan(sc, "plrs-push", time_limit_s=1e-6)
    assert not result.success
    assert result.reason == "time limit of 1e-06 s reached"
    assert_valid(sc, result)


def test_plrs_settings_are_checked():
    with pytest.raises(ConfigError, match="planner 'x': buffer_samples must be an integer >= 1, got 0"):
        PlrsPushConfig("x", buffer_samples=0)
    with pytest.raises(ConfigError, match="planner 'x': max_depth must be an integer >= 0, got -1"):
        PlrsPushConfig("x", max_depth=-1)
    with pytest.raises(ConfigError, match=r"planner 'x': slide_step must be a number > 0, got 0\.0"):
        PlrsPushConfig("x", slide_step=0.0)
    with pytest.raises(ConfigError, match="planner 'x': algorithm must be 'plrs' for its settings, got 'pt-graph'"):
        PlrsPushConfig("x", algorithm="pt-graph")


def test_plrs_takes_no_scorer():
    sc = data_scenario("buffer_swap")
    with pytest.raises(ConfigError, match=r"planner 'plrs-push' \(algorithm: plrs\) takes no trace"):
        plan(sc, "plrs-push", trace=lambda record: None)
