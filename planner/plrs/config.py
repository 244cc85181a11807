"""Settings of plRS-Push (DESIGN 5.8): buffer sampling, recursion limits and the options tried per box."""

from __future__ import annotations

from dataclasses import dataclass, field

from planner.config import PlannerConfig
from planner.motion.collision import CollisionConfig
from planner.motion.transit import TransitConfig
from planner.pt_graph import GraphConfig
from relopush_env.config import check_fields


@dataclass(frozen=True)
class PlrsPushConfig(PlannerConfig):
    """plRS-Push (``algorithm: plrs``; metres).

    Attributes:
        collision: Swept-check settings of pushes.
        transit: Transit (robot without a box) planner settings.
        approach_room: A box's first push from a side needs the robot to fit this far straight behind that
            side's pre-push pose, metres (the PT-graph's ``graph.approach_room``).
        seed: Seed of the ``numpy.random.Generator`` that samples the buffer poses (once per planning call, so
            the same scenario always gets the same buffers).
        buffer_samples: Buffer poses ``(x, y, yaw)`` sampled uniformly over the workspace; each is a target of
            a Dubins push from every approachable side of a blocker.
        slide_step: Spacing of the straight slides of a blocker along its side directions (buffers reached by
            a straight push).
        slide_max: Longest straight slide.
        max_depth: Levels of blockers cleared recursively: 1 clears the boxes in the way of a delivery; 2 also
            the boxes in the way of those boxes' pushes to their buffers; and so on.
        max_clears: Blockers one push may clear before it is given up (each time the first box in its way).
        pushes_per_box: Direct pushes of a box to its goal tried at a search node, fewest blockers and then
            shortest first.
        buffers_per_blocker: Buffer pushes tried per blocker (each costs a transit search and, when it is
            blocked itself, a recursive clearing).
        check_chunk: Buffer pushes swept-checked at a time, in order of preference.
        keep_out_clearance: Gap between a box in its buffer and the swept footprints it clears.
    """

    algorithm: str = "plrs"
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    transit: TransitConfig = field(default_factory=TransitConfig)
    approach_room: float = GraphConfig.approach_room
    seed: int = 0
    buffer_samples: int = 256
    slide_step: float = 0.1
    slide_max: float = 2.0
    max_depth: int = 2
    max_clears: int = 3
    pushes_per_box: int = 4
    buffers_per_blocker: int = 6
    check_chunk: int = 64
    keep_out_clearance: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_algorithm("plrs")
        owner = f"planner {self.name!r}"
        check_fields(self, owner, ("approach_room",), 0.0)
        check_fields(self, owner, ("seed",), 0, integer=True)
        check_fields(self, owner, ("buffer_samples", "max_clears", "pushes_per_box", "buffers_per_blocker",
                                   "check_chunk"), 1, integer=True)  # fmt: skip
        check_fields(self, owner, ("max_depth",), 0, integer=True)
        check_fields(self, owner, ("slide_step", "slide_max"), 0.0, open_low=True)
        check_fields(self, owner, ("keep_out_clearance",), 0.0)
