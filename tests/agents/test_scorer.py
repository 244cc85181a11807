"""The learned scorer: traces in, a deterministic model out, used inside the search; every plan validated."""

import json

import numpy as np
import pytest
from helpers import assert_valid, data_scenario

pytest.importorskip("torch")

from agents.scorer import (
    META,
    WEIGHTS,
    LearnedScorer,
    ScorerConfig,
    examples_of,
    load_model,
    read_traces,
    train_scorer,
)
from planner import plan
from planner.trace import SearchTrace
from relopush_env.errors import RelopushError

SCENES = ("nonmonotone", "blocker", "prerelocation", "goal_occupied", "two_straight", "straight_push")
TINY = ScorerConfig(seed=3, width=16, heads=2, layers=1, epochs=3, batch_size=4, validation_fraction=0.34)


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    out = tmp_path_factory.mktemp("traces")
    for name in SCENES:
        sc = data_scenario(name)
        records = []
        result = plan(sc, "boss", time_limit_s=600, trace=records.append)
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


def test_examples_are_the_nodes_on_the_plans_path(traces):
    instances = read_traces(traces)
    assert [name for name, _ in instances] == sorted(data_scenario(n).name for n in SCENES)
    for _, examples in instances:
        assert examples
        for e in examples:
            assert e.choosable[e.box_target]
            assert e.candidate_box[e.candidate_target] == e.box_target
            assert e.cost_to_go > 0.0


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
    with pytest.raises(RelopushError, match="not a scorer model folder"):
        load_model(tmp_path / "missing")


def test_no_trace_is_a_clear_error(tmp_path):
    with pytest.raises(RelopushError, match="no trace files"):
        read_traces(tmp_path)


def test_examples_skip_nodes_off_the_path(traces):
    from planner.trace import load_trace

    t = load_trace(traces / "nonmonotone.json")
    on_path = [n for n in t.nodes if n.realised is not None]
    assert len(examples_of(t)) == len(on_path) < len(t.nodes)
