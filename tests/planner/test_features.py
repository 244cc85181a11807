"""Per-box features of a search node, against closed forms and OMPL's Dubins distance."""

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario

from planner import plan
from planner.context import PlanningContext
from planner.features import (
    BOX_FEATURES,
    CANDIDATE_FEATURES,
    NO_PUSH_M,
    RELATION_FEATURES,
    box_features,
    candidate_features,
    relation_features,
)
from planner.registry import resolve_planner
from relopush_env.scenario import load_scenario


def _features(sc, state=None):
    ctx = PlanningContext.create(sc, resolve_planner("boss"))
    state = state or ctx.problem.initial_state()
    return ctx, state, box_features(ctx.builder.node(state), depth=0)


def col(f, name):
    return f.column(name)


def test_one_row_per_box_every_value_finite():
    sc = load_scenario("boss-13#2")
    _, _, f = _features(sc)
    assert f.values.shape == (13, len(BOX_FEATURES))
    assert np.isfinite(f.values).all()
    assert f.undelivered.all()
    assert (col(f, "boxes_left") == 13).all()


def test_straight_push_closed_forms():
    _, _, f = _features(data_scenario("straight_push"))
    assert col(f, "goal_distance")[0] == pytest.approx(1.5)
    assert col(f, "direct_length")[0] == pytest.approx(1.5)  # the straight push is the shortest word
    assert col(f, "direct_free")[0] == 1.0
    assert col(f, "direct_free_length")[0] == pytest.approx(1.5)
    assert col(f, "direct_easy")[0] == 1.0
    assert col(f, "direct_word_LSL")[0] + col(f, "direct_word_RSR")[0] == 1.0  # a straight line is LSL or RSR
    assert col(f, "boxes_on_line")[0] == 0.0
    assert col(f, "yaw_error_cos")[0] == pytest.approx(1.0)
    # The robot is 1 m behind the box on its heading: the box is dead ahead.
    assert col(f, "robot_distance")[0] == pytest.approx(1.0)
    assert col(f, "robot_bearing_cos")[0] == pytest.approx(1.0)
    # The plain candidate is the straight push itself; no prerelocation is needed, and the bound is its cost.
    assert col(f, "plain_cost")[0] == pytest.approx(1.5)
    assert col(f, "needs_prerelocation")[0] == 0.0
    assert col(f, "cost_bound")[0] == pytest.approx(1.5)
    # The box is already on its goal line: the estimate is a straight first push plus the straight final push.
    assert col(f, "goal_line_estimate")[0] == pytest.approx(1.5)
    # Box at x = 1.5 in a 4 m wide room: 1.5 to the wall minus the half diagonal of a 0.15 m box.
    assert col(f, "box_wall_distance")[0] == pytest.approx(1.5 - 0.5 * math.hypot(0.15, 0.15))


def test_direct_length_is_ompls_shortest_over_sides_and_arrivals():
    ob = pytest.importorskip("ompl.base")
    sc = load_scenario("boss-8#1")
    ctx, state, f = _features(sc)
    p = ctx.problem
    space = ob.DubinsStateSpace(p.spec.r_push)
    a, b = space.allocState(), space.allocState()
    for i in range(p.n):
        best = math.inf
        for k in range(4):
            off = float(p.contact_offset(np.array([i]), np.array([k]))[0])
            psi = state.poses[i, 2] + k * math.pi / 2
            a.setX(state.poses[i, 0] - off * math.cos(psi))
            a.setY(state.poses[i, 1] - off * math.sin(psi))
            a.setYaw(psi)
            for j in range(4):  # squares: four arrival headings
                h = p.goals[i, 2] + k * math.pi / 2 + j * math.pi / 2
                b.setX(p.goals[i, 0] - off * math.cos(h))
                b.setY(p.goals[i, 1] - off * math.sin(h))
                b.setYaw(h)
                best = min(best, space.distance(a, b))
        assert col(f, "direct_length")[i] == pytest.approx(best, rel=1e-9)


def test_a_box_on_the_line_and_an_occupied_goal_are_counted():
    _, _, f = _features(data_scenario("blocker"))
    assert col(f, "boxes_on_line")[0] == 1.0  # b sits between a and its goal
    _, _, g = _features(data_scenario("goal_occupied"))
    assert col(g, "goal_occupied").tolist() == [1.0, 0.0]  # b stands on a's goal


def test_delivered_boxes_are_flagged_rows():
    sc = data_scenario("nonmonotone")
    _, _, f = _features(sc)
    delivered = col(f, "delivered")
    assert delivered.tolist() == [1.0, 1.0, 0.0, 0.0]  # two static boxes start at their goals
    assert f.undelivered.tolist() == [False, False, True, True]
    assert (col(f, "boxes_left") == 2).all()


