"""Transit planner: known answers, the contact-start and pre-push-goal cases, failures, determinism.

Every returned path is re-verified here with checks independent of the planner (relopush_env.geometry only).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.motion import transit
from planner.motion.reeds_shepp import reeds_shepp_lengths
from planner.motion.transit import TransitConfig, TransitResult, TransitWorld, plan_transit
from relopush_env.config import from_mapping
from relopush_env.errors import ConfigError
from relopush_env.geometry import Bounds, overlap_depth, rect_corners, rects_inside, wrap_angle
from relopush_env.robot import load_robot_spec
from relopush_env.scenario import load_scenario

SPEC = load_robot_spec("mushr")
R = SPEC.r_free
BOSS = Bounds(0.0, 0.0, 4.0, 5.2)
EMPTY = np.zeros((0, 4, 2))


def boxes(*poses: tuple[float, float, float], size: float = 0.15) -> np.ndarray:
    return rect_corners(np.array(poses, dtype=float), size, size)


def robot_at(box: tuple[float, float, float], side: int, offset: float) -> np.ndarray:
    """Robot pose ``offset`` behind the box centre pushing side ``side`` (DESIGN section 2)."""
    psi = box[2] + side * math.pi / 2
    return np.array([box[0] - offset * math.cos(psi), box[1] - offset * math.sin(psi), float(wrap_angle(psi))])


def verify(res: TransitResult, world: TransitWorld, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Check the Plan contract of a transit path independently of the planner; return the path."""
    assert res.success, res.reason
    assert res.reason is None
    path = res.path
    assert path is not None
    assert path.ndim == 2
    assert path.shape[1] == 4
    assert np.isfinite(path).all()
    np.testing.assert_array_equal(path[0, :3], start)
    np.testing.assert_array_equal(path[-1, :3], goal)
    assert set(np.unique(path[:, 3])) <= {-1.0, 1.0}
    corners = SPEC.footprint.corners(path[:, :3])
    assert rects_inside(corners, world.bounds, margin=-1e-6).all(), "footprint leaves the workspace"
    if len(world.obstacles):
        depth = overlap_depth(corners[:, None], world.obstacles[None])
        assert depth.max() <= 1e-6, f"footprint penetrates a box by {depth.max():.2e} m"
    d = np.diff(path[:, :2], axis=0)
    chord = np.hypot(d[:, 0], d[:, 1])
    assert chord.max() <= 0.05 + 1e-12, f"samples {chord.max():.4f} m apart"
    dyaw = wrap_angle(np.diff(path[:, 2]))
    # Between samples the robot moves on an arc of radius >= r_free: the heading turns at most 2 asin(c / 2r).
    assert (np.abs(dyaw) <= 2.0 * np.arcsin(np.minimum(chord / (2.0 * R), 1.0)) + 1e-9).all(), "turns too tightly"
    # The motion agrees with the direction flag (dir of row i: the travel from row i - 1 to row i).
    mid = path[:-1, 2] + 0.5 * dyaw
    along = d[:, 0] * np.cos(mid) + d[:, 1] * np.sin(mid)
    moving = chord > 1e-9
    assert (np.sign(along[moving]) == path[1:, 3][moving]).all(), "motion disagrees with the dir flag"
    assert (np.abs(dyaw[~moving]) < 1e-9).all(), "turns in place"
    # The reported length is the arc length of the samples, and no shorter than either lower bound.
    half = np.abs(dyaw) / 2.0
    arc = np.where(half > 1e-12, chord * half / np.maximum(np.sin(half), 1e-300), chord)
    assert res.length_m == pytest.approx(arc.sum(), rel=1e-6, abs=1e-9)
    assert res.length_m >= float(reeds_shepp_lengths(start, goal, R)[0]) - 1e-9
    assert res.length_m >= float(world.grid_heuristic(start[None], goal)[0]) - 1e-9
    return path


def plan_and_verify(world: TransitWorld, start: ArrayLikeT, goal: ArrayLikeT) -> tuple[TransitResult, np.ndarray]:
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    res = plan_transit(world, s, g)
    return res, verify(res, world, s, g)


ArrayLikeT = tuple[float, float, float] | np.ndarray


