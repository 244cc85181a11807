"""Worlds of one box: the hopeless test and the goals a box's cheapest solo delivery sweeps over."""

import numpy as np
import pytest
from helpers import data_scenario

from planner.cache import ByteCache
from planner.registry import resolve_planner
from planner.solo import SoloWorlds, conflict_counts, swept_footprints
from planner.world import Problem
from relopush_env.geometry import rect_corners, rects_overlap


def _never() -> None:
    """A deadline that never passes."""


def _solo(name):
    sc = data_scenario(name)
    problem = Problem.from_scenario(sc)
    return sc, problem, SoloWorlds(problem, resolve_planner("boss"), _never)


def _index(sc, box_id):
    return [o.id for o in sc.objects].index(box_id)


def test_a_solo_delivery_sweeps_from_the_box_to_its_goal():
    _, problem, solo = _solo("nonmonotone")
    step = resolve_planner("boss").collision.sample_step
    state = problem.initial_state()
    for box in range(problem.n):
        (best, *_) = solo.candidates(box, state.poses[box])
        sweep = swept_footprints(solo._context(box).problem, best, step)
        pushes = [push for leg in best.legs for push in leg.pushes]
        sizes = [len(push.robot_path(step)) for push in pushes]
        assert sweep.shape == (2 * sum(sizes), 4, 2)
        centres = sweep.mean(axis=1)
        # Per push: the robot's footprints, then the box's; the box's first sits on its start, its last on the goal.
        assert np.allclose(centres[sizes[0]], state.poses[box, :2], atol=1e-6)
        assert np.allclose(centres[-1], problem.goals[box, :2], atol=1e-3)


def test_the_goal_at_the_pockets_mouth_is_crossed_by_the_other_box_only():
    sc, problem, solo = _solo("nonmonotone")
    a, b = _index(sc, "a"), _index(sc, "b")
    state = problem.initial_state()
    # a's way into the pocket passes over b's goal at its mouth; b's way home does not pass a's goal.
    assert b in solo.crossed_goals(a, state.poses[a])
    assert a not in solo.crossed_goals(b, state.poses[b])
    assert conflict_counts(solo, state, [a, b]) == {a: 0, b: 1}
    # Only boxes still to deliver count: with a delivered, b's goal crosses nobody's way.
    assert conflict_counts(solo, state, [b]) == {b: 0}


def test_crossed_goals_are_goal_footprint_overlaps_of_the_sweep():
    sc, problem, solo = _solo("nonmonotone")
    a = _index(sc, "a")
    pose = problem.initial_state().poses[a]
    (best, *_) = solo.candidates(a, pose)
    sweep = swept_footprints(solo._context(a).problem, best, resolve_planner("boss").collision.sample_step)
    expected = {
        k
        for k in range(problem.n)
        if k != a and rects_overlap(sweep, rect_corners(problem.goals[k], *problem.sizes[k])[None]).any()
    }
    assert solo.crossed_goals(a, pose) == frozenset(expected)


def test_a_box_with_no_way_even_alone_is_hopeless_and_crosses_nothing():
    sc, problem, solo = _solo("dead_end")
    a = _index(sc, "a")
    pose = problem.initial_state().poses[a]
    assert solo.hopeless(a, pose)
    assert solo.crossed_goals(a, pose) == frozenset()


def test_answers_are_cached_per_box_pose(monkeypatch):
    sc, problem, solo = _solo("nonmonotone")
    a = _index(sc, "a")
    pose = problem.initial_state().poses[a]
    first = solo.candidates(a, pose)
    builder = solo._context(a).builder
    monkeypatch.setattr(builder, "build", lambda *args, **kwargs: pytest.fail("built twice"))
    assert solo.candidates(a, pose) is first
    assert not solo.hopeless(a, pose)
    moved = pose + np.array([0.01, 0.0, 0.0])
    with pytest.raises(pytest.fail.Exception, match="built twice"):
        solo.candidates(a, moved)


def test_a_lasting_table_answers_later_calls_without_building():
    sc, problem, _ = _solo("nonmonotone")
    config = resolve_planner("boss")
    table = ByteCache(max_bytes=1 << 24).table("planning", sc.digest())
    first = SoloWorlds(problem, config, _never, table)
    state = problem.initial_state()
    answers = [(first.candidates(b, state.poses[b]), first.crossed_goals(b, state.poses[b])) for b in range(problem.n)]

    def spent() -> None:
        raise AssertionError("built again")

    # A later call's solo worlds (its own deadline, nothing built yet) find every answer in the table.
    later = SoloWorlds(problem, config, spent, table)
    again = [(later.candidates(b, state.poses[b]), later.crossed_goals(b, state.poses[b])) for b in range(problem.n)]
    assert all(x[0] is y[0] and x[1] == y[1] for x, y in zip(answers, again, strict=True))
    with pytest.raises(AssertionError, match="built again"):
        later.candidates(0, state.poses[0] + np.array([0.05, 0.0, 0.0]))
