import numpy as np
from helpers import data_scenario

from planner.motion.transit import TransitConfig
from planner.pushing import make_pushes
from planner.transit_cache import TransitCache, straight_run
from planner.world import Problem
from relopush_env.geometry import overlap_depth, rect_corners


def _setup():
    problem = Problem.from_scenario(data_scenario("straight_push"))
    state = problem.initial_state()
    push = make_pushes(problem, [0], [0], state.poses[:1], problem.goals[:1], [0.0]).push(0)
    return problem, state, push, TransitCache(problem, TransitConfig())


def test_approach_ends_at_contact_after_the_straight_run():
    problem, state, push, cache = _setup()
    appr = cache.approach(state, state.robot, push)
    assert not isinstance(appr, str)
    assert np.allclose(appr.path[-1, :3], push.robot_start)
    gap = np.hypot(*(appr.path[-1, :2] - appr.path[-2, :2]))
    assert abs(gap - problem.spec.prepush_gap) < 1e-9
    assert cache.n_queries == 1
    cache.approach(state, state.robot, push)
    assert cache.n_queries == 1  # cached


def test_known_path_is_rechecked_against_the_current_boxes():
    problem = Problem.from_scenario(data_scenario("blocker"))
    state = problem.initial_state()
    cache = TransitCache(problem, TransitConfig())
    # Push box a (1.0, 2.6) towards -x; a "known" path that drives straight through box b at (2.0, 2.6).
    push = make_pushes(problem, [0], [2], state.poses[:1], [[0.6, 2.6, 0.0]], [np.pi]).push(0)
    ys = np.arange(1.6, 3.6 + 1e-9, 0.05)
    known = np.column_stack([np.full_like(ys, 2.0), ys, np.full_like(ys, np.pi / 2), np.ones_like(ys)])
    appr = cache.approach_along(state, known, push)
    assert not isinstance(appr, str), appr
    assert not np.array_equal(appr.path[: len(known)], known)
    assert np.allclose(appr.path[0, :3], known[0, :3])
    assert np.allclose(appr.path[-1, :3], push.robot_start)
    b = rect_corners(state.poses[1], 0.15, 0.15)
    assert overlap_depth(problem.spec.footprint.corners(appr.path[:, :3]), b).max() <= 1e-6


def test_straight_run_is_sampled_within_the_contract():
    start = np.array([1.0, 1.0, 0.3])
    contact = start + np.array([0.175 * np.cos(0.3), 0.175 * np.sin(0.3), 0.0])
    rows = straight_run(start, contact)
    assert np.allclose(rows[-1, :3], contact)
    steps = np.linalg.norm(np.diff(np.vstack([start[:2], rows[:, :2]]), axis=0), axis=1)
    assert steps.max() <= 0.05 + 1e-12
    assert np.all(rows[:, 3] == 1.0)
    assert np.allclose(rows[:, 2], 0.3)


def test_icra_plan_is_valid():
    from helpers import assert_valid

    from planner.registry import plan
    from relopush_env.scenario import load_scenario

    sc = load_scenario("icra-3#0")
    result = plan(sc, "boss", time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)


def test_worlds_cover_the_boxes_goals_and_robot_start_and_take_the_deadline(monkeypatch):
    from dataclasses import replace

    import pytest

    from relopush_env.geometry import Bounds
    from relopush_env.scenario import Workspace

    problem, state, _, cache = _setup()
    world = cache.world(state)
    assert world.region == problem.bounds  # the published room: all of it
    # In a 200 m room the world covers the robot start, the box and its goal, 6 m beyond.
    big = replace(problem.scenario, workspace=Workspace(0.0, 0.0, 200.0, 200.0))
    problem = Problem.from_scenario(big)
    cache = TransitCache(problem, TransitConfig())
    state = problem.initial_state()
    assert cache.region(state) == Bounds(0.0, 0.0, 9.0, 8.6)  # robot (0.5, 2.6), box (1.5, 2.6), goal (3.0, 2.6)
    moved = state.moved(0, (150.0, 150.0, 0.0), state.robot)
    assert cache.region(moved) == Bounds(0.0, 0.0, 156.0, 156.0)

    class StopError(Exception):
        pass

    def stop():
        raise StopError

    cache.deadline = stop
    with pytest.raises(StopError):
        cache.world(state)
    cache.deadline = None
    cache.world(state)
    # Queries get it too.
    import planner.transit_cache

    seen = []
    real = planner.transit_cache.plan_transit

    def spy(world, start, goal, budget, deadline):
        seen.append(deadline)
        return real(world, start, goal, budget)

    monkeypatch.setattr(planner.transit_cache, "plan_transit", spy)
    cache.deadline = stop
    assert cache.plan(state, state.robot, (5.0, 4.0, 2.0)).success
    assert seen == [stop]