# --------------------------------------------------------------------------------------------------- known answers


def test_empty_world_gives_the_reeds_shepp_path() -> None:
    world = TransitWorld(Bounds(0.0, 0.0, 10.0, 10.0), EMPTY, SPEC)
    rng = np.random.default_rng(0)
    for _ in range(10):
        s = np.array([rng.uniform(4, 6), rng.uniform(4, 6), rng.uniform(-np.pi, np.pi)])
        g = np.array([rng.uniform(4, 6), rng.uniform(4, 6), rng.uniform(-np.pi, np.pi)])
        res, _ = plan_and_verify(world, s, g)
        assert res.length_m == pytest.approx(float(reeds_shepp_lengths(s, g, R)[0]), abs=1e-9)


def test_empty_workspace_near_walls_is_close_to_reeds_shepp() -> None:
    world = TransitWorld(BOSS, EMPTY, SPEC)
    for s, g in [
        ((0.5, 0.4, 0.0), (0.5, 0.4, math.pi)),
        ((0.4, 4.8, -1.0), (3.6, 4.8, 1.0)),
        ((3.6, 0.4, 3.0), (2.0, 2.6, 0.0)),
    ]:
        res, _ = plan_and_verify(world, s, g)
        rs = float(reeds_shepp_lengths(s, g, R)[0])
        assert rs - 1e-9 <= res.length_m <= 2.0 * rs + 0.5


def test_straight_ahead_and_straight_behind() -> None:
    world = TransitWorld(BOSS, boxes((3.0, 4.0, 0.3), (1.0, 4.5, 0.0)), SPEC)
    res, path = plan_and_verify(world, (1.0, 1.0, 0.0), (3.0, 1.0, 0.0))
    assert res.length_m == pytest.approx(2.0, abs=1e-12)
    assert (path[:, 3] == 1.0).all()
    res, path = plan_and_verify(world, (2.0, 2.0, 0.4), (2.0 - 0.7 * math.cos(0.4), 2.0 - 0.7 * math.sin(0.4), 0.4))
    assert res.length_m == pytest.approx(0.7, abs=1e-12)
    assert (path[:, 3] == -1.0).all()


def test_facing_a_wall_requires_reverse() -> None:
    world = TransitWorld(BOSS, EMPTY, SPEC)
    start = (2.0, 5.2 - 0.02 - SPEC.front_overhang, math.pi / 2)  # bumper 2 cm from the top wall
    _, path = plan_and_verify(world, start, (1.0, 4.6, math.pi))
    assert path[1, 3] == -1.0  # the only way out is backwards


# --------------------------------------------------------------------------------------------------- the hard cases


def test_contact_start_backs_away() -> None:
    box = (2.0, 2.6, 0.3)
    world = TransitWorld(BOSS, boxes(box, (2.3, 3.0, 0.0), (1.5, 2.2, 0.5)), SPEC)
    start = robot_at(box, 0, SPEC.contact_offset(0.075))  # bumper touching the box face: zero gap
    assert world.is_free(start[None])[0]
    assert not world.lookup_free(start[None])[0]  # the lookup cannot decide a contact; the exact check does
    assert not world.is_free((start + np.array([1e-4 * math.cos(0.3), 1e-4 * math.sin(0.3), 0.0]))[None])[0]
    for goal in [(1.0, 1.0, math.pi / 2), (3.0, 4.0, 0.0), (1.0, 4.5, math.pi)]:
        _, path = plan_and_verify(world, start, goal)
        assert path[1, 3] == -1.0


def test_pre_push_goal_next_to_a_wall() -> None:
    target = (0.4, 2.6, 0.0)  # box face 0.325 m from the left wall; a neighbour box 0.28 m from the robot's side
    world = TransitWorld(BOSS, boxes(target, (0.9, 2.2, 0.0), (0.4, 3.0, 0.0)), SPEC)
    goal = robot_at(target, 1, SPEC.prepush_offset(0.075))  # bumper 1 cm below the box, pushing +y
    corners = SPEC.footprint.corners(goal)
    gap = float(-overlap_depth(corners, world.obstacles[0]))
    assert gap == pytest.approx(SPEC.prepush_gap, abs=1e-9)
    for start in [(2.0, 1.0, 0.0), (3.0, 4.0, math.pi / 2), (0.5, 0.4, 0.0)]:
        plan_and_verify(world, start, goal)


