"""Search traces: what the search saw and did at every node, for training learned scorers (docs/design.md 6b).

A :class:`NodeRecord` holds, for one expanded node: the cheap features of every box (before any candidate was
built), the candidates built there with their features, the order they were tried in and the outcome of each
(not realisable, subtree failed, solved), and, for nodes on the path of the final plan, the pushing length from
that node to the end of the plan (the cost-to-go). A :class:`SearchTrace` is the records of one planning call
with the instance and the plan's outcome; it round-trips through JSON exactly (floats are written with ``repr``
precision).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from planner.features import BOX_FEATURES, CANDIDATE_FEATURES
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text
from relopush_env.geometry import FloatArray

Outcome = Literal["unrealisable", "failed", "solved"]
#: Version of the trace file format.
TRACE_VERSION = 1


class TraceError(RelopushError, ValueError):
    """A trace file is malformed or of another version; the message names the file and the field."""


@dataclass(frozen=True)
class CandidateRecord:
    """One candidate built at a node.

    Attributes:
        box: The box it rearranges.
        cost: Its cost (pushing length plus clearing estimates), metres.
        kind: ``direct``, ``via`` or ``prerelocation``.
        blockers: Boxes it clears first.
        leg_lengths: Pushing length of each leg, metres.
        features: Its row of :func:`planner.features.candidate_features` (among the node's candidates).
    """

    box: int
    cost: float
    kind: str
    blockers: tuple[int, ...]
    leg_lengths: tuple[float, ...]
    features: tuple[float, ...]


@dataclass
class NodeRecord:
    """One expanded node of a search.

    Attributes:
        index: Expansion order (0 is the root).
        depth: Deliveries on the way from the root.
        boxes_left: Boxes still to deliver.
        box_poses: ``(n, 3)`` box poses at the node.
        robot: Robot pose at the node.
        box_features: ``(n, len(BOX_FEATURES))`` cheap features of every box.
        candidates: Candidates built at the node, in build order.
        tried: ``(candidate index, outcome)`` in the order the search tried them.
        solved: Whether the subtree of this node was solved.
        cost_to_go: Pushing length from this node to the end of the final plan, metres (NaN off that path).
        steps_before: Plan steps before this node (internal bookkeeping for ``cost_to_go``).
    """

    index: int
    depth: int
    boxes_left: tuple[int, ...]
    box_poses: FloatArray
    robot: FloatArray
    box_features: FloatArray
    candidates: list[CandidateRecord] = field(default_factory=list)
    tried: list[tuple[int, Outcome]] = field(default_factory=list)
    solved: bool = False
    cost_to_go: float = math.nan
    steps_before: int = 0

    @property
    def realised(self) -> int | None:
        """Index of the candidate whose subtree solved the node, if any."""
        return next((i for i, outcome in self.tried if outcome == "solved"), None)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able mapping."""
        return {
            "index": self.index,
            "depth": self.depth,
            "boxes_left": list(self.boxes_left),
            "box_poses": self.box_poses.tolist(),
            "robot": self.robot.tolist(),
            "box_features": self.box_features.tolist(),
            "candidates": [
                {
                    "box": c.box,
                    "cost": c.cost,
                    "kind": c.kind,
                    "blockers": list(c.blockers),
                    "leg_lengths": list(c.leg_lengths),
                    "features": list(c.features),
                }
                for c in self.candidates
            ],
            "tried": [[i, o] for i, o in self.tried],
            "solved": self.solved,
            "cost_to_go": None if math.isnan(self.cost_to_go) else self.cost_to_go,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NodeRecord:
        """The inverse of :meth:`to_dict`."""
        return cls(
            int(d["index"]),
            int(d["depth"]),
            tuple(int(b) for b in d["boxes_left"]),
            np.asarray(d["box_poses"], dtype=float).reshape(-1, 3),
            np.asarray(d["robot"], dtype=float),
            np.asarray(d["box_features"], dtype=float).reshape(-1, len(BOX_FEATURES)),
            [
                CandidateRecord(
                    int(c["box"]),
                    float(c["cost"]),
                    str(c["kind"]),
                    tuple(int(b) for b in c["blockers"]),
                    tuple(float(v) for v in c["leg_lengths"]),
                    tuple(float(v) for v in c["features"]),
                )
                for c in d["candidates"]
            ],
            [(int(i), o) for i, o in d["tried"]],
            bool(d["solved"]),
            math.nan if d["cost_to_go"] is None else float(d["cost_to_go"]),
        )


@dataclass
class SearchTrace:
    """The records of one planning call.

    Attributes:
        instance: The scenario's name.
        planner: The planner's name.
        success: Whether the plan succeeded.
        push_length_m: The plan's pushing length, metres (0 for a failure).
        planning_time_s: Planning time, seconds.
        nodes: The node records in expansion order.
    """

    instance: str
    planner: str
    success: bool
    push_length_m: float
    planning_time_s: float
    nodes: list[NodeRecord]

    def to_json(self) -> str:
        """The trace as JSON text (box and candidate feature names included, for readers)."""
        return json.dumps(
            {
                "version": TRACE_VERSION,
                "instance": self.instance,
                "planner": self.planner,
                "success": self.success,
                "push_length_m": self.push_length_m,
                "planning_time_s": self.planning_time_s,
                "box_features": list(BOX_FEATURES),
                "candidate_features": list(CANDIDATE_FEATURES),
                "nodes": [n.to_dict() for n in self.nodes],
            }
        )

    def save(self, path: str | Path) -> Path:
        """Write the trace to a JSON file, atomically."""
        return atomic_write_text(path, self.to_json())


def load_trace(path: str | Path) -> SearchTrace:
    """Read a trace file written by :meth:`SearchTrace.save`.

    Raises:
        TraceError: Not a trace of this version, or its feature names differ from this code's (a trace made by
            another featuriser must not be trained on silently).
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TraceError(f"{p}: not a readable trace file: {exc}") from None
    if not isinstance(d, dict) or d.get("version") != TRACE_VERSION:
        raise TraceError(f"{p}: version: expected trace version {TRACE_VERSION}")
    if tuple(d.get("box_features", ())) != BOX_FEATURES or tuple(d.get("candidate_features", ())) != CANDIDATE_FEATURES:
        raise TraceError(f"{p}: box_features/candidate_features: made by another featuriser; regenerate the traces")
    try:
        nodes = [NodeRecord.from_dict(n) for n in d["nodes"]]
        return SearchTrace(
            str(d["instance"]),
            str(d["planner"]),
            bool(d["success"]),
            float(d["push_length_m"]),
            float(d["planning_time_s"]),
            nodes,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise TraceError(f"{p}: malformed trace: {exc!r}") from None
