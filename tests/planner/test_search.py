"""End-to-end planning on tiny hand-made scenarios with known answers; every plan is validated."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario, plain_boss

from planner.pt_graph import PTGraphBuilder
from planner.registry import plan, planner_names, resolve_planner
from planner.search import Search
from relopush_env.geometry import arc_length

PT_GRAPH_PLANNERS = ("boss", "relopush", "relopush-b", "relopush-bo")


def _graph(scenario, planner="boss") -> tuple[Search, PTGraphBuilder]:
    search = Search.create(scenario, resolve_planner(planner))
    return search, search.builder


@pytest.mark.parametrize("planner", PT_GRAPH_PLANNERS)
def test_straight_one_box_push(planner):
    sc = data_scenario("straight_push")
    result = plan(sc, planner, time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert result.metrics.push_length_m == pytest.approx(1.5, abs=1e-6)
    assert result.metrics.n_prerelocations == 0
    assert result.metrics.n_relocations == 0
    pushes = [s for s in result.steps if s.kind == "push"]
    assert len(pushes) == 1
    assert np.allclose(pushes[0].path[:, 1], 2.6)
    assert np.allclose(pushes[0].path[:, 2], 0.0)
    # The only transit drives straight ahead to the contact pose: 1.5 - 0.45 - 0.5 = 0.55 m.
    assert result.metrics.transit_length_m == pytest.approx(0.55, abs=0.02)


def test_box_whose_direct_push_fails_is_prerelocated():
    sc = data_scenario("prerelocation")
    search, builder = _graph(sc)
    state = search.problem.initial_state()
    graph = builder.build(state)
    # No free long-path direct push exists, so every candidate is a prerelocation.
    assert graph.candidates
    assert {c.kind for c in graph.candidates} == {"prerelocation"}
    result = search.run()
    assert result.success, result.reason
    assert_valid(sc, result)
    roles = [s.role for s in result.steps if s.kind == "push"]
    assert roles == ["prerelocation", "delivery"]
    assert result.metrics.n_prerelocations == 1
    assert any(result.metrics.push_length_m == pytest.approx(c.cost, rel=1e-6) for c in graph.candidates)


def test_seeded_prerelocation_pushes_less_than_straight_slides():
    sc = data_scenario("prerelocation")
    lengths = {}
    for planner in ("boss", "relopush", "relopush-b"):
        result = plan(sc, planner, time_limit_s=600)
        assert result.success, result.reason
        assert_valid(sc, result)
        assert result.metrics.n_prerelocations == 1
        lengths[planner] = result.metrics.push_length_m
    assert lengths["relopush"] == pytest.approx(lengths["relopush-b"])
    assert lengths["boss"] < lengths["relopush"] - 0.5


def test_blocked_box_needs_blocker_removal():
    sc = data_scenario("blocker")
    result = plan(sc, "boss", time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    pushes = [(s.object, s.role) for s in result.steps if s.kind == "push"]
    # b sits on a's straight path and is cheaper to clear than to deliver first.
    assert pushes[0] == ("b", "relocation")
    assert ("a", "delivery") in pushes
    assert ("b", "delivery") in pushes
    assert result.metrics.n_relocations == 1


def _chained(chain: int):
    config = resolve_planner("boss")
    return replace(config, blockers=replace(config.blockers, chain=chain))


def test_a_hemmed_in_blocker_is_cleared_by_moving_the_box_in_its_way_first():
    sc = data_scenario("blocker_chain")
    plain = Search.create(sc, _chained(0))
    state = plain.problem.initial_state()
    cand = next(c for c in plain.builder.build(state).candidates if c.box == 0 and c.blockers == (1,))
    assert plain.realise(state, cand) == "no relocation clears blocker b"
    chained = Search.create(sc, _chained(3))
    realised = chained.realise(state, cand)
    assert not isinstance(realised, str), realised
    pushes = [(s.object, s.role) for s in realised.steps if s.kind == "push"]
    assert pushes == [("c", "relocation"), ("b", "relocation"), ("a", "delivery")]
    assert realised.state.delivered == (True, False, False, False)
    result = plan(sc, _chained(3), time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)


def _charged(**changes):
    """boss charging goal conflicts in a room of any size."""
    return replace(resolve_planner("boss"), **{"goal_conflict_min_boxes": 0, **changes})


def _deliveries(result):
    return [s.object for s in result.steps if s.kind == "push" and s.role == "delivery"]


def test_nonmonotone_pair_needs_backtracking():
    sc = data_scenario("nonmonotone")
    result = plan(sc, plain_boss(), time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert result.metrics.n_backtracks >= 1
    # b is cheaper, so it is tried first; delivered at the pocket's mouth it shuts a out: a must go first.
    assert _deliveries(result) == ["a", "b"]
    # Without backtracking the same search commits to b and fails.
    greedy = plain_boss(search="greedy", name="boss-greedy")
    failed = plan(sc, greedy, time_limit_s=600)
    assert not failed.success
    assert "no pushing path for a" in (failed.reason or "")


@pytest.mark.parametrize("name", ["nonmonotone", "nonmonotone_free"])
def test_the_goal_conflict_charge_fills_the_goal_across_the_others_way_last(name):
    # b's goal at the pocket's mouth lies across a's way in: boss charges b for it and delivers a first, with
    # no backtracking, where the plain cost order tries b first and backtracks.
    sc = data_scenario(name)
    result = plan(sc, _charged(), time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    order = _deliveries(result)
    assert order.index("a") < order.index("b")
    assert result.metrics.n_backtracks == 0
    assert plan(sc, plain_boss(), time_limit_s=600).metrics.n_backtracks >= 1


def test_a_room_below_the_charges_box_count_keeps_the_plain_search():
    sc = data_scenario("nonmonotone")
    plain = plan(sc, plain_boss(), time_limit_s=600)
    assert plain.metrics.n_backtracks >= 1
    for min_boxes, charged in ((len(sc.objects) + 1, False), (len(sc.objects), True)):
        result = plan(sc, _charged(goal_conflict_min_boxes=min_boxes), time_limit_s=600)
        assert_valid(sc, result)
        # The same plan either way (a, then b); the charge finds it without the backtrack.
        assert result.to_dict()["steps"] == plain.to_dict()["steps"]
        assert (result.metrics.n_backtracks == 0) == charged
    # boss charges rooms of 14 boxes and more (published rooms have at most 13): this pair is searched plainly.
    assert resolve_planner("boss").goal_conflict_min_boxes == 14
    assert plan(sc, "boss", time_limit_s=600).metrics == plain.metrics


def test_a_dead_end_sends_the_search_back_to_the_delivery_that_caused_it():
    # As in the nonmonotone pair, b delivered first shuts a out of the pocket; three free boxes are delivered
    # after b before the dead end shows. Its nogood (a where it stands, b delivered) names b's delivery, so the
    # search resumes at the root instead of trying the free boxes in other orders first.
    sc = data_scenario("nonmonotone_free")
    jumping = Search.create(sc, plain_boss())
    result = jumping.run()
    assert result.success, result.reason
    assert_valid(sc, result)
    assert _deliveries(result)[:2] == ["a", "b"]
    (nogood,) = jumping.nogoods
    assert [sc.objects[b].id for b, _ in nogood.poses] == ["a"]
    assert {sc.objects[b].id for b in nogood.delivered} == {"b"}
    chronological = plan(sc, plain_boss(backjump=False), time_limit_s=600)
    assert chronological.success
    assert_valid(sc, chronological)
    assert result.metrics.n_expanded < chronological.metrics.n_expanded
    assert result.metrics.n_backtracks < chronological.metrics.n_backtracks


def test_infeasible_instance_fails_with_reason_within_budget():
    sc = data_scenario("dead_end")
    result = plan(sc, "boss", time_limit_s=600)
    assert not result.success
    # The narrow corridor leaves no way to turn the box: hopeless even alone, found without searching.
    assert "a cannot be pushed to its goal even with every other box removed" in (result.reason or "")
    assert result.metrics.n_expanded == 1
    assert_valid(sc, result)


def test_time_budget_is_respected():
    sc = data_scenario("nonmonotone")
    result = plan(sc, "boss", time_limit_s=1e-3)
    assert not result.success
    assert "time limit" in (result.reason or "")
    assert_valid(sc, result)


def test_invalid_scenario_is_refused_with_reasons():
    from relopush_env.scenario import load_scenario

    sc = load_scenario("icra-2#0")
    result = plan(sc, "boss", time_limit_s=5)
    assert not result.success
    assert (result.reason or "").startswith("invalid scenario: goal of 'b1' is partly outside")


def test_static_boxes_at_goal_are_not_pushed():
    sc = data_scenario("nonmonotone")
    result = plan(sc, "boss", time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert {s.object for s in result.steps if s.kind == "push"} == {"a", "b"}


def test_planning_is_deterministic():
    sc = data_scenario("blocker")
    a = plan(sc, "boss", time_limit_s=600)
    b = plan(sc, "boss", time_limit_s=600)
    assert a.success, a.reason
    assert_valid(sc, a)
    assert a.to_dict()["steps"] == b.to_dict()["steps"]
    assert a.metrics.push_length_m == b.metrics.push_length_m


def test_plan_lengths_are_path_lengths():
    sc = data_scenario("blocker")
    result = plan(sc, "boss", time_limit_s=600)
    assert result.success, result.reason
    assert_valid(sc, result)
    pushes = sum(arc_length(s.path) for s in result.steps if s.kind == "push")
    transits = sum(arc_length(s.path[:, :3]) for s in result.steps if s.kind == "transit")
    assert pushes > 1.0
    assert result.metrics.push_length_m == pytest.approx(pushes, rel=1e-3)
    assert result.metrics.total_length_m == pytest.approx(pushes + transits, rel=1e-3)


def test_every_planner_name_resolves():
    for name in planner_names():
        assert resolve_planner(name).name == name
