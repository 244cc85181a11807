"""Exact verification of prerelocation options: both pushes built and swept-checked (DESIGN 5.5, 5.2).

The cost ranking of :mod:`.options` only looks at footprints at the intermediate pose. Here both legs become real
pushes (:func:`planner.pushing.make_pushes`) and pass the exact swept checks of the shared
:class:`~planner.pushing.PushChecker`: the first leg must be free; the final leg may hit up to ``max_blockers``
undelivered boxes (typically one standing on the goal), which the search then clears first (DESIGN 5.6).

Both legs must also move the box (:data:`MIN_PUSH_LENGTH`). An intermediate pose on the goal (a grid point can
be one) makes the final push empty: the first push alone is then the delivery, the direct push the PT-graph
holds already (DESIGN 5.4, the same Dubins path under the same checks), so the option is no prerelocation; the
same holds for an intermediate pose where the box stands (an empty first push, the optimiser's uninformed
start). Kept, either would take the place of a real prerelocation among the candidates and become a push step
of a single sample.
"""

from __future__ import annotations

import numpy as np

from planner.prerelocation.candidates import Options
from planner.pushing import PushBatch, PushChecker, concat_pushes, make_pushes
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, BoolArray, wrap_angle

#: Shortest push that moves the box, metres: a shorter leg is empty (its path would be a single sample).
MIN_PUSH_LENGTH = 1e-6


class Verifier:
    """Builds and checks both pushes of option rows (one planning problem, sharing the push checks)."""

    def __init__(self, problem: Problem, checker: PushChecker, max_blockers: int) -> None:
        """Bind the problem, the cached swept checks and the blockers a final push may hit."""
        self.problem = problem
        self.checker = checker
        self.max_blockers = max_blockers

    def pushes(self, state: WorldState, box: int, opts: Options) -> tuple[PushBatch, PushBatch]:
        """The first and the final push of each option row."""
        p = self.problem
        n = len(opts.z)
        k = opts.k.astype(np.int64)
        f = (k + opts.m.astype(np.int64)) % 4
        start = np.broadcast_to(state.poses[box], (n, 3))
        first = make_pushes(p, np.full(n, box), k, start, opts.z, opts.z[:, 2])
        inter = first.box_end
        h3 = wrap_angle(p.goals[box, 2] + opts.q * HALF_PI)
        # The final push starts on face f of the box at its intermediate heading (box yaw = phi - k pi/2).
        final = make_pushes(p, np.full(n, box), f, inter, np.broadcast_to(p.goals[box], (n, 3)), h3)
        return first, final

    def check(self, state: WorldState, box: int, opts: Options) -> tuple[BoolArray, list[tuple[int, ...]]]:
        """Exact swept checks of both legs of option rows, and that both move the box.

        Returns:
            Which rows pass, and per row the boxes its final leg needs cleared.
        """
        first, final = self.pushes(state, box, opts)
        both = concat_pushes([first, final])
        ignore = np.zeros((len(both), self.problem.n), dtype=bool)
        ignore[:, box] = True
        res = self.checker.check(both, state.poses, ignore)
        n = len(opts.z)
        movable = ~np.array(state.delivered)
        hits = res.hits[n:]
        blockable = ~res.wall[n:] & (hits.sum(axis=1) <= self.max_blockers) & ~(hits & ~movable).any(axis=1)
        moves = (first.lengths >= MIN_PUSH_LENGTH) & (final.lengths >= MIN_PUSH_LENGTH)
        ok = res.free()[:n] & blockable & moves
        blockers = [tuple(int(j) for j in np.flatnonzero(hits[i])) for i in range(n)]
        return np.asarray(ok), blockers
