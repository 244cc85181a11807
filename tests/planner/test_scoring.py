"""The search's scoring API, lazy candidate construction and traces; every plan goes through the validator."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario, plain_boss

from planner import plan, resolve_planner
from planner.features import BOX_FEATURES, CANDIDATE_FEATURES
from planner.scoring import CandidateScorer, SearchNode
from planner.trace import SearchTrace, load_trace
from relopush_env.errors import ConfigError
from relopush_env.scenario import load_scenario

SCENES = ("blocker", "nonmonotone", "prerelocation", "goal_occupied")


class Reversed:
    """The dearest candidate first, the box with the longest direct push first."""

    def __init__(self):
        self.box_calls = []
        self.candidate_calls = []

    def score_boxes(self, node: SearchNode):
        self.box_calls.append(node)
        return -node.features.column("direct_length")[list(node.boxes_left)]

    def score_candidates(self, node, candidates):
        self.candidate_calls.append((node, list(candidates)))
        return [-c.cost for c in candidates]


class Random:
    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def score_boxes(self, node):
        return self.rng.random(len(node.boxes_left))

    def score_candidates(self, node, candidates):
        return self.rng.random(len(candidates))


def _full(**changes):
    """boss building every box at every node (``lazy: off``): the order the bounds must reproduce."""
    return replace(resolve_planner("boss"), lazy="off", name="boss-full", **changes)


def _same(a, b):
    assert a.success == b.success
    assert [s.kind for s in a.steps] == [s.kind for s in b.steps]
    assert all(np.array_equal(x.path, y.path) for x, y in zip(a.steps, b.steps, strict=True))
    assert a.metrics.n_expanded == b.metrics.n_expanded
    assert a.metrics.n_backtracks == b.metrics.n_backtracks


def test_scorers_are_the_protocol():
    assert isinstance(Reversed(), CandidateScorer)
    assert isinstance(Random(0), CandidateScorer)


@pytest.mark.parametrize("name", SCENES)
@pytest.mark.parametrize("lazy", ["off", "learned"])
def test_reversed_and_random_scorers_still_give_valid_plans(name, lazy):
    sc = data_scenario(name)
    config = plain_boss(lazy=lazy, name=f"boss-{lazy}")
    for scorer in (Reversed(), Random(1), Random(2)):
        result = plan(sc, config, time_limit_s=600, scorer=scorer)
        assert result.success, result.reason
        assert_valid(sc, result)


@pytest.mark.parametrize("name", SCENES)
def test_bounds_give_the_same_plans_as_full_cost_order(name):
    sc = data_scenario(name)
    _same(plan(sc, _full(), time_limit_s=600), plan(sc, "boss", time_limit_s=600))


@pytest.mark.parametrize("name", SCENES)
def test_bounds_give_the_same_plans_as_full_cost_order_with_the_goal_conflict_charge(name):
    # The charge is per box, added to its candidates' costs and to its bound alike: bounds keep the full order.
    sc = data_scenario(name)
    charged = replace(resolve_planner("boss"), goal_conflict_min_boxes=0)
    _same(plan(sc, _full(goal_conflict_min_boxes=0), time_limit_s=600), plan(sc, charged, time_limit_s=600))


def test_bounds_give_the_same_plan_on_a_published_instance():
    sc = load_scenario("boss-8#3")
    full, lazy = plan(sc, _full()), plan(sc, "boss")
    assert full.success, full.reason
    assert_valid(sc, full)
    _same(full, lazy)


def test_a_reversed_order_changes_the_plan():
    sc = data_scenario("blocker")
    default = plan(sc, _full(goal_conflict_m=0.0), time_limit_s=600)
    reversed_ = plan(sc, _full(goal_conflict_m=0.0), time_limit_s=600, scorer=Reversed())
    assert_valid(sc, reversed_)
    assert [s.object for s in default.steps if s.kind == "push"] != [
        s.object for s in reversed_.steps if s.kind == "push"
    ]


def test_the_box_hook_runs_once_per_node_and_sees_the_candidates_built():
    sc = data_scenario("nonmonotone")
    scorer = Reversed()
    result = plan(sc, "boss-learned", time_limit_s=600, scorer=scorer)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert len(scorer.box_calls) == result.metrics.n_expanded
    assert all(len(n.boxes_left) == int(n.features.undelivered.sum()) for n in scorer.box_calls)
    for node, candidates in scorer.candidate_calls:
        assert node.candidates[-len(candidates) :] == tuple(candidates)
        assert all(c.box in node.boxes_left for c in candidates)


def test_learned_mode_needs_a_scorer_and_bounds_refuse_one():
    sc = data_scenario("blocker")
    with pytest.raises(ConfigError, match="learned scorer"):
        plan(sc, "boss-learned")
    with pytest.raises(ConfigError, match="takes no scorer"):
        plan(sc, "boss", scorer=Reversed())
    with pytest.raises(ConfigError, match="scores are not metres"):
        plan(sc, _full(), scorer=Reversed())


def test_a_scorer_with_the_wrong_number_of_scores_is_an_error():
    class Short(Reversed):
        def score_candidates(self, node, candidates):
            return [0.0]

    with pytest.raises(ValueError, match="candidate scores"):
        plan(data_scenario("nonmonotone"), _full(goal_conflict_m=0.0), scorer=Short())


@pytest.mark.parametrize("planner", ["boss", "boss-full"])
def test_trace_records_every_node_once_and_round_trips(planner, tmp_path):
    sc = data_scenario("nonmonotone")
    records = []
    # The plain cost order, which backtracks on this scene (the goal-conflict charge goes straight to a plan).
    config = _full(goal_conflict_m=0.0) if planner == "boss-full" else plain_boss()
    result = plan(sc, config, time_limit_s=600, trace=records.append)
    assert result.success, result.reason
    assert_valid(sc, result)
    assert len(records) == result.metrics.n_expanded
    assert [r.index for r in records] == list(range(len(records)))
    root = records[0]
    assert root.depth == 0
    assert root.box_features.shape == (len(sc.objects), len(BOX_FEATURES))
    assert root.solved
    assert root.cost_to_go == pytest.approx(result.metrics.push_length_m, rel=1e-9)
    path = [r for r in records if r.solved]
    assert len(path) == len(root.boxes_left)  # one delivery per node on the plan's path
    assert all(r.realised is not None for r in path)
    assert [r.cost_to_go for r in path] == sorted((r.cost_to_go for r in path), reverse=True)
    assert any(o == "failed" for r in records for _, o in r.tried)  # this scene needs a backtrack
    for r in records:
        assert all(len(c.features) == len(CANDIDATE_FEATURES) for c in r.candidates)
        assert all(0 <= i < len(r.candidates) for i, _ in r.tried)
    trace = SearchTrace(sc.name, planner, True, result.metrics.push_length_m, result.planning_time_s, records)
    back = load_trace(trace.save(tmp_path / "t.json"))
    assert back.to_json() == trace.to_json()
    assert back.nodes[0].realised == root.realised


def test_lazy_bounds_build_fewer_prerelocation_searches():
    sc = load_scenario("boss-8#0")
    calls = {}
    for planner, config in (("full", _full()), ("boss", resolve_planner("boss"))):
        from planner.search import Search

        search = Search.create(sc, config)
        real = search.builder.prerelocations_of
        n = 0

        def counted(*a, real=real, **k):
            nonlocal n
            n += 1
            return real(*a, **k)

        search.builder.prerelocations_of = counted
        result = search.run()
        assert result.success, result.reason
        assert_valid(sc, result)
        calls[planner] = n
    assert calls["boss"] < calls["full"]
