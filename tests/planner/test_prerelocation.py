import math

import numpy as np
import pytest
from helpers import data_scenario

from planner.motion.collision import CollisionConfig, Obstacles, push_attachments, sample_flat, sweep
from planner.motion.dubins import is_long_path, shortest
from planner.motion.transit import TransitConfig
from planner.prerelocation import PrerelocationConfig, PrerelocationPlanner
from planner.pushing import PushChecker, batch_of
from planner.transit_cache import TransitCache
from planner.world import Problem
from relopush_env.errors import ConfigError
from relopush_env.geometry import angle_diff_mod


def _planner(scenario, mode, **cfg):
    problem = Problem.from_scenario(scenario)
    checker = PushChecker(problem, CollisionConfig())
    transits = TransitCache(problem, TransitConfig())
    return problem, PrerelocationPlanner(problem, checker, transits, PrerelocationConfig(mode=mode, **cfg))


def _independent_free(problem, state, pushes, box):
    """Swept check of the pushes without the planner's cache, the pushed box ignored."""
    batch = batch_of(pushes)
    body, rect = push_attachments(problem.spec, problem.sizes[batch.box], batch.side, CollisionConfig())
    poses, pid = sample_flat(batch.paths, 0.05)
    res = sweep(poses, pid, len(batch), (body, rect), Obstacles.from_poses(state.poses, problem.sizes), problem.bounds)
    ignore = np.zeros_like(res.hits)
    ignore[:, box] = True
    return res.free(ignore)


@pytest.mark.parametrize("mode", ["straight", "seeded"])
def test_prerelocations_are_verified_easy_pushes(mode):
    sc = data_scenario("prerelocation")
    problem, planner = _planner(sc, mode)
    state = problem.initial_state()
    found = planner.find(state, 0)
    assert found, f"{mode} found no prerelocation"
    for pre in found:
        assert _independent_free(problem, state, [pre.first, pre.final], 0).all()
        for push in (pre.first, pre.final):
            # The default leg test: the shortest word is CSC with both arcs under a half turn (no loop).
            best = shortest(push.robot_start, push.robot_end, problem.spec.r_push)
            assert int(best.words) < 4
            assert max(best.params[0], best.params[2]) <= math.pi * problem.spec.r_push + 1e-9
            assert push.length == pytest.approx(float(best.lengths))
        assert pre.cost == pytest.approx(pre.first.length + pre.final.length)
        assert np.allclose(pre.first.box_start, state.poses[0])
        assert np.allclose(pre.final.box_start[:2], pre.first.box_end[:2])
        assert np.allclose(pre.final.box_end[:2], problem.goals[0, :2], atol=1e-9)
        assert angle_diff_mod(pre.final.box_end[2], problem.goals[0, 2], math.pi / 2) < 1e-9
        # Letting go is needed exactly when the final push starts on another heading.
        same_heading = abs(math.remainder(pre.final.robot_start[2] - pre.first.robot_end[2], 2 * math.pi)) < 1e-9
        assert pre.regrasp == (not same_heading)
    costs = [p.cost for p in found]
    assert costs == sorted(costs)


def test_straight_mode_slides_along_a_side():
    sc = data_scenario("prerelocation")
    problem, planner = _planner(sc, "straight")
    pre = planner.find(problem.initial_state(), 0)[0]
    t, p, q = pre.first.params
    assert t == pytest.approx(0.0, abs=1e-9)
    assert q == pytest.approx(0.0, abs=1e-9)
    assert p == pytest.approx(round(p / 0.1) * 0.1, abs=1e-9)


def test_seeded_is_cheaper_than_straight_here():
    sc = data_scenario("prerelocation")
    problem, seeded = _planner(sc, "seeded")
    _, straight = _planner(sc, "straight")
    state = problem.initial_state()
    assert seeded.find(state, 0)[0].cost < straight.find(state, 0)[0].cost


def test_refinement_never_makes_it_worse():
    sc = data_scenario("prerelocation")
    problem, coarse = _planner(sc, "seeded", n_refine=0)
    _, refined = _planner(sc, "seeded", n_refine=3)
    state = problem.initial_state()
    assert refined.find(state, 0)[0].cost <= coarse.find(state, 0)[0].cost + 1e-12


def test_objective_equals_leg_lengths_on_valid_grid_points():
    sc = data_scenario("straight_push")
    problem, planner = _planner(sc, "seeded")
    state = problem.initial_state()
    opts = planner.options.seeded(state, 0)
    assert len(opts.z) > 100
    exact = 0
    for i in range(0, len(opts.z), len(opts.z) // 100):
        k, m, q = (int(v) for v in (opts.k[i], opts.m[i], opts.q[i]))
        value = planner.refiner.objective(state, 0, k, m, q)(opts.z[i])
        # Penalties only add; with nothing to overlap, only the circle cover near the walls can add.
        assert value >= opts.cost[i] - 1e-9
        exact += abs(value - opts.cost[i]) < 1e-9
    assert exact >= 80


def test_long_path_leg_test_is_stricter():
    sc = data_scenario("prerelocation")
    problem, strict = _planner(sc, "seeded", leg_test="long_path")
    state = problem.initial_state()
    for pre in strict.find(state, 0):
        for push in (pre.first, pre.final):
            assert bool(is_long_path(push.robot_start, push.robot_end, problem.spec.r_push))
    _, loose = _planner(sc, "seeded")
    assert len(loose.options.seeded(state, 0)) >= len(strict.options.seeded(state, 0))


def test_mode_none_finds_nothing_and_bad_config_is_named():
    sc = data_scenario("prerelocation")
    problem, planner = _planner(sc, "none")
    assert planner.find(problem.initial_state(), 0) == ()
    with pytest.raises(ConfigError, match="grid_step"):
        PrerelocationConfig(grid_step=0.0)
    with pytest.raises(ConfigError, match="mode"):
        _planner(sc, "sideways")


def test_a_box_on_the_goal_is_a_blocker_of_the_final_push():
    sc = data_scenario("goal_occupied")
    problem, planner = _planner(sc, "seeded")
    found = planner.find(problem.initial_state(), 0)
    assert found
    assert all(pre.blockers == (1,) for pre in found)
    # Without blockers allowed there is nothing: b stands on a's goal.
    _, strict = _planner(sc, "seeded", max_blockers=0)
    assert strict.find(problem.initial_state(), 0) == ()


def test_goal_occupied_scenario_is_solved_and_valid():
    from helpers import assert_valid

    from planner.baselines import plan

    sc = data_scenario("goal_occupied")
    result = plan(sc, "boss", time_limit_s=60)
    assert result.success, result.reason
    assert_valid(sc, result)


def test_seeded_mode_also_offers_a_straight_slide():
    sc = data_scenario("prerelocation")
    problem, planner = _planner(sc, "seeded")
    _, pure = _planner(sc, "seeded", straight_candidates=0)
    state = problem.initial_state()
    found, own = planner.find(state, 0), pure.find(state, 0)

    def straight(pre):
        t, _, q = pre.first.params
        return abs(t) < 1e-9 and abs(q) < 1e-9

    assert [p.cost for p in found] == sorted(p.cost for p in found)
    assert len(found) == len(own) + 1
    assert sum(straight(p) for p in found) == sum(straight(p) for p in own) + 1
    with pytest.raises(ConfigError, match="straight_candidates"):
        PrerelocationConfig(straight_candidates=-1)
