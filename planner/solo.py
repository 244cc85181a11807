"""Worlds of one box: what a box can do with every other box removed (DESIGN 5.7).

Two questions of the search are asked of a box alone in the room, at the pose it has in a node:

* **hopeless**: it has no candidate even alone. More boxes only take options away, so such a box can never be
  delivered from that pose: the node is a dead end.
* **goal conflicts**: the goals of other boxes that its cheapest solo delivery sweeps over (robot footprint and box
  footprint along every push). A box delivered onto such a goal stays there as an obstacle across the other box's
  easiest way home; the charge of ``goal_conflict_m`` (:func:`conflict_counts`) delivers it later.

The answers are cached per box pose: a node changes the poses of one or a few boxes, so most questions of a node
were answered at its parent.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from planner.blocking import push_footprints
from planner.cache import CacheTable, unbounded_table
from planner.config import PtGraphConfig
from planner.context import PlanningContext
from planner.pt_graph import Candidate
from planner.world import Problem, WorldState
from relopush_env.geometry import FloatArray, rect_corners, rects_overlap


def world_of(
    problem: Problem, boxes: Sequence[int], config: PtGraphConfig, deadline: Callable[[], None], tag: str
) -> PlanningContext:
    """A planning context for only ``boxes`` of the scenario (in that order), the others removed.

    Args:
        problem: The full problem.
        boxes: The boxes kept, as indices of the full problem.
        config: The planner configuration.
        deadline: Called inside its transit searches and builds.
        tag: Appended to the scenario's name (``NAME:tag``).
    """
    sc = problem.scenario
    objects = tuple(sc.objects[b] for b in boxes)
    goals = tuple(sc.goal_of(o.id) for o in objects)
    context = PlanningContext.create(replace(sc, name=f"{sc.name}:{tag}", objects=objects, goals=goals), config)
    context.transits.deadline = deadline
    return context


def swept_footprints(problem: Problem, cand: Candidate, sample_step: float) -> FloatArray:
    """The robot's and the box's footprints along every push of a candidate, ``(k, 4, 2)`` corners, metres."""
    pushes = [push for leg in cand.legs for push in leg.pushes]
    return np.concatenate([push_footprints(problem, push, 0.0, sample_step) for push in pushes], axis=0)


class SoloWorlds:
    """Each box of a scenario alone in its room, asked about the poses the box takes during one planning call.

    Args:
        problem: The planning problem (its scenario's boxes and goals).
        config: The planner configuration (every solo world plans with it).
        deadline: Called inside the builds; raises when the planning call's budget is spent.
        cache: Where the answers go (tables named after this one; default: fresh unbounded ones). A box's
            answers depend on its pose alone, so a table that outlives the planning call (an environment's,
            per scenario and configuration) serves later calls unchanged.
    """

    def __init__(
        self,
        problem: Problem,
        config: PtGraphConfig,
        deadline: Callable[[], None],
        cache: CacheTable | None = None,
    ) -> None:
        self.problem = problem
        self.config = config
        self.deadline = deadline
        self._contexts: dict[int, PlanningContext] = {}
        root = unbounded_table() if cache is None else cache
        self._candidates = root.child("solo-candidates")
        self._crossed = root.child("solo-crossed")
        self._goals: FloatArray | None = None

    def _context(self, box: int) -> PlanningContext:
        context = self._contexts.get(box)
        if context is None:
            tag = self.problem.scenario.objects[box].id
            context = self._contexts[box] = world_of(self.problem, (box,), self.config, self.deadline, tag)
        return context

    def candidates(self, box: int, pose: FloatArray) -> tuple[Candidate, ...]:
        """The candidates of ``box`` at ``pose`` with every other box removed, cheapest first (box index 0)."""
        key = (box, pose.tobytes())
        found = self._candidates.get(key)
        if found is None:
            context = self._context(box)
            state = WorldState(pose.reshape(1, 3), (False,), context.problem.initial_state().robot)
            found = self._candidates[key] = tuple(context.builder.build(state, deadline=self.deadline).candidates)
        return found

    def hopeless(self, box: int, pose: FloatArray) -> bool:
        """Whether ``box`` at ``pose`` has no candidate even with every other box removed."""
        return not self.candidates(box, pose)

    def crossed_goals(self, box: int, pose: FloatArray) -> frozenset[int]:
        """The other boxes whose goal footprints the cheapest solo delivery of ``box`` from ``pose`` sweeps over.

        Empty when the box has no solo candidate (the search finds that node a dead end anyway).
        """
        key = (box, pose.tobytes())
        crossed = self._crossed.get(key)
        if crossed is None:
            found = self.candidates(box, pose)
            crossed = frozenset()
            if found:
                sweep = swept_footprints(self._context(box).problem, found[0], self.config.collision.sample_step)
                hits = rects_overlap(sweep[:, None], self._goal_corners()[None]).any(axis=0)
                crossed = frozenset(int(b) for b in np.flatnonzero(hits) if b != box)
            self._crossed[key] = crossed
        return crossed

    def _goal_corners(self) -> FloatArray:
        if self._goals is None:
            p = self.problem
            self._goals = rect_corners(p.goals, p.sizes[:, 0], p.sizes[:, 1])
        return self._goals


def conflict_counts(solo: SoloWorlds, state: WorldState, boxes: Sequence[int]) -> dict[int, int]:
    """Per box still to deliver: how many of the others' cheapest solo deliveries sweep over its goal."""
    counts = dict.fromkeys(boxes, 0)
    for other in boxes:
        for box in solo.crossed_goals(other, state.poses[other]):
            if box in counts:
                counts[box] += 1
    return counts
