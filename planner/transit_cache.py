"""Transit queries of one planning call, cached per world state and query (DESIGN 5.3, 5.7).

The search asks for the same robot motions many times (a candidate tried again after backtracking, the
re-approach of a prerelocation verified when the prerelocation is found and used again when it is executed), and
builds one configuration-space lookup per world state. This cache keeps both for the duration of one plan.

A world's grids cover its planning region (:func:`planner.motion.transit.planning_region`): the workspace within
``region_margin`` of the state's boxes, every goal and the scenario's robot start, so that their memory follows
the boxes' neighbourhood rather than the room. The cache's ``deadline`` (the search's time budget, when it sets
one) is handed to every world it builds and every query it runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planner.motion.cspace import Deadline
from planner.motion.transit import TransitConfig, TransitResult, TransitWorld, plan_transit, planning_region
from planner.pushing import Push
from planner.world import Problem, WorldState
from relopush_env.geometry import MAX_SAMPLE_SPACING, Bounds, FloatArray


@dataclass(frozen=True, eq=False)
class Approach:
    """A transit that ends in contact with a box, ready to push.

    Attributes:
        path: ``(M, 4)`` rows ``[x, y, yaw, dir]`` from the robot's pose to the contact pose; the last samples
            are the straight approach from the pre-push pose.
        length: Driven length, metres.
        n_expanded: Transit search expansions spent.
    """

    path: FloatArray
    length: float
    n_expanded: int


def straight_run(start: FloatArray, contact: FloatArray, step: float = MAX_SAMPLE_SPACING) -> FloatArray:
    """The straight forward run from a pre-push pose into contact, rows ``[x, y, yaw, +1]`` after ``start``.

    Sampled at most ``step`` metres apart (the Plan contract): the pre-push gap is 1 cm for the MuSHR spec but
    17.5 cm for the ICRA one.
    """
    gap = float(np.hypot(*(contact[:2] - start[:2])))
    n = max(1, int(np.ceil(gap / step - 1e-9)))
    t = np.arange(1, n + 1)[:, None] / n
    xy = start[:2] + t * (contact[:2] - start[:2])
    rows = np.column_stack([xy, np.full(n, contact[2]), np.ones(n)])
    rows[-1, :3] = contact
    return rows


class TransitCache:
    """Transit worlds per world state and transit results per query, for one planning call.

    Attributes:
        deadline: Called by every world construction and transit query between their parts; raises to stop them
            (a search sets it to its own time check, so that a budget holds inside them). ``None``: no deadline.
    """

    def __init__(self, problem: Problem, config: TransitConfig) -> None:
        """Create empty caches for ``problem``."""
        self.problem = problem
        self.config = config
        self.deadline: Deadline | None = None
        self._worlds: dict[bytes, TransitWorld] = {}
        self._results: dict[bytes, TransitResult] = {}
        self.n_queries = 0
        self.n_expanded = 0

    def forget(self) -> None:
        """Drop every world and result (a caller that will not see these box poses again frees their memory)."""
        self._worlds.clear()
        self._results.clear()

    def region(self, state: WorldState) -> Bounds:
        """The planning region of a state: the workspace within ``region_margin`` of its boxes, goals and robot start.

        The robot start is the scenario's, not the state's: while planning the robot stands near a box or there,
        and a world serves every state with the same box poses, whatever the robot pose.
        """
        p = self.problem
        anchors = np.concatenate([state.poses[:, :2], p.goals[:, :2], np.asarray(p.scenario.robot.pose)[None, :2]])
        return planning_region(p.bounds, anchors, self.config.region_margin)

    def world(self, state: WorldState) -> TransitWorld:
        """The transit world of a state: every box an obstacle at its current pose, grids over its region."""
        key = state.poses.tobytes()
        w = self._worlds.get(key)
        if w is None:
            obstacles = state.obstacles(self.problem).corners
            w = TransitWorld(self.problem.bounds, obstacles, self.problem.spec, self.config,
                             region=self.region(state), deadline=self.deadline)  # fmt: skip
            self._worlds[key] = w
        return w

    def plan(
        self, state: WorldState, start: ArrayLike, goal: ArrayLike, max_expansions: int | None = None
    ) -> TransitResult:
        """A transit from ``start`` to ``goal`` among the boxes of ``state``.

        Cached per query; a failure for want of budget is asked again with a larger budget.
        """
        s = np.asarray(start, dtype=float)
        g = np.asarray(goal, dtype=float)
        budget = self.config.max_expansions if max_expansions is None else max_expansions
        key = state.poses.tobytes() + s.tobytes() + g.tobytes()
        hit = self._results.get(key)
        if hit is not None and (hit.success or hit.n_expanded >= budget or "budget" not in (hit.reason or "")):
            return hit
        res = plan_transit(self.world(state), s, g, budget, self.deadline)
        self.n_queries += 1
        self.n_expanded += res.n_expanded
        self._results[key] = res
        return res

    def approach_along(self, state: WorldState, path: FloatArray, push: Push) -> Approach | str:
        """A known transit to the pre-push pose of ``push`` (found in another state), then straight to contact.

        The path is checked again here, exactly, against this state's boxes (they may have moved since it was
        found); if it no longer fits, a transit is planned instead.
        """
        contact = push.robot_start
        world = self.world(state)
        if not bool(world.is_free(contact[None])[0]):
            return "the contact pose is in collision"
        if not bool(world.is_free(path[:, :3]).all()):
            return self.approach(state, path[0, :3], push)
        length = float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())
        gap = float(np.hypot(*(contact[:2] - path[-1, :2])))
        return Approach(np.concatenate([path, straight_run(path[-1], contact)], axis=0), length + gap, 0)

    def approach(self, state: WorldState, start: ArrayLike, push: Push) -> Approach | str:
        """Transit from ``start`` to the pre-push pose of ``push``, then straight to its contact pose.

        Returns:
            The approach, or the reason it failed.
        """
        return self.approach_contact(state, start, push.robot_start)

    def approach_contact(self, state: WorldState, start: ArrayLike, contact: FloatArray) -> Approach | str:
        """Transit from ``start`` to the pre-push pose behind a contact pose, then the straight run into contact.

        Args:
            state: The world (every box an obstacle).
            start: Robot pose.
            contact: The contact pose (bumper on the box face).
        """
        gap = self.problem.spec.prepush_gap
        prepush = np.array([contact[0] - gap * np.cos(contact[2]), contact[1] - gap * np.sin(contact[2]), contact[2]])
        world = self.world(state)
        if not bool(world.is_free(contact[None])[0]):
            return "the contact pose is in collision"
        res = self.plan(state, start, prepush)
        if res.path is None:
            return f"transit to the pre-push pose failed: {res.reason}"
        tail = straight_run(res.path[-1], contact)
        return Approach(np.concatenate([res.path, tail], axis=0), res.length_m + gap, res.n_expanded)
