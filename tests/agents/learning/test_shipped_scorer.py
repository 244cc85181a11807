"""The scorers shipped in the package (agents/data/scorer, and scorer-dense as ``dense``): made by their documented
commands, they reproduce their records."""

import pytest

pytest.importorskip("torch")

from agents.learning.policies import ModelError, model_digest, model_file
from agents.learning.scorer import SHIPPED_SCORERS, VALIDATION, load_model

MODELS = [None, *SHIPPED_SCORERS]


@pytest.mark.parametrize("name", MODELS)
def test_the_shipped_model_reproduces_its_recorded_metrics(name):
    saved = load_model(name)
    assert saved.evaluate_validation() == saved.metrics
    assert saved.metrics.nodes > 100
    assert saved.meta["command"].startswith("relopush train-scorer")


@pytest.mark.parametrize("name", MODELS)
def test_the_shipped_model_is_small(name):
    saved = load_model(name)
    assert sum(f.stat().st_size for f in saved.path.iterdir() if f.name != VALIDATION) < 1_000_000


def test_the_dense_scorer_is_found_by_name_and_is_another_model():
    assert model_file("scorer", "dense").name == "scorer-dense"
    assert load_model("dense").meta["config"]["target"] == "solution"
    assert model_digest("scorer", "dense") != model_digest("scorer")


def test_an_unknown_name_lists_the_shipped_ones(tmp_path):
    with pytest.raises(ModelError, match="or a shipped scorer's name: dense"):
        model_file("scorer", str(tmp_path / "sparse"))


@pytest.mark.parametrize("scene", ["nonmonotone", "blocker"])
def test_boss_learned_with_the_dense_scorer_plans_valid_plans(scene):
    from helpers import assert_valid, data_scenario

    from agents.learning.policies import load_policy
    from planner import plan

    sc = data_scenario(scene)
    result = plan(sc, "boss-learned", time_limit_s=600, scorer=load_policy("scorer", "dense"))
    assert result.success, result.reason
    assert_valid(sc, result)