def test_pre_push_goal_in_a_lane_between_boxes() -> None:
    target = (2.0, 3.0, 0.0)  # the lane to its west face is 0.45 m wide between four boxes
    world = TransitWorld(
        BOSS, boxes(target, (1.65, 3.3, 0.0), (1.65, 2.7, 0.0), (1.25, 3.3, 0.0), (1.25, 2.7, 0.0)), SPEC
    )
    goal = robot_at(target, 0, SPEC.prepush_offset(0.075))
    res, _ = plan_and_verify(world, (0.5, 0.4, 0.0), goal)
    assert res.n_expanded > 1  # not a single shot: the approach needs the search


def test_contact_start_to_pre_push_goal_in_a_published_instance() -> None:
    sc = load_scenario("boss-13#0")
    sizes, poses = sc.box_sizes(), sc.box_poses()
    poses[1] = sc.goal_poses()[1]  # b2 was just delivered to its goal (3.65, 3.72) with side 0
    world = TransitWorld(sc.workspace.bounds, rect_corners(poses, sizes[:, 0], sizes[:, 1]), SPEC)
    start = robot_at(tuple(poses[1]), 0, SPEC.contact_offset(0.075))
    goal = robot_at(tuple(poses[4]), 0, SPEC.prepush_offset(0.075))  # behind b5
    assert world.is_free(np.array([start, goal])).all()
    plan_and_verify(world, start, goal)


def test_clearance_is_kept_away_from_the_start_and_goal() -> None:
    cfg = TransitConfig(clearance=0.03)
    obstacles = boxes((2.0, 2.6, 0.0), (1.4, 3.4, 0.4), (2.6, 1.8, 0.8))
    world = TransitWorld(BOSS, obstacles, SPEC, cfg)
    start, goal = np.array([0.6, 0.6, 0.5]), np.array([3.2, 4.4, 1.2])
    _, path = plan_and_verify(world, start, goal)
    far = (np.hypot(*(path[:, :2] - start[:2]).T) > cfg.contact_zone) & (
        np.hypot(*(path[:, :2] - goal[:2]).T) > cfg.contact_zone
    )
    assert world.is_free(path[far, :3], clearance=cfg.clearance).all()


# --------------------------------------------------------------------------------------------------- failures


def test_infeasible_queries_fail_at_once_with_a_reason() -> None:
    box = (2.0, 2.6, 0.0)
    world = TransitWorld(BOSS, boxes(box), SPEC)
    free = (1.0, 1.0, 0.0)
    cases = {
        "start outside the workspace": ((0.05, 1.0, 0.0), free),
        "goal outside the workspace": (free, (3.9, 1.0, 0.0)),
        "start in collision": ((1.8, 2.6, 0.0), free),
        "goal in collision": (free, (2.0, 2.6, 1.0)),
    }
    for reason, (s, g) in cases.items():
        res = plan_transit(world, s, g)
        assert not res.success
        assert res.path is None
        assert res.reason == reason
        assert res.n_expanded == 0
        assert res.length_m == 0.0


def test_enclosed_goal_fails_without_searching() -> None:
    ring = [
        (2.0 + 0.75 * math.cos(a), 2.6 + 0.75 * math.sin(a), a) for a in np.linspace(0, 2 * math.pi, 18, endpoint=False)
    ]
    world = TransitWorld(BOSS, boxes(*ring, size=0.25), SPEC)
    goal = (2.0, 2.6, 0.3)
    assert world.is_free(np.array([goal]))[0]
    res = plan_transit(world, (0.5, 0.4, 0.0), goal)
    assert res.reason == "no path"
    assert res.n_expanded == 0


