"""The learned scorer a planner configuration needs, for the commands that plan (plan, bench, evaluate)."""

from __future__ import annotations

from planner.config import PlannerConfig
from planner.scoring import CandidateScorer


def load_scorer_for(config: PlannerConfig, path: str | None = None) -> CandidateScorer | None:
    """The scorer of a ``lazy: learned`` planner (the model folder ``path``, default the shipped model), else None.

    Raises:
        RelopushError: The model folder cannot be loaded, or torch is missing.
    """
    if config.lazy != "learned":
        return None
    from agents.scorer import load_scorer

    return load_scorer(path)
