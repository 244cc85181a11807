import math
from dataclasses import replace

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


def test_refinement_finds_cheaper_poses_off_the_seeds():
    sc = data_scenario("prerelocation")
    problem, coarse = _planner(sc, "seeded", n_refine=0, straight_candidates=0)
    _, refined = _planner(sc, "seeded", n_refine=3, straight_candidates=0)
    state = problem.initial_state()
    rough, fine = coarse.find(state, 0), refined.find(state, 0)
    # Here Nelder-Mead more than halves the pushing length of the best grid point (2.85 m -> 1.35 m).
    assert fine[0].cost < 0.6 * rough[0].cost
    # The refined poses are none of the seeds: the optimiser moved off the grid and the goal lines.
    seeds = refined.options.seeded(state, 0).z
    for pre in fine:
        assert np.abs(seeds[:, :2] - pre.first.box_end[:2]).max(axis=1).min() > 1e-3
        assert _independent_free(problem, state, [pre.first, pre.final], 0).all()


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

    from planner.registry import plan

    sc = data_scenario("goal_occupied")
    result = plan(sc, "boss", time_limit_s=600)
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


# --------------------------------------------------------------------------------------------------- optimized


def _start_point(state, box, k):
    pose = state.poses[box]
    return np.array([pose[0], pose[1], pose[2] + k * math.pi / 2])


def test_optimized_mode_moves_the_box_from_the_uninformed_start():
    sc = data_scenario("optimized")
    problem, planner = _planner(sc, "optimized")
    state = problem.initial_state()
    (pre,) = planner.find(state, 0)
    assert _independent_free(problem, state, [pre.first, pre.final], 0).all()
    start = state.poses[0]
    # Nelder-Mead left the start, and the point it found is no straight slide of the box.
    assert np.hypot(*(pre.first.box_end[:2] - start[:2])) > 0.3
    t, _, q = pre.first.params
    assert max(abs(t), abs(q)) > 0.1
    # The optimiser improved on the start for the same choices (k, m, q).
    z = np.array([pre.first.box_end[0], pre.first.box_end[1], pre.first.robot_end[2]])
    k = pre.first.side
    m = round((pre.final.robot_start[2] - pre.first.robot_end[2]) / (math.pi / 2)) % 4
    q = round((pre.final.robot_end[2] - problem.goals[0, 2]) / (math.pi / 2)) % 4
    objective = planner.refiner.objective(state, 0, k, m, q, uninformed=True)
    assert objective(z) < objective(_start_point(state, 0, k)) - 1.0


def test_uninformed_objective_penalises_the_start_inside_the_turning_circles():
    from dataclasses import replace

    sc = data_scenario("turn_near_wall")
    problem, planner = _planner(sc, "optimized")
    state = problem.initial_state()
    cfg = planner.config
    r = problem.spec.r_push
    for k, m, q in [(0, 0, 0), (1, 2, 3), (3, 1, 1)]:
        objective = planner.refiner.objective(state, 0, k, m, q, uninformed=True)
        no_circles = replace(objective, circle_penalty=0.0)
        z0 = _start_point(state, 0, k)
        # The start contact pose lies on both circles (distance r_push from each centre): inside both by the margin.
        expected = 2 * cfg.uninformed_circle_penalty * cfg.uninformed_circle_margin
        assert objective(z0) - no_circles(z0) == pytest.approx(expected, abs=1e-9)
        # 1.5 m straight ahead the robot is sqrt(r^2 + 1.5^2) > r + margin from both centres: no penalty.
        ahead = z0 + np.array([1.5 * math.cos(z0[2]), 1.5 * math.sin(z0[2]), 0.0])
        assert math.hypot(r, 1.5) > r + cfg.uninformed_circle_margin
        assert objective(ahead) == pytest.approx(no_circles(ahead), abs=1e-12)
        # Half a metre behind the start the first leg must turn around: its loop is penalised, and more so the
        # farther its arcs go beyond a half turn.
        no_slope = replace(no_circles, loop_slope=0.0)
        behind = z0 - np.array([0.5 * math.cos(z0[2]), 0.5 * math.sin(z0[2]), 0.0])
        assert no_circles(behind) > no_slope(behind) + 1.0
    # The refinement's objective has neither term.
    plain = planner.refiner.objective(state, 0, 0, 0, 0)
    assert (plain.circle_penalty, plain.loop_slope) == (0.0, 0.0)


def test_uninformed_objective_sees_the_walls_but_not_the_other_boxes():
    sc = data_scenario("prerelocation_pair")
    problem, planner = _planner(sc, "optimized")
    state = problem.initial_state()
    z = np.array([state.poses[1, 0], state.poses[1, 1], 0.0])  # the box at the other box's place
    moved = state.moved(1, (3.5, 0.5, 0.0), state.robot)
    uninformed = [planner.refiner.objective(s, 0, 0, 0, 0, uninformed=True)(z) for s in (state, moved)]
    assert uninformed[0] == uninformed[1]
    refining = [planner.refiner.objective(s, 0, 0, 0, 0)(z) for s in (state, moved)]
    assert refining[0] > refining[1] + 1.0
    # The optima depend on the box's pose alone: found once, the same in both states.
    first = planner.options.uninformed_points(state, 0)
    assert planner.options.uninformed_points(moved, 0) is first
    assert len(first[0]) == 16