def _pocket() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A pre-push goal between four boxes and a start on the far side: hundreds of expansions from the start."""
    target = (2.0, 3.0, 0.0)
    obstacles = boxes(target, (1.65, 3.3, 0.0), (1.65, 2.7, 0.0), (1.25, 3.3, 0.0), (1.25, 2.7, 0.0))
    return obstacles, np.array([3.0, 1.0, math.pi]), robot_at(target, 0, SPEC.prepush_offset(0.075))


def test_budgets_end_the_search_with_a_reason() -> None:
    obstacles, start, goal = _pocket()
    world = TransitWorld(BOSS, obstacles, SPEC, TransitConfig(max_expansions=40, time_limit_s=60.0))
    res = plan_transit(world, start, goal)
    assert res.reason == "expansion budget exhausted (40)"
    assert res.n_expanded == 40
    world = TransitWorld(BOSS, obstacles, SPEC, TransitConfig(time_limit_s=1e-9))
    res = plan_transit(world, start, goal)
    assert res.reason is not None
    assert res.reason.startswith("time limit (1e-09 s) reached after")


def test_the_search_from_the_goal_takes_over_when_the_start_side_runs_out() -> None:
    obstacles, start, goal = _pocket()
    only_ahead = plan_transit(TransitWorld(BOSS, obstacles, SPEC, TransitConfig(forward_expansions=1500)), start, goal)
    verify(only_ahead, TransitWorld(BOSS, obstacles, SPEC), start, goal)
    assert only_ahead.n_expanded > 100
    world = TransitWorld(BOSS, obstacles, SPEC, TransitConfig(forward_expansions=20))
    both = plan_transit(world, start, goal)
    path = verify(both, world, start, goal)  # the time-reversed path keeps the contract: ends, dir flags, arcs
    assert both.n_expanded > 20  # the search from the goal ran
    # It pays the same costs (reverse driving penalised), so it does not drive backwards more than the other.
    reverse = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)[path[1:, 3] < 0].sum()
    assert reverse <= 0.5 * both.length_m
    again = plan_transit(TransitWorld(BOSS, obstacles, SPEC, TransitConfig(forward_expansions=20)), start, goal)
    assert again.path is not None
    np.testing.assert_array_equal(again.path, path)


def test_a_search_from_the_goal_that_runs_out_of_nodes_hands_back_to_the_start(monkeypatch: pytest.MonkeyPatch) -> None:
    # Its lattice starts in the gap and proves nothing: the search from the start resumes where it paused.
    obstacles, start, goal = _pocket()
    alone = plan_transit(TransitWorld(BOSS, obstacles, SPEC, TransitConfig(forward_expansions=1500)), start, goal)
    real = transit._search

    def stuck(q: transit._Query, t0: float) -> transit._Searching:
        if q.backward:
            return transit._fail("no path", 7, t0)
        return (yield from real(q, t0))

    monkeypatch.setattr(transit, "_search", stuck)
    world = TransitWorld(BOSS, obstacles, SPEC, TransitConfig(forward_expansions=20))
    resumed = plan_transit(world, start, goal)
    verify(resumed, world, start, goal)
    assert resumed.path is not None
    assert alone.path is not None
    np.testing.assert_array_equal(resumed.path, alone.path)
    assert resumed.n_expanded == alone.n_expanded + 7


def test_the_budget_is_shared_by_both_searches() -> None:
    obstacles, start, goal = _pocket()
    cfg = TransitConfig(max_expansions=30, forward_expansions=10, time_limit_s=60.0)
    res = plan_transit(TransitWorld(BOSS, obstacles, SPEC, cfg), start, goal)
    assert (res.reason, res.n_expanded) == ("expansion budget exhausted (30)", 30)
    # Without reverse the car cannot be driven back in time: the search from the start has the whole budget.
    cfg = TransitConfig(forward_expansions=10, reverse=False, waypoint_shots=False)
    corner = (0.4, 4.8, 0.0)
    res = plan_transit(TransitWorld(BOSS, obstacles, SPEC, cfg), corner, goal)
    verify(res, TransitWorld(BOSS, obstacles, SPEC, cfg), np.array(corner), goal)
    assert res.n_expanded > 10


def test_start_equal_to_goal() -> None:
    world = TransitWorld(BOSS, EMPTY, SPEC)
    res = plan_transit(world, (1.0, 1.0, 0.2), (1.0, 1.0, 0.2))
    assert res.success
    assert res.length_m == 0.0
    assert res.path is not None
    assert res.path.shape == (1, 4)


def test_bad_poses_raise() -> None:
    world = TransitWorld(BOSS, EMPTY, SPEC)
    with pytest.raises(ValueError, match="start"):
        plan_transit(world, (1.0, math.nan, 0.0), (2.0, 2.0, 0.0))
    with pytest.raises(ValueError, match="goal"):
        plan_transit(world, (1.0, 1.0, 0.0), (2.0, 2.0))


# --------------------------------------------------------------------------------------------------- determinism


def test_same_query_same_path() -> None:
    sc = load_scenario("boss-13#0")
    obstacles = rect_corners(sc.box_poses(), 0.15, 0.15)
    start = np.asarray(sc.robot.pose)
    goal = robot_at(tuple(sc.box_poses()[1]), 0, SPEC.prepush_offset(0.075))
    world = TransitWorld(sc.workspace.bounds, obstacles, SPEC)
    first = plan_transit(world, start, goal)
    again = plan_transit(world, start, goal)
    fresh = plan_transit(TransitWorld(sc.workspace.bounds, obstacles, SPEC), start, goal)
    verify(first, world, start, goal)
    assert first.n_expanded > 1
    for other in (again, fresh):
        assert other.path is not None
        assert first.path is not None
        np.testing.assert_array_equal(other.path, first.path)
        assert other.n_expanded == first.n_expanded
        assert other.length_m == first.length_m
    # When the expansion budget is the binding limit the outcome does not depend on timing either.
    cfg = TransitConfig(max_expansions=3, time_limit_s=60.0)
    a = plan_transit(TransitWorld(sc.workspace.bounds, obstacles, SPEC, cfg), start, goal)
    b = plan_transit(TransitWorld(sc.workspace.bounds, obstacles, SPEC, cfg), start, goal)
    assert (a.reason, a.n_expanded) == (b.reason, b.n_expanded) == ("expansion budget exhausted (3)", 3)


# --------------------------------------------------------------------------------------------------- world, config


def test_lookup_free_implies_exactly_free_with_clearance() -> None:
    sc = load_scenario("boss-13#1")
    world = TransitWorld(sc.workspace.bounds, rect_corners(sc.box_poses(), 0.15, 0.15), SPEC)
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(0, 4, 20000), rng.uniform(0, 5.2, 20000), rng.uniform(-np.pi, np.pi, 20000)])
    look = world.lookup_free(poses)
    assert look.mean() > 0.4
    assert world.is_free(poses[look], clearance=world.config.clearance).all()


def test_config_loads_strictly() -> None:
    cfg = from_mapping(TransitConfig, {"resolution": 0.1, "approach_lengths": [0.2, 0.4], "max_expansions": 500})
    assert cfg.approach_lengths == (0.2, 0.4)
    assert cfg.max_expansions == 500
    with pytest.raises(ConfigError, match="unknown key 'resolutoin'"):
        from_mapping(TransitConfig, {"resolutoin": 0.1})
    with pytest.raises(ConfigError, match="max_expansions"):
        from_mapping(TransitConfig, {"max_expansions": 1.5})
    for bad in ({"sample_step": 0.06}, {"reverse_penalty": 0.5}, {"steering_samples": 4}, {"clearance": -0.01},
                {"forward_expansions": 0},
                {"primitive_length": 0.1}, {"short_primitive_length": 0.5}, {"approach_lengths": [0.0]},
                {"heading_bins": 0}):  # fmt: skip
        key = next(iter(bad))
        with pytest.raises(ConfigError, match=key):
            TransitConfig(**bad)


def test_world_rejects_bad_obstacles() -> None:
    with pytest.raises(ConfigError, match="obstacles"):
        TransitWorld(BOSS, np.zeros((2, 3, 2)), SPEC)


def test_waypoint_shots_find_a_detour_without_searching() -> None:
    # A wall of boxes between start and goal blocks the direct Reeds-Shepp shot; one waypoint gets around it.
    wall = boxes(*[(2.0, y, 0.0) for y in np.arange(2.3, 2.91, 0.15)])
    start, goal = (1.0, 2.6, 0.0), (3.0, 2.6, 0.0)
    world = TransitWorld(BOSS, wall, SPEC)
    assert float(reeds_shepp_lengths(np.array([start]), np.array([goal]), R)[0]) == pytest.approx(2.0)
    res, _ = plan_and_verify(world, start, goal)
    assert res.n_expanded == 0
    searched = TransitWorld(BOSS, wall, SPEC, TransitConfig(waypoint_shots=False))
    res_search, _ = plan_and_verify(searched, start, goal)
    assert res_search.n_expanded > 0


def test_per_query_budget_overrides_the_world_budget() -> None:
    target = (2.0, 3.0, 0.0)
    obstacles = boxes(target, (1.65, 3.3, 0.0), (1.65, 2.7, 0.0), (1.25, 3.3, 0.0), (1.25, 2.7, 0.0))
    goal = robot_at(target, 0, SPEC.prepush_offset(0.075))
    world = TransitWorld(BOSS, obstacles, SPEC, TransitConfig(waypoint_shots=False, time_limit_s=60.0))
    res = plan_transit(world, (3.0, 1.0, math.pi), goal, max_expansions=25)
    assert res.reason == "expansion budget exhausted (25)"


# --------------------------------------------------------------------------------------------------- size and time


def _in_room(side: float):
    """boss-8#0's boxes, goals and robot in a square room of ``side`` metres (DESIGN allows rooms up to 1 km)."""
    from dataclasses import replace

    from relopush_env.scenario import Workspace

    sc = load_scenario("boss-8#0")
    return replace(sc, workspace=Workspace(0.0, 0.0, side, side))


