"""The prerelocation planner: options, exact checks, refinement and re-approach composed (DESIGN 5.5)."""

from __future__ import annotations

import numpy as np

from planner.prerelocation.candidates import Options, Prerelocation, same_place
from planner.prerelocation.config import PrerelocationConfig
from planner.prerelocation.legs import Legs
from planner.prerelocation.options import OptionGenerator
from planner.prerelocation.reapproach import Reapproacher
from planner.prerelocation.refinement import Refiner
from planner.prerelocation.verify import Verifier
from planner.pushing import PushChecker
from planner.transit_cache import TransitCache
from planner.world import Problem, WorldState

#: Straight slides checked exactly per batch when the seeded mode adds straight candidates.
STRAIGHT_CHECK = 16


class PrerelocationPlanner:
    """Finds prerelocations of boxes in world states (one planning call; caches through the checker)."""

    def __init__(
        self, problem: Problem, checker: PushChecker, transits: TransitCache, config: PrerelocationConfig
    ) -> None:
        """Bind the problem, the shared checks and transit cache, and the mode with its settings."""
        self.problem = problem
        self.config = config
        self.legs = Legs(problem, config.leg_test)
        self.refiner = Refiner(problem, config, checker.config.box_clearance)
        self.options = OptionGenerator(problem, checker.config, config, self.legs, self.refiner)
        self.verifier = Verifier(problem, checker, config.max_blockers)
        self.reapproacher = Reapproacher(problem, transits, config)
        self._options: dict[tuple[str, bytes, int], Options] = {}

    def find(self, state: WorldState, box: int, thorough: bool = False) -> tuple[Prerelocation, ...]:
        """The cheapest verified prerelocations of ``box`` in ``state``, cheapest first.

        Up to ``n_keep`` of the mode's own, and in the ``seeded`` mode up to ``straight_candidates`` straight
        slides besides.

        Args:
            state: The world.
            box: The box.
            thorough: Spend ``thorough_searches`` re-approach searches at the full transit budget instead of
                ``reapproach_searches`` at ``reapproach_expansions``, and in the ``optimized`` mode optimise from
                every final face (for a box that would otherwise have no candidate at all: a false dead end
                costs the search much more).
        """
        mode = self.config.mode
        if mode == "none":
            return ()
        if mode == "straight":
            return self._accept(state, box, self._options_of("straight", state, box), thorough)
        if mode == "optimized":
            kind = "uninformed-every-face" if thorough else "uninformed"
            return self._accept(state, box, self._options_of(kind, state, box), thorough)
        seeded = self._accept(state, box, self._options_of("seeded", state, box), thorough, refine=True)
        if not self.config.straight_candidates:
            return seeded
        # One candidate is wanted: check a few slides at a time (most of the cost is the exact check).
        straight = self._accept(state, box, self._options_of("straight", state, box), thorough, chunk=STRAIGHT_CHECK)
        extra = [pre for pre in straight if not any(same_place(pre, s) for s in seeded)]
        return tuple(sorted((*seeded, *extra[: self.config.straight_candidates]), key=lambda pre: pre.cost))

    def _options_of(self, kind: str, state: WorldState, box: int) -> Options:
        """The ranked options of one kind for ``box`` in ``state``, cached per box configuration.

        Kinds: ``straight``, ``seeded``, ``uninformed`` and ``uninformed-every-face`` (the thorough look of the
        ``optimized`` mode, :meth:`OptionGenerator.uninformed`). A thorough look (DESIGN 5.5) asks again for the
        same state, and only its re-approach searches differ; the options of the other modes are the same.
        """
        key = (kind, state.poses.tobytes(), box)
        found = self._options.get(key)
        if found is None:
            if kind == "straight":
                found = self.options.straight(state, box)
            elif kind == "seeded":
                found = self.options.seeded(state, box)
            else:
                found = self.options.uninformed(state, box, every_face=kind == "uninformed-every-face")
            self._options[key] = found
        return found

    def refresh(self, state: WorldState, box: int, pre: Prerelocation) -> Prerelocation | None:
        """A prerelocation found in another state, its re-approach checked again in ``state`` (or ``None``).

        See :meth:`planner.prerelocation.reapproach.Reapproacher.refresh`.
        """
        return self.reapproacher.refresh(state, box, pre)

    def _accept(
        self, state: WorldState, box: int, options: Options, thorough: bool, refine: bool = False, chunk: int = 0
    ) -> tuple[Prerelocation, ...]:
        """The first verified candidates, in cost order, that also have a re-approach.

        Options are verified ``chunk`` (default ``n_check``) at a time and, if ``refine``, the best of each batch
        refined. A batch whose verified rows all lack a re-approach gives way to the next batch, so a box is not
        written off while cheap but cramped candidates hide feasible ones further down the list.
        """
        cfg = self.config
        step = chunk or cfg.n_check
        for lo in range(0, len(options), step):
            part = options.take(slice(lo, lo + step))
            ok, blockers = self.verifier.check(state, box, part)
            if not ok.any():
                continue
            verified = part.take(ok)
            kept = [blockers[i] for i in np.flatnonzero(ok)]
            if refine and cfg.n_refine > 0:
                verified, kept = self._refined(state, box, verified, kept)
            pushes = self.verifier.pushes(state, box, verified)
            found = self.reapproacher.attach(state, box, pushes, verified.m, kept, thorough)
            if found:
                return found
        return ()

    def _refined(
        self, state: WorldState, box: int, opts: Options, blockers: list[tuple[int, ...]]
    ) -> tuple[Options, list[tuple[int, ...]]]:
        """Refine the best verified candidates locally; keep a refined point only if it verifies and is cheaper.

        Returns the candidates, cheapest first, with the boxes in the way of each one's final push.
        """
        rows = [(opts.z[i], opts.k[i], opts.m[i], opts.q[i], opts.cost[i], blockers[i]) for i in range(len(opts.z))]
        for i in range(min(self.config.n_refine, len(rows))):
            z, k, m, q, cost, _ = rows[i]
            zr, _ = self.refiner.refine(state, box, z, float(k), float(m), float(q))
            cand = Options(zr[None], np.array([k]), np.array([m]), np.array([q]), np.zeros(1))
            c, easy = self.legs.cost(state, box, cand.z, cand.k, cand.m, cand.q)
            if not (bool(easy[0]) and float(c[0]) < cost - 1e-9):
                continue
            ok, found = self.verifier.check(state, box, cand)
            if bool(ok[0]):
                rows.append((zr, k, m, q, float(c[0]), found[0]))
        rows.sort(key=lambda r: float(r[4]))
        refined = Options(*(np.array([r[c] for r in rows]) for c in range(5)))
        return refined, [r[5] for r in rows]
