"""The learned scorer: traces in, a deterministic model out, used inside the search; every plan validated."""

import json

import numpy as np
import pytest
from helpers import assert_valid, data_scenario, plain_boss

pytest.importorskip("torch")

import torch

from agents.learning.policies import ModelError
from agents.learning.scorer import (
    META,
    WEIGHTS,
    LearnedScorer,
    SavedModel,
    ScorerConfig,
    box_keys,
    examples_of,
    load_model,
    read_traces,
    train_scorer,
)
from planner import plan
from planner.context import PlanningContext
from planner.features import CANDIDATE_FEATURES, box_features
from planner.registry import resolve_planner
from planner.scoring import SearchNode
from planner.trace import SearchTrace
from relopush_env.errors import ConfigError, RelopushError

SCENES = ("nonmonotone", "blocker", "prerelocation", "goal_occupied", "two_straight", "straight_push")
TINY = ScorerConfig(seed=3, width=16, heads=2, layers=1, epochs=3, batch_size=4, validation_fraction=0.34)


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    out = tmp_path_factory.mktemp("traces")
    # The plain cost order, which backtracks on the nonmonotone pair (boss's goal-conflict charge does not).
    config = plain_boss()
    for name in SCENES:
        sc = data_scenario(name)
        records = []
        result = plan(sc, config, time_limit_s=600, trace=records.append)
        assert result.success, result.reason
        assert_valid(sc, result)
        SearchTrace(sc.name, "boss", True, result.metrics.push_length_m, result.planning_time_s, records).save(
            out / f"{name}.json"
        )
    return out


@pytest.fixture(scope="module")
def model_dir(traces, tmp_path_factory):
    out = tmp_path_factory.mktemp("model")
    train_scorer(traces, out, TINY, command="test")
    return out


def test_examples_are_the_planners_first_choices(traces):
    instances = read_traces(traces)
    assert [name for name, _ in instances] == sorted(data_scenario(n).name for n in SCENES)
    for _, examples in instances:
        assert examples
        for e in examples:
            assert e.choosable[e.box_target]
            assert e.candidate_box[e.candidate_target] == e.box_target
            assert np.isnan(e.cost_to_go) or e.cost_to_go > 0.0
            # The box cost is its cheapest candidate built at the node, and known for every box with one.
            for box in range(len(e.boxes)):
                costs = e.candidates[e.candidate_box == box, CANDIDATE_FEATURES.index("cost")]
                if len(costs):
                    assert e.box_cost[box] == costs.min()
                else:
                    assert np.isnan(e.box_cost[box])
        assert np.isfinite(examples[0].cost_to_go)  # the root is on the plan's path


def test_training_writes_a_loadable_model_with_its_record(model_dir):
    assert {p.name for p in model_dir.iterdir()} >= {WEIGHTS, META, "curve.png"}
    meta = json.loads((model_dir / META).read_text())
    assert meta["command"] == "test"
    assert meta["data"]["train_nodes"] > 0
    assert len(meta["curve"]) == TINY.epochs
    saved = load_model(model_dir)
    assert 0.0 <= saved.metrics.box_top1 <= 1.0
    assert saved.metrics.box_top1 <= saved.metrics.box_top3


def test_training_is_deterministic_for_a_seed(traces, model_dir, tmp_path):
    again = train_scorer(traces, tmp_path / "again", TINY, command="test")
    a, b = load_model(model_dir), load_model(again.out_dir)
    for (ka, va), (kb, vb) in zip(a.model.state_dict().items(), b.model.state_dict().items(), strict=True):
        assert ka == kb
        assert np.array_equal(va.numpy(), vb.numpy()), ka
    assert a.meta["metrics"] == b.meta["metrics"]


def test_the_saved_model_reproduces_its_recorded_metrics(model_dir):
    saved = load_model(model_dir)
    again = saved.evaluate_validation()
    assert again.nodes == saved.meta["data"]["validation_nodes"] > 0
    assert again == saved.metrics


def test_a_learned_scorer_plans_valid_rearrangements(model_dir):
    scorer = LearnedScorer(load_model(model_dir))
    for name in ("nonmonotone", "blocker", "prerelocation"):
        sc = data_scenario(name)
        result = plan(sc, "boss-learned", time_limit_s=600, scorer=scorer)
        assert result.success, result.reason
        assert_valid(sc, result)


def test_a_model_of_other_features_is_refused(model_dir, tmp_path):
    meta = json.loads((model_dir / META).read_text())
    meta["box_features"] = meta["box_features"][:-1]
    (tmp_path / META).write_text(json.dumps(meta))
    (tmp_path / WEIGHTS).write_bytes((model_dir / WEIGHTS).read_bytes())
    with pytest.raises(RelopushError, match="other features"):
        load_model(tmp_path)
    with pytest.raises(ModelError, match="missing: no learned scorer"):
        load_model(tmp_path / "missing")


def test_no_trace_is_a_clear_error(tmp_path):
    with pytest.raises(RelopushError, match="no trace files"):
        read_traces(tmp_path)