def _cells(world: TransitWorld) -> tuple[int, int]:
    ny, nx = world.heuristic_shape
    return int(np.prod(world.cspace.shape)), nx * ny


def test_grids_follow_the_boxes_not_the_room() -> None:
    from planner.motion.transit import HEURISTIC_SHARE
    from planner.transit_cache import TransitCache
    from planner.world import Problem

    config = TransitConfig()
    shapes = {}
    for side in (100.0, 1000.0):
        problem = Problem.from_scenario(_in_room(side))
        state = problem.initial_state()
        world = TransitCache(problem, config).world(state)
        anchors = np.concatenate([state.poses[:, :2], problem.goals[:, :2], state.robot[None, :2]])
        lo, hi = anchors.min(axis=0), anchors.max(axis=0)
        # The region: 6 m around the boxes, goals and robot, inside the room (the walls at 0 cut it).
        assert world.region == Bounds(0.0, 0.0, hi[0] + 6.0, hi[1] + 6.0)
        assert lo.min() < 6.0
        cspace, heuristic = _cells(world)
        assert cspace <= config.max_grid_cells
        assert heuristic <= HEURISTIC_SHARE * config.max_grid_cells
        shapes[side] = (world.cspace.shape, world.heuristic_shape, world.cspace.resolution)
        # A query among the boxes is answered and exactly collision-free in the room's workspace.
        goal = robot_at(tuple(state.poses[4]), 1, SPEC.prepush_offset(0.075))
        plan_and_verify(world, state.robot, goal)
        # The search keeps the robot in the region: a goal far outside it is refused at once, with the reason.
        far = np.array([50.0, 50.0, 0.0])
        res = plan_transit(world, state.robot, far)
        assert res.reason == f"goal outside the planning region [0, {hi[0] + 6:g}] x [0, {hi[1] + 6:g}] m"
        assert res.n_expanded == 0
    # The same grids in a room of 100 m and of 1 km: memory depends on the boxes' neighbourhood only.
    assert shapes[100.0] == shapes[1000.0]


