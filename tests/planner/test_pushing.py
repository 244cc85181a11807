import math

import numpy as np
import pytest

from planner.motion.collision import CollisionConfig
from planner.motion.dubins import shortest_length
from planner.motion.push_pose import arrival_headings, contact_pose
from planner.pushing import PushChecker, batch_of, make_pushes
from planner.world import Problem
from relopush_env.geometry import HALF_PI, angle_diff, angle_diff_mod, compose, relative
from relopush_env.scenario import load_scenario


@pytest.fixture(scope="module")
def problem():
    return Problem.from_scenario(load_scenario("boss-8#0"))


def _random_pushes(problem, rng, n):
    box = rng.integers(0, problem.n, n)
    side = rng.integers(0, 4, n)
    start = problem.initial_state().poses[box]
    target = np.column_stack([rng.uniform(0.5, 3.5, (n, 2)), np.zeros(n)])
    arrival = rng.uniform(-math.pi, math.pi, n)
    return make_pushes(problem, box, side, start, target, arrival)


def _pushed_box_only(problem, batch):
    ignore = np.zeros((len(batch), problem.n), dtype=bool)
    ignore[np.arange(len(batch)), batch.box] = True
    return ignore


def _one_box_moving(problem, rng, k):
    """``k`` states from the initial one, a random box moved to a random pose between each."""
    state = problem.initial_state()
    for _ in range(k):
        yield state
        moved = int(rng.integers(problem.n))
        state = state.moved(moved, [rng.uniform(0.5, 3.5), rng.uniform(0.5, 4.7), rng.uniform(-3, 3)], state.robot)


def test_make_pushes_geometry(problem):
    rng = np.random.default_rng(0)
    batch = _random_pushes(problem, rng, 40)
    offsets = problem.contact_offset(batch.box, batch.side)
    assert np.allclose(batch.robot_start, contact_pose(batch.box_start, batch.side, offsets))
    assert np.allclose(batch.lengths, shortest_length(batch.robot_start, batch.robot_end, problem.spec.r_push))
    for i in range(len(batch)):
        push = batch.push(i)
        robot = push.robot_path()
        boxes = push.box_path()
        assert np.allclose(robot[0], push.robot_start)
        assert np.allclose(robot[-1], push.robot_end)
        # Rigid attachment: the box pose in the robot frame is constant along the push.
        rel = relative(robot, boxes)
        assert np.allclose(rel[:, :2], rel[0, :2], atol=1e-9)
        assert np.allclose(angle_diff(rel[:, 2], rel[0, 2]), 0.0, atol=1e-9)
        assert np.allclose(boxes[-1, :2], push.box_end[:2], atol=1e-9)
        assert np.allclose(compose(push.robot_end, rel[0])[:2], push.box_end[:2], atol=1e-9)


def test_arrival_headings_end_at_target_orientation(problem):
    goal = problem.goals[0]
    heads = arrival_headings(goal[2], 1, math.pi / 2)
    n = len(heads)
    batch = make_pushes(problem, np.zeros(n, int), np.ones(n, int), problem.initial_state().poses[[0] * n],
                        np.repeat(goal[None], n, 0), heads)  # fmt: skip
    assert np.allclose(batch.box_end[:, :2], goal[:2])
    assert np.allclose(angle_diff_mod(batch.box_end[:, 2], goal[2], HALF_PI), 0.0, atol=1e-9)


def test_checker_cache_matches_fresh_checks_after_boxes_move(problem):
    rng = np.random.default_rng(3)
    batch = _random_pushes(problem, rng, 200)
    cached = PushChecker(problem, CollisionConfig())
    ignore = _pushed_box_only(problem, batch)
    for state in _one_box_moving(problem, rng, 4):
        a = cached.check(batch, state.poses, ignore)
        fresh = PushChecker(problem, CollisionConfig()).check(batch, state.poses, ignore)
        assert np.array_equal(a.wall, fresh.wall)
        assert np.array_equal(a.hits, fresh.hits)
        assert np.array_equal(a.free(), fresh.free())
    assert cached.n_swept < 4 * len(batch)


def test_batch_of_round_trips(problem):
    batch = _random_pushes(problem, np.random.default_rng(5), 5)
    again = batch_of([batch.push(i) for i in range(5)])
    assert np.array_equal(again.lengths, batch.lengths)
    assert again.keys() == batch.keys()


def test_a_bounded_cache_checks_like_an_unbounded_one_within_its_budget(problem):
    from planner.cache import ByteCache

    rng = np.random.default_rng(4)
    batch = _random_pushes(problem, rng, 300)
    store = ByteCache(max_bytes=64 * 1024)
    bounded = PushChecker(problem, CollisionConfig(), store.table("scenario"))
    unbounded = PushChecker(problem, CollisionConfig())
    ignore = _pushed_box_only(problem, batch)
    for state in _one_box_moving(problem, rng, 5):
        a = bounded.check(batch, state.poses, ignore)
        b = unbounded.check(batch, state.poses, ignore)
        assert np.array_equal(a.wall, b.wall)
        assert np.array_equal(a.hits, b.hits)
        assert store.nbytes <= store.max_bytes
    assert store.evictions > 0
    assert bounded.n_swept > unbounded.n_swept  # what it dropped it swept again