def test_symmetric_orientation_error_is_zero():
    sc = data_scenario("straight_push")
    ctx, state, _ = _features(sc)
    turned = state.moved(0, state.poses[0] + np.array([0.0, 0.0, math.pi / 2]), state.robot)
    f = box_features(ctx.builder.node(turned), depth=0)
    assert col(f, "yaw_error_cos")[0] == pytest.approx(1.0)  # a square turned by a quarter is the same square
    assert col(f, "yaw_error_sin")[0] == pytest.approx(0.0, abs=1e-12)


def test_candidate_features_of_a_node():
    sc = data_scenario("blocker")
    ctx = PlanningContext.create(sc, resolve_planner("boss"))
    graph = ctx.builder.build(ctx.problem.initial_state())
    rows = candidate_features(graph.candidates)
    assert rows.shape == (len(graph.candidates), len(CANDIDATE_FEATURES))
    cost = rows[:, CANDIDATE_FEATURES.index("cost")]
    assert cost.tolist() == [c.cost for c in graph.candidates]
    assert rows[:, CANDIDATE_FEATURES.index("cost_over_best")].min() == 0.0
    blockers = rows[:, CANDIDATE_FEATURES.index("n_blockers")]
    assert blockers.tolist() == [float(len(c.blockers)) for c in graph.candidates]
    assert candidate_features([]).shape == (0, len(CANDIDATE_FEATURES))


def test_graph_columns_agree_with_the_node_graph():
    sc = load_scenario("boss-10#3")
    ctx, state, f = _features(sc)
    node = ctx.builder.node(state)
    for i in state.undelivered:
        assert col(f, "needs_prerelocation")[i] == float(node.needs_prerelocation(i))
        assert col(f, "plain_cost")[i] == pytest.approx(min(node.plain_cost(i), 100.0))
        # The search's lower bound never exceeds the plain candidate's cost (the plain candidate is one option).
        assert col(f, "cost_bound")[i] <= col(f, "plain_cost")[i] + 1e-9


def test_goal_line_estimate_is_at_least_the_straight_distance():
    # The robot's legs cover at least the box's displacement less twice the contact offset (the box sits that far
    # ahead of the rear axle at both ends of the first push), and the final push is straight.
    ctx, _, f = _features(load_scenario("boss-13#2"))
    est, dist = col(f, "goal_line_estimate"), col(f, "goal_distance")
    n = ctx.problem.n
    off = max(float(ctx.problem.contact_offset(np.array([i]), np.array([k]))[0]) for i in range(n) for k in range(4))
    assert (est >= dist - 2 * off - 1e-9).all()
    assert (est < 100.0).all()  # every box of this room has a goal line with room for a seed


def _relations(sc):
    from planner.search import Search

    ctx = PlanningContext.create(sc, resolve_planner("boss"))
    state = ctx.problem.initial_state()
    return relation_features(Search(ctx).solo, state)


def test_relations_name_the_box_whose_goal_lies_across_the_others_way():
    # b's goal is the pocket's mouth, on a's only way in (tests/planner/test_search.py): delivered first, b shuts a out.
    sc = data_scenario("nonmonotone")
    rel = _relations(sc)
    ids = sc.ids
    a, b = ids.index("a"), ids.index("b")
    assert rel.values.shape == (len(ids), len(RELATION_FEATURES))
    assert rel.column("goal_conflicts")[b] == 1.0
    assert rel.column("goal_conflicts")[a] == 0.0
    assert rel.column("crossed_goals")[a] == 1.0
    assert rel.column("crossed_goals")[b] == 0.0
    for wall in ("w1", "w2"):  # delivered from the start: obstacles, no relations
        assert not rel.values[ids.index(wall)].any()


def test_solo_cost_is_the_cost_of_the_box_planned_alone():
    sc = data_scenario("nonmonotone")
    rel = _relations(sc)
    for box in ("a", "b"):
        i = sc.ids.index(box)
        alone = replace(sc, objects=(sc.objects[i],), goals=(sc.goal_of(box),))
        found = plan(alone, "boss", time_limit_s=60)
        assert_valid(alone, found)
        assert rel.column("solo_cost")[i] == pytest.approx(found.metrics.push_length_m, rel=1e-6)  # the sampled path


def test_a_box_that_cannot_go_home_even_alone_has_the_no_push_cost():
    rel = _relations(data_scenario("unsolvable_goal_corner"))
    assert (rel.column("solo_cost") == NO_PUSH_M).any()