def test_a_region_beyond_the_budget_is_tabulated_coarser() -> None:
    # Two boxes 900 m apart in a 1 km room: the region is the whole room; the lookup keeps to the budget with
    # coarser cells (still conservative: the path below is verified exactly) and so does the heuristic grid.
    from planner.motion.transit import HEURISTIC_SHARE, planning_region

    config = TransitConfig(max_grid_cells=2_000_000)
    room = Bounds(0.0, 0.0, 1000.0, 1000.0)
    obstacles = boxes((50.0, 50.0, 0.0), (950.0, 950.0, 0.3))
    region = planning_region(room, [(50.0, 50.0), (950.0, 950.0)], config.region_margin)
    assert region == Bounds(44.0, 44.0, 956.0, 956.0)
    world = TransitWorld(room, obstacles, SPEC, config, region=region)
    cspace, heuristic = _cells(world)
    assert 0.9 * config.max_grid_cells < cspace <= config.max_grid_cells
    assert heuristic <= HEURISTIC_SHARE * config.max_grid_cells
    assert world.cspace.resolution > config.cspace_resolution
    start = robot_at((50.0, 50.0, 0.0), 0, SPEC.prepush_offset(0.075))
    plan_and_verify(world, start, np.array([51.0, 49.0, 1.0]))
    # Within the budget nothing changes: the published room is tabulated whole, at the configured cells.
    published = TransitWorld(BOSS, obstacles[:0], SPEC)
    assert published.region == BOSS
    assert published.cspace.shape == (72, 260, 200)
    assert published.cspace.resolution == TransitConfig().cspace_resolution


