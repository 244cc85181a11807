import pytest
from helpers import data_scenario

from planner.registry import resolve_planner
from planner.search import Search


def _graph(name, planner="boss"):
    search = Search.create(data_scenario(name), resolve_planner(planner))
    state = search.problem.initial_state()
    return search, state, search.builder.build(state)


def test_straight_push_is_a_direct_candidate():
    _, _, graph = _graph("straight_push")
    (cand,) = graph.candidates
    assert cand.kind == "direct"
    assert cand.cost == pytest.approx(1.5)
    assert cand.blockers == ()
    (leg,) = cand.legs
    assert leg.role == "delivery"
    assert leg.approach


def test_box_in_the_way_is_a_blocker_or_a_via_vertex():
    search, state, graph = _graph("blocker")
    cand = next(c for c in graph.candidates if c.box == 0)
    assert 1 in cand.blockers
    clear = search.builder.clearing_cost(state, 1)
    assert cand.cost == pytest.approx(2.0 + clear)
    g = graph.graphs[0]
    assert {v[0] for v in g.nodes} >= {"s", "g"}
    assert all(v[1] in (0, 1) for v in g.nodes)


def test_candidates_sorted_by_cost_then_box():
    _, _, graph = _graph("nonmonotone")
    keys = [(c.cost, c.box) for c in graph.candidates]
    assert keys == sorted(keys)
    # The static boxes (at their goals from the start) are not candidates.
    assert {c.box for c in graph.candidates} <= {2, 3}


def test_no_via_edges_when_disabled():
    from dataclasses import replace

    from planner.pt_graph import GraphConfig

    cfg = replace(resolve_planner("boss"), graph=GraphConfig(via_boxes=False))
    search = Search.create(data_scenario("blocker"), cfg)
    graph = search.builder.build(search.problem.initial_state())
    assert all(v[1] == i for i, g in graph.graphs.items() for v in g.nodes)