def test_the_uninformed_terms_move_the_optimum_off_the_no_prerelocation_point():
    from helpers import assert_valid

    from planner.registry import plan

    # A box 0.8 m from a goal turned 0.73 rad, next to a wall: the direct push loops out of the workspace.
    sc = data_scenario("turn_near_wall")
    _, without = _planner(sc, "optimized", uninformed_circle_penalty=0.0, uninformed_loop_slope=0.0)
    problem, planner = _planner(sc, "optimized")
    state = problem.initial_state()
    # Without the two terms every optimisation stays where J is least, the start (no prerelocation), or ends
    # where the exact checks fail.
    assert without.find(state, 0) == ()
    (pre,) = planner.find(state, 0)
    assert _independent_free(problem, state, [pre.first, pre.final], 0).all()
    result = plan(sc, "relopush-bo", time_limit_s=60)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert [s.role for s in result.steps if s.kind == "push"] == ["prerelocation", "delivery"]
    assert result.metrics.push_length_m == pytest.approx(pre.cost, abs=1e-6)
    # The paper's point on this box: the seeded optimisation (boss) finds a shorter prerelocation.
    boss = plan(sc, "boss", time_limit_s=60)
    assert_valid(sc, boss)
    assert boss.metrics.push_length_m < result.metrics.push_length_m - 0.3


