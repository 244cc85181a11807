"""What a learned model sees of the search and what it returns (docs/design.md sections 5.7 and 6b).

At every node the search (:mod:`planner.search`) builds a :class:`SearchNode` and may ask a
:class:`CandidateScorer` for

* one score per box still to deliver, before any of its candidates is built (which boxes get the expensive
  candidate construction first, in ``lazy: learned`` mode), and
* one score per candidate, as candidates are built (which one is tried first).

Scores sort ascending, like costs: the lowest is tried first. The scorer only orders; the search keeps the
precedence rules that make it complete (restart promotions and conflict-directed moves come before any score,
see :class:`planner.search.Search`) and tries every candidate before it gives up on a node. Scorers live above
the planner (a torch model in ``agents/learning/scorer.py``); this module is numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from planner.features import BoxFeatures, candidate_features
from planner.pt_graph import Candidate
from planner.world import Problem, WorldState
from relopush_env.geometry import FloatArray


@dataclass(frozen=True, eq=False)
class SearchNode:
    """One node of the search, as a scorer sees it.

    Attributes:
        problem: The planning problem.
        state: The world at the node.
        depth: Search depth (deliveries on the way from the root).
        boxes_left: The boxes still to deliver, in index order.
        features: Cheap per-box features of every box (:func:`planner.features.box_features`).
        candidates: The candidates built at this node so far, in the order they were built.
    """

    problem: Problem
    state: WorldState
    depth: int
    boxes_left: tuple[int, ...]
    features: BoxFeatures
    candidates: tuple[Candidate, ...]

    def candidate_features(self, candidates: Sequence[Candidate]) -> FloatArray:
        """Features of some candidates of this node (:func:`planner.features.candidate_features`)."""
        return candidate_features(candidates)


@runtime_checkable
class CandidateScorer(Protocol):
    """Orders the boxes and candidates of a search node; lower scores are tried first."""

    def score_boxes(self, node: SearchNode) -> FloatArray:
        """One score per box of ``node.boxes_left`` (same order), before its candidates are built."""
        ...

    def score_candidates(self, node: SearchNode, candidates: Sequence[Candidate]) -> FloatArray:
        """One score per candidate (same order); ``node.candidates`` holds every candidate built so far."""
        ...


def checked_scores(scores: object, n: int, what: str) -> FloatArray:
    """A scorer's answer as ``(n,)`` floats.

    Raises:
        ValueError: Wrong shape or a non-finite score (a scorer bug must not reorder the search silently).
    """
    a = np.asarray(scores, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"scorer returned {a.shape[0]} {what} scores for {n} {what}s")
    if not np.isfinite(a).all():
        raise ValueError(f"scorer returned a non-finite {what} score: {a.tolist()}")
    return a
