import numpy as np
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


def _edge_table(node):
    return {
        i: sorted((u, v, round(d["weight"], 12), d["blockers"]) for u, v, d in g.edges(data=True))
        for i, g in node.graph().graphs.items()
    }


def test_edges_of_a_builder_that_saw_other_states_are_those_of_a_fresh_one():
    # The rows of each box pair are cached across states (DESIGN 5.7): a builder that built the graphs of other
    # states must give every state exactly the edges a fresh builder gives it.
    from relopush_env.scenario import load_scenario

    scenario = load_scenario("boss-8#3")
    config = resolve_planner("boss")
    warm = Search.create(scenario, config).builder
    state = warm.problem.initial_state()
    rng = np.random.default_rng(7)
    for step in range(4):
        fresh = Search.create(scenario, config).builder
        assert _edge_table(warm.node(state)) == _edge_table(fresh.node(state))
        box = int(rng.choice(state.undelivered))
        if step % 2:
            state = state.moved(box, warm.problem.goals[box], state.robot, delivered=True)
        else:
            state = state.moved(box, state.poses[box] + np.array([0.2, -0.1, 0.4]), state.robot)
