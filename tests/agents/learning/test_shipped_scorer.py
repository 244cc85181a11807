"""The scorer shipped in the package (agents/data/scorer): made by the documented command, it reproduces its record."""

import pytest

pytest.importorskip("torch")

from agents.learning.scorer import VALIDATION, load_model


def test_the_shipped_model_reproduces_its_recorded_metrics():
    saved = load_model()
    assert saved.evaluate_validation() == saved.metrics
    assert saved.metrics.nodes > 100
    assert saved.meta["command"].startswith("relopush train-scorer")


def test_the_shipped_model_is_small():
    saved = load_model()
    assert sum(f.stat().st_size for f in saved.path.iterdir() if f.name != VALIDATION) < 1_000_000