def test_examples_keep_the_plans_path_first_and_respect_the_cap(traces):
    from planner.trace import load_trace

    for name in SCENES:
        t = load_trace(traces / f"{name}.json")
        tried = [n for n in t.nodes if n.tried and n.candidates]
        on_path = sum(n.solved for n in tried)
        examples = examples_of(t)
        assert len(examples) == len(tried)  # every node where a candidate was tried, dead ends left out
        assert all(np.isfinite(e.cost_to_go) for e in examples[:on_path])
        assert all(np.isnan(e.cost_to_go) for e in examples[on_path:])
        assert len(examples_of(t, cap=1)) == 1


def test_solution_examples_are_the_choices_the_plan_took(traces):
    from planner.trace import load_trace

    for name in SCENES:
        t = load_trace(traces / f"{name}.json")
        path = [n for n in sorted(t.nodes, key=lambda n: n.index) if n.solved and n.tried and n.candidates]
        examples = examples_of(t, target="solution")
        assert [e.candidate_target for e in examples] == [n.realised for n in path]
        assert all(np.isfinite(e.cost_to_go) for e in examples)
    # At the nonmonotone pair's root the search backtracked: the first choice shut a box out, the plan took the other.
    root = load_trace(traces / "nonmonotone.json").nodes[0]
    first = examples_of(load_trace(traces / "nonmonotone.json"), cap=1, target="first")[0]
    solution = examples_of(load_trace(traces / "nonmonotone.json"), cap=1, target="solution")[0]
    assert root.tried[0][1] != "solved"
    assert first.box_target != solution.box_target


def test_box_order_ranks_by_predicted_cost_or_by_choice():
    logits, cost = torch.tensor([0.0, 2.0, 1.0]), torch.tensor([3.0, 1.0, 2.0])
    assert box_keys(logits, cost, "cost").argsort().tolist() == [1, 2, 0]  # cheapest predicted first
    assert box_keys(logits, cost, "choice").argsort().tolist() == [1, 2, 0]  # largest logit first
    assert box_keys(torch.tensor([5.0, 0.0, 1.0]), cost, "choice").argsort().tolist() == [0, 2, 1]
    with pytest.raises(ConfigError, match="box_order must be one of choice, cost"):
        ScorerConfig(box_order="sideways")


@pytest.mark.parametrize("order", ["choice", "cost"])
def test_a_scorer_ranks_boxes_as_its_model_says(model_dir, order):
    saved = load_model(model_dir)
    meta = {**saved.meta, "config": {**saved.meta["config"], "box_order": order}}
    scorer = LearnedScorer(SavedModel(saved.path, saved.model, meta))
    sc = data_scenario("nonmonotone")
    ctx = PlanningContext.create(sc, resolve_planner("boss-learned"))
    state = ctx.problem.initial_state()
    node = SearchNode(ctx.problem, state, 0, state.undelivered, box_features(ctx.builder.node(state), 0), ())
    boxes = torch.from_numpy(node.features.values.astype(np.float32))[None]
    with torch.no_grad():
        h = saved.model.encode(boxes, torch.ones(boxes.shape[:2], dtype=torch.bool))
        head = saved.model.box_cost_head if order == "cost" else saved.model.box_head
        out = head(h).squeeze(-1)[0].numpy()[list(node.boxes_left)]
    expected = out if order == "cost" else -out  # lower first: a predicted cost, or a negated logit
    assert np.allclose(scorer.score_boxes(node), expected, atol=1e-6)


def test_a_model_folder_that_cannot_be_replaced_is_refused_before_training(traces, model_dir, tmp_path, monkeypatch):
    import shutil

    import agents.learning.scorer as scorer

    def no_training(*args, **kwargs):
        raise AssertionError("trained before the folder was checked")

    out = tmp_path / "model"
    shutil.copytree(model_dir, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    (out / "validation.npz").unlink()
    (out / "validation.npz").symlink_to(tmp_path / "elsewhere.npz")
    monkeypatch.setattr(scorer, "_train", no_training)
    with pytest.raises(RelopushError, match=r"validation\.npz: is a symbolic link"):
        train_scorer(traces, out, TINY)
    (out / "validation.npz").unlink()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(RelopushError, match=r"notes\.txt: not one of the files this command writes"):
        train_scorer(traces, out, TINY)
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name in before} == {
        k: v for k, v in before.items() if k != "validation.npz"
    }


def test_a_model_folder_is_replaced_as_a_whole(traces, model_dir, tmp_path):
    import shutil

    out = tmp_path / "model"
    shutil.copytree(model_dir, out)
    assert (out / "validation.npz").is_file()
    train_scorer(traces, out, ScorerConfig(**{**TINY.__dict__, "validation_fraction": 0.0}))
    # No validation split this time: the old split is gone with the old model, not left to disagree with it.
    assert sorted(p.name for p in out.iterdir()) == ["curve.png", META, WEIGHTS]
    assert json.loads((out / META).read_text())["data"]["validation_nodes"] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]
