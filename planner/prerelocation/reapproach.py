"""The re-approach of a prerelocation: from the end of the first push to the pre-push pose of the final one.

When the final push starts on another face (``m != 0``) the robot lets go of the box at its intermediate pose and
drives around it (DESIGN 5.5: every accepted prerelocation has a transit re-approach). Two ways to find one,
per ``PrerelocationConfig.reapproach``: a manoeuvre of the library planned once in the box frame that is free
here (:mod:`planner.motion.regrasp`, milliseconds), or a transit search (:class:`~planner.transit_cache.TransitCache`,
hundreds of milliseconds, and the whole budget when it fails).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planner.motion.collision import Obstacles, footprints_free
from planner.motion.push_pose import robot_behind
from planner.motion.regrasp import find_regrasp, library_for
from planner.prerelocation.candidates import Prerelocation
from planner.prerelocation.config import PrerelocationConfig
from planner.pushing import Push, PushBatch
from planner.transit_cache import TransitCache
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, FloatArray, wrap_angle


class Reapproacher:
    """Finds and re-checks re-approaches for the boxes of one planning problem."""

    def __init__(self, problem: Problem, transits: TransitCache, config: PrerelocationConfig) -> None:
        """Bind the problem, the shared transit cache and the settings (``reapproach`` and its budgets)."""
        self.problem = problem
        self.transits = transits
        self.config = config

    def attach(
        self,
        state: WorldState,
        box: int,
        pushes: tuple[PushBatch, PushBatch],
        m: FloatArray,
        blockers: list[tuple[int, ...]],
        thorough: bool,
    ) -> tuple[Prerelocation, ...]:
        """The first ``n_keep`` verified rows, in order, that have a re-approach (or need none).

        Args:
            state: The world.
            box: The box.
            pushes: The first and the final push of each row.
            m: Per row, the final push's heading relative to the first's in quarter turns (0: no regrasp).
            blockers: Per row, the boxes in the way of the final push.
            thorough: Spend ``thorough_searches`` searches at the full transit budget (see
                :meth:`~planner.prerelocation.PrerelocationPlanner.find`).
        """
        first, final = pushes
        out: list[Prerelocation] = []
        cfg = self.config
        mode = cfg.reapproach
        max_searches = cfg.thorough_searches if thorough else cfg.reapproach_searches
        budget = None if thorough else cfg.reapproach_expansions
        searches = 0
        for i in range(len(m)):
            a, b = first.push(i), final.push(i)
            turn = int(m[i]) % 4
            path: FloatArray | None = None
            if turn and mode in ("library", "both"):
                path = self.library(state, box, a, b, turn)
            if turn and path is None and mode in ("search", "both") and searches < max_searches:
                searches += 1
                after = state.moved(box, a.box_end, a.robot_end)
                found = self.transits.plan(after, a.robot_end, self.prepush(b), budget)
                path = found.path
            if turn and path is None and mode != "none":
                continue
            out.append(Prerelocation(a, b, a.length + b.length, turn != 0, path, blockers[i]))
            if len(out) >= cfg.n_keep:
                break
        return tuple(out)

    def refresh(self, state: WorldState, box: int, pre: Prerelocation) -> Prerelocation | None:
        """A prerelocation found in another state, with its re-approach checked again in ``state``.

        The pushes are the caller's to re-check (in a batch). A re-approach that now hits a box (one that moved
        since) is replaced by another free manoeuvre of the library, or the prerelocation is dropped (``None``).
        """
        if not pre.regrasp:
            return pre
        p = self.problem
        others = np.array([j for j in range(p.n) if j != box], dtype=np.int64)
        obstacles = Obstacles.from_poses(state.poses[others], p.sizes[others])
        if pre.reapproach is not None and footprints_free(pre.reapproach[:, :3], p.spec.footprint, obstacles,
                                                          p.bounds).all():  # fmt: skip
            return pre
        turn = int(np.round(wrap_angle(pre.final.robot_start[2] - pre.first.robot_end[2]) / HALF_PI)) % 4
        path = self.library(state, box, pre.first, pre.final, turn)
        return None if path is None else replace(pre, reapproach=path)

    def prepush(self, push: Push) -> FloatArray:
        """The pre-push pose of a push: ``prepush_gap`` behind its contact pose."""
        return robot_behind(push.box_start, push.robot_start[2], push.offset + self.problem.spec.prepush_gap)

    def library(self, state: WorldState, box: int, first: Push, final: Push, turn: int) -> FloatArray | None:
        """A library manoeuvre from the end of ``first`` to the pre-push pose of ``final`` that is free here.

        Args:
            state: The world.
            box: The box.
            first: The first push.
            final: The final push, starting ``turn`` quarter turns from the end heading of ``first``.
            turn: 1, 2 or 3.
        """
        p = self.problem
        size = p.sizes[box]
        k = first.side % 2
        library = library_for(p.spec, (float(size[k]), float(size[1 - k])), first.offset,
                              final.offset + p.spec.prepush_gap, self.config.regrasp)  # fmt: skip
        others = np.array([j for j in range(p.n) if j != box], dtype=np.int64)
        obstacles = Obstacles.from_poses(state.poses[others], p.sizes[others])
        frame = np.array([first.box_end[0], first.box_end[1], first.robot_end[2]])
        return find_regrasp(library, frame, turn, obstacles, p.bounds, p.spec, self.config.regrasp.clearance)