def test_a_deadline_stops_construction_and_queries() -> None:
    class StopError(Exception):
        pass

    calls: list[int] = []

    def count() -> None:
        calls.append(1)

    def stop() -> None:
        raise StopError

    sc = load_scenario("boss-8#0")
    obstacles = rect_corners(sc.box_poses(), 0.15, 0.15)
    TransitWorld(BOSS, obstacles, SPEC, deadline=count)
    assert len(calls) == 2 * len(sc.objects) + 72 // 8  # per box in each grid, per chunk of heading bins
    with pytest.raises(StopError):
        TransitWorld(BOSS, obstacles, SPEC, deadline=stop)
    # A query that searches (the lane of test_pre_push_goal_in_a_lane_between_boxes) calls it every 16 expansions.
    target = (2.0, 3.0, 0.0)
    lane = TransitWorld(
        BOSS, boxes(target, (1.65, 3.3, 0.0), (1.65, 2.7, 0.0), (1.25, 3.3, 0.0), (1.25, 2.7, 0.0)), SPEC
    )
    start, goal = np.array([0.5, 0.4, 0.0]), robot_at(target, 0, SPEC.prepush_offset(0.075))
    calls.clear()
    res = plan_transit(lane, start, goal, deadline=count)
    assert res.success
    assert len(calls) == res.n_expanded // 16 + 1
    with pytest.raises(StopError):
        plan_transit(lane, start, goal, deadline=stop)


def test_region_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match=r"transit: region_margin must be a number >= 0, got -1\.0"):
        TransitConfig(region_margin=-1.0)
    with pytest.raises(ConfigError, match="transit: max_grid_cells must be an integer >= 100000, got 10"):
        TransitConfig(max_grid_cells=10)
    with pytest.raises(ConfigError, match="lies outside the workspace"):
        TransitWorld(BOSS, EMPTY, SPEC, region=Bounds(10.0, 10.0, 12.0, 12.0))
    with pytest.raises(ConfigError, match="finite non-empty rectangle"):
        TransitWorld(Bounds(0.0, 0.0, math.inf, 1.0), EMPTY, SPEC)


def test_rooms_no_larger_than_the_margin_are_covered_whole() -> None:
    # Whatever the boxes, goals and robot, a room whose sides are at most region_margin is planned in whole: the
    # published (4 x 5.4 m at most) and generated (6 m at most) families plan exactly as without regions.
    from planner.motion.transit import planning_region

    margin = TransitConfig().region_margin
    rng = np.random.default_rng(3)
    for _ in range(200):
        room = Bounds(0.0, 0.0, float(rng.uniform(0.5, margin)), float(rng.uniform(0.5, margin)))
        points = rng.uniform((0.0, 0.0), (room.x_max, room.y_max), size=(int(rng.integers(1, 5)), 2))
        assert planning_region(room, points, margin) == room
    big = Bounds(0.0, 0.0, margin + 0.5, 4.0)
    assert planning_region(big, [(margin + 0.5, 2.0)], margin) == Bounds(0.5, 0.0, margin + 0.5, 4.0)
    assert planning_region(big, np.zeros((0, 2)), margin) == big