def test_optimized_planner_plans_its_prerelocation():
    from helpers import assert_valid

    from planner.registry import plan

    sc = data_scenario("optimized")
    result = plan(sc, "relopush-bo", time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert [s.role for s in result.steps if s.kind == "push"] == ["prerelocation", "delivery"]
    # Its own prerelocation, not the seeded one (boss pushes 1.86 m here) nor a straight slide (relopush 2.01 m).
    assert result.metrics.push_length_m == pytest.approx(3.148, abs=1e-3)


# --------------------------------------------------------------------------------------------------- reuse


def _counting_find(monkeypatch):
    calls = []
    find = PrerelocationPlanner.find

    def counted(self, state, box, thorough=False):
        calls.append(box)
        return find(self, state, box, thorough)

    monkeypatch.setattr(PrerelocationPlanner, "find", counted)
    return calls


@pytest.mark.parametrize("reuse", [False, True])
def test_reused_prerelocations_give_the_same_plan_with_one_search(monkeypatch, reuse):
    from dataclasses import replace

    from helpers import assert_valid

    from planner.registry import resolve_planner
    from planner.search import Search

    sc = data_scenario("prerelocation_pair")
    # Every box built at every node (lazy: off), so that b1 is built at the root and again after b2's delivery;
    # the plain cost order, whose only prerelocation searches are the search's own (the goal-conflict charge
    # asks every box alone, and a box alone may search some too).
    full = replace(resolve_planner("boss"), lazy="off", goal_conflict_m=0.0)
    config = replace(full, prerelocation=replace(full.prerelocation, reuse=reuse))
    calls = _counting_find(monkeypatch)
    result = Search.create(sc, config).run()
    assert result.success, result.reason
    assert_valid(sc, result)
    # b2 is delivered first; b1 stands where it stood, so with reuse its prerelocations are not searched again.
    assert [(s.object, s.role) for s in result.steps if s.kind == "push"] == [
        ("b2", "delivery"), ("b1", "prerelocation"), ("b1", "delivery")]  # fmt: skip
    assert calls == ([0] if reuse else [0, 0])
    plain = Search.create(sc, full).run()
    assert result.to_dict()["steps"] == plain.to_dict()["steps"]


def test_reuse_keeps_the_prerelocations_whose_pushes_stay_free(monkeypatch):
    from dataclasses import replace

    from planner.registry import resolve_planner
    from planner.search import Search

    sc = data_scenario("prerelocation_pair")
    config = resolve_planner("boss")
    search = Search.create(sc, replace(config, prerelocation=replace(config.prerelocation, reuse=True)))
    builder, state = search.builder, search.problem.initial_state()
    calls = _counting_find(monkeypatch)
    first = builder.prerelocations_of(state, 0)
    assert len(first) == 3
    assert calls == [0]
    # b2 moves away from every push: the same objects come back without a search.
    away = state.moved(1, (3.5, 1.0, 0.0), state.robot)
    assert builder.prerelocations_of(away, 0) == first
    assert calls == [0]
    # b2 moves onto the second one's final push (70% along, where its re-approach stays free, so that only the
    # swept check of the pushes drops it); the others are kept (their re-approaches checked again, so they may
    # come back with another manoeuvre, but with the same pushes).
    path = first[1].final.box_path()
    at = path[int(0.7 * (len(path) - 1))]
    onto = state.moved(1, (at[0], at[1], 0.0), state.robot)
    assert search.context.prerelocations.refresh(onto, 0, first[1]) is not None
    kept = builder.prerelocations_of(onto, 0)
    assert [k.first for k in kept] == [first[0].first, first[2].first]
    assert calls == [0]


def test_refresh_replaces_a_blocked_reapproach_with_a_free_manoeuvre():
    from relopush_env.geometry import overlap_depth, rect_corners

    sc = data_scenario("prerelocation_pair")
    problem, planner = _planner(sc, "seeded")
    state = problem.initial_state()
    pre = planner.find(state, 0)[0]
    assert pre.regrasp
    assert pre.reapproach is not None
    assert planner.refresh(state, 0, pre) is pre
    # b2 now stands on the middle of the re-approach (not on the pushes, which are the caller's to check).
    mid = pre.reapproach[len(pre.reapproach) // 2, :2]
    moved = state.moved(1, (mid[0], mid[1], 0.0), state.robot)
    box = rect_corners(np.array([mid[0], mid[1], 0.0]), 0.15, 0.15)[None]
    assert overlap_depth(problem.spec.footprint.corners(pre.reapproach[:, :3]), box).max() > 0.1
    new = planner.refresh(moved, 0, pre)
    assert new is not None
    assert new is not pre
    assert new.first is pre.first
    assert new.final is pre.final
    assert overlap_depth(problem.spec.footprint.corners(new.reapproach[:, :3]), box).max() < 0.0
    assert np.allclose(new.reapproach[0, :3], pre.first.robot_end)
    assert np.allclose(new.reapproach[-1, :3], pre.reapproach[-1, :3])


# --------------------------------------------------------------------------------------------------- degenerate


def test_no_prerelocation_ends_on_the_goal_or_starts_where_the_box_stands():
    # The goal (1.2, 2.7, 0) is a point of the seeded grid: the first push onto it used to be kept as a
    # "prerelocation" with an empty final push, beside the direct push that is the same Dubins path.
    sc = data_scenario("goal_on_grid")
    for mode in ("seeded", "optimized", "straight"):
        problem, planner = _planner(sc, mode)
        for pre in planner.find(problem.initial_state(), 0):
            assert min(pre.first.length, pre.final.length) > 1e-3, mode
    problem, planner = _planner(sc, "seeded")
    grid = planner.options.grid_points(problem.initial_state().poses[0], problem.goals[0])
    assert (np.abs(grid - problem.goals[0]).max(axis=1) < 1e-12).any()


def test_a_prerelocation_candidate_is_two_real_pushes():
    from dataclasses import replace

    from helpers import assert_valid

    from planner.registry import resolve_planner
    from planner.search import Search

    sc = data_scenario("goal_on_grid")

    class PrerelocationsFirst:
        def score_boxes(self, node):
            return [0.0] * len(node.boxes_left)

        def score_candidates(self, node, candidates):
            return [(c.kind != "prerelocation") * 1000.0 + c.cost for c in candidates]

    # A scorer orders the search only when boxes are not built by cost bounds and no charge is added to costs.
    config = replace(resolve_planner("boss"), lazy="off", goal_conflict_m=0.0)
    search = Search.create(sc, config, PrerelocationsFirst())
    for cand in search.builder.build(search.problem.initial_state()).candidates:
        assert all(push.length > 1e-3 for leg in cand.legs for push in leg.pushes)
    result = search.run()
    assert result.success, result.reason
    assert_valid(sc, result)
    pushes = [s for s in result.steps if s.kind == "push"]
    assert [s.role for s in pushes] == ["prerelocation", "delivery"]
    assert all(len(s.path) >= 2 for s in pushes)


def test_the_grid_follows_the_box_in_a_large_room():
    from planner.prerelocation.options import GRID_REACH_M, MAX_GRID_POINTS

    sc = data_scenario("goal_on_grid")
    problem, planner = _planner(sc, "seeded")
    start, goal = problem.initial_state().poses[0], problem.goals[0]
    whole = planner.options.grid_points(start, goal)  # a small room: the window covers it whole
    b, cfg = problem.bounds, planner.options.config
    assert whole[:, 0].min() == pytest.approx(b.x_min + cfg.margin)
    assert whole[:, 0].max() == pytest.approx(b.x_max - cfg.margin, abs=cfg.grid_step)
    big = replace(sc, workspace=replace(sc.workspace, x_max=1000.0, y_max=1000.0))
    problem, planner = _planner(big, "seeded")
    grid = planner.options.grid_points(start, goal)
    assert len(grid) <= MAX_GRID_POINTS
    lo, hi = np.minimum(start[:2], goal[:2]) - GRID_REACH_M, np.maximum(start[:2], goal[:2]) + GRID_REACH_M
    assert (grid[:, :2] >= lo).all()
    assert (grid[:, :2] <= hi).all()
    # The same points as the small room's where both rooms have them.
    assert {tuple(p) for p in np.round(whole, 9)} <= {tuple(p) for p in np.round(grid, 9)}
    far = planner.options.grid_points(np.array([900.0, 900.0, 0.0]), np.array([100.0, 100.0, 0.0]))
    assert len(far) <= MAX_GRID_POINTS  # a window of 812 m a side, sampled coarser
