from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario

from planner import plan
from relopush_env.certificate import GOAL_MARGIN, certify_unsolvable, contact_footprints, immovable_boxes
from relopush_env.geometry import Pose, outside_depth
from relopush_env.scenario import Goal, load_scenarios


def test_a_goal_in_a_corner_leaves_no_contact_pose():
    sc = data_scenario("unsolvable_goal_corner")
    assert sc.is_valid
    (reason,) = certify_unsolvable(sc)
    assert reason.startswith("b1 cannot end a push at its goal")


def test_the_same_goal_a_little_out_of_the_corner_is_solvable_and_not_certified():
    sc = data_scenario("near_corner")
    assert certify_unsolvable(sc) == ()
    result = plan(sc, "boss", time_limit_s=30)  # a valid plan: the instance is solvable
    assert result.success, result.reason
    assert_valid(sc, result)


def test_a_box_that_cannot_be_touched_at_its_start_must_not_need_to_move():
    sc = data_scenario("unsolvable_start_corner")
    assert immovable_boxes(sc).tolist() == [True]
    (reason,) = certify_unsolvable(sc)
    assert reason.startswith("b1 can never be pushed")
    # At its goal from the start it needs no push, and nothing is proven.
    parked = replace(sc, goals=(Goal("b1", sc.objects[0].pose),))
    assert certify_unsolvable(parked) == ()


def test_boxes_that_block_each_other_can_never_move_first():
    sc = data_scenario("unsolvable_mutual")
    assert sc.is_valid
    # Each box has one contact pose inside the workspace, and it is on the other box.
    fits = outside_depth(contact_footprints(sc, sc.box_poses()), sc.workspace.bounds) <= 0.0
    assert fits.sum(axis=1).tolist() == [1, 1]
    assert immovable_boxes(sc).tolist() == [True, True]
    assert [r.split()[0] for r in certify_unsolvable(sc)] == ["b2"]
    # With b1 a few centimetres to the right its contact pose above it is free: both can move, nothing is proven.
    freed = sc.with_state(box_poses=[[0.34, 0.12, 0.0], [0.1, 0.32, 0.0]])
    freed = replace(freed, goals=(Goal("b1", Pose(0.34, 0.12, 0.0)), freed.goals[1]))
    assert immovable_boxes(freed).tolist() == [False, False]
    assert certify_unsolvable(freed) == ()


def test_the_goal_margin_covers_the_validators_goal_tolerance():
    # A box ends within 1e-3 m and 1e-3 rad of its goal; no footprint corner moves further than GOAL_MARGIN then.
    sc = data_scenario("one_box")
    goal = sc.goal_poses()
    base = contact_footprints(sc, goal)
    moved = contact_footprints(sc, goal + np.array([1e-3, 0.0, 1e-3]))
    assert np.abs(moved - base).max() < GOAL_MARGIN / 2


@pytest.mark.parametrize(
    "name", ["one_box", "two_straight", "blocker", "prerelocation", "goal_occupied", "nonmonotone", "buffer_swap"]
)
def test_instances_the_planner_tests_solve_are_never_certified(name):
    assert certify_unsolvable(data_scenario(name)) == ()


def test_published_instances_are_not_certified():
    for sc in load_scenarios("boss-8#0:20") + load_scenarios("icra-4#0:20"):
        assert certify_unsolvable(sc) == (), sc.name
