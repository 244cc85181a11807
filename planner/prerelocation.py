"""Prerelocation: push a box to an intermediate pose first, so that the push to its goal becomes easy (DESIGN 5.5).

Decision variables ``z = (x, y, phi)``: the box's intermediate centre and the robot heading at the end of the
first push. The box turns with the robot, so its push headings at ``z`` are ``phi + m pi/2``: the final push
starts from one of them (``m = 0`` continues the first push without letting go; otherwise the robot re-approaches
another face). The cost is ``J(z) = L(first push) + L(final push)``, both Dubins pushing lengths at ``r_push``.

Modes (DESIGN 5.5, 5.8):

* ``straight`` (ReloPush): slide the box along its side directions in fixed steps; take the cheapest step after
  which the final push is a long-path (CSC) case and everything passes the checks.
* ``optimized`` (ReloPush-BO): local optimisation of ``J`` plus smooth penalties from the uninformed start, the
  box where it is.
* ``seeded`` (ReloPush-BOSS): the same optimisation started from seeds in the low-cost regions that the Dubins
  classification names: the goal-line seeds (the box lands on the line through the goal along a goal push
  heading, so the final push is straight) and the best points of a coarse vectorised grid over ``(x, y, phi)``
  whose two legs are both long-path CSC and collision-free.

Every accepted prerelocation passes the exact swept checks of both pushes and, when the robot must let go, a
transit re-approach from the end of the first push to the pre-push pose of the final push.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from scipy.optimize import minimize

from planner.motion.collision import Obstacles, footprints_free
from planner.motion.dubins import csc_path, is_long_path, long_path, shortest, shortest_length
from planner.motion.push_pose import HALF_PI, robot_behind
from planner.motion.regrasp import RegraspConfig, find_regrasp, library_for
from planner.pushing import Push, PushBatch, PushChecker, concat_pushes, make_pushes
from planner.transit_cache import TransitCache
from planner.world import Problem, WorldState
from relopush_env.errors import ConfigError
from relopush_env.geometry import BoolArray, FloatArray, Rect, wrap_angle

PrerelocationMode = Literal["none", "straight", "optimized", "seeded"]
#: Over (k, m, q): 1 where the final push starts on another face than the first (m != 0), so the robot regrasps.
_REGRASP = (np.arange(4)[None, :, None] != 0).astype(float)
PRERELOCATION_MODES: tuple[PrerelocationMode, ...] = ("none", "straight", "optimized", "seeded")
#: Straight slides checked exactly per batch when the seeded mode adds straight candidates.
STRAIGHT_CHECK = 16


@dataclass(frozen=True)
class PrerelocationConfig:
    """Search settings of prerelocations (metres, radians).

    Attributes:
        grid_step: Spacing of the coarse (x, y) grid of the seeded mode.
        grid_headings: Headings ``phi`` per grid point.
        margin: Least distance of grid box centres from the walls.
        goal_line_step: Spacing of goal-line seeds along each goal push line.
        goal_line_max: Farthest goal-line seed from the goal.
        straight_step: Step of the straight mode's slides.
        straight_max: Longest slide of the straight mode.
        n_check: Best candidates (by cost) checked exactly per round.
        n_refine: Best checked candidates refined by local optimisation (optimized and seeded modes).
        max_iter: Optimiser iterations per refinement.
        n_keep: Prerelocations returned per box (cheapest first).
        penalty: Weight of the smooth penalties (per metre of overlap or overshoot).
        loop_penalty: Added cost of a leg that is not long-path during optimisation, metres.
        reuse: Reuse a box's prerelocations in later states while their pushes stay free (see
            ``PTGraphBuilder.prerelocations_of``).
        reapproach: How the re-approach (regrasp) of a prerelocation is verified when it is found: ``library``
            (a precomputed manoeuvre in the box frame that is free here, :mod:`planner.motion.regrasp`; milliseconds),
            ``search`` (a transit search), or ``both`` (the library, then the search); ``none`` defers it to the
            moment the search realises the candidate.
        regrasp: The manoeuvre library's settings.
        reapproach_searches: Transit searches a ``search`` or ``both`` re-approach may spend per box (a failing
            search costs its whole expansion budget).
        reapproach_expansions: Expansion budget of each of those searches.
        thorough_searches: Re-approach searches (at the full transit budget) of a thorough look, when a box would
            otherwise have no candidate.
        approach_room: A final push that starts on another face (a regrasp) needs the robot to fit this far
            behind its contact pose, metres (0: no such filter).
        first_approach_room: The same for the first push, from the box's current pose (``WorldState.approachable``).
        max_blockers: Undelivered boxes the final push may hit (they are cleared first, DESIGN 5.6).
        uninformed_simplex: Size of the ``optimized`` mode's initial simplex, in multiples of a seed's (0.2 m,
            0.3 rad): from the box where it is, a small simplex never leaves the start's flat basin.
        uninformed_loop_penalty: ``loop_penalty`` of the ``optimized`` mode's objective (its legs start as loops;
            a penalty makes the start a local minimum it cannot leave).
        leg_test: When a leg counts as an easy push: ``long_path`` (the long-path test of DESIGN 5.1: the optimum
            is CSC and no loop is optimal) or ``csc`` (the shortest word is CSC with both arcs under a half turn,
            a weaker condition that also admits shorter legs).
        regrasp_penalty: Added to the cost of a prerelocation whose final push starts on another face (the
            robot lets go and re-approaches) when ranking them, metres; favours continuing the push.
        straight_candidates: In the ``seeded`` mode, also return up to this many of the cheapest ``straight``
            prerelocations (slides along a side, unrefined). The seeded ones are cheaper but often leave the box
            nearer the others; the straight ones are what ReloPush finds, so BOSS's candidates include them.
    """

    grid_step: float = 0.25
    grid_headings: int = 12
    margin: float = 0.2
    goal_line_step: float = 0.05
    goal_line_max: float = 3.0
    straight_step: float = 0.1
    straight_max: float = 2.5
    n_check: int = 64
    n_refine: int = 3
    max_iter: int = 150
    n_keep: int = 2
    penalty: float = 50.0
    loop_penalty: float = 5.0
    reuse: bool = False
    reapproach: Literal["library", "search", "both", "none"] = "both"
    regrasp: RegraspConfig = field(default_factory=RegraspConfig)
    reapproach_searches: int = 0
    reapproach_expansions: int = 600
    thorough_searches: int = 8
    approach_room: float = 0.4
    first_approach_room: float = 0.4
    max_blockers: int = 1
    uninformed_simplex: float = 5.0
    uninformed_loop_penalty: float = 0.0
    leg_test: Literal["long_path", "csc"] = "csc"
    regrasp_penalty: float = 0.0
    straight_candidates: int = 1

    def __post_init__(self) -> None:
        positive = ("grid_step", "goal_line_step", "goal_line_max", "straight_step", "straight_max", "penalty")
        for key in positive:
            if not getattr(self, key) > 0.0:
                raise ConfigError(f"prerelocation.{key} must be > 0, got {getattr(self, key)!r}")
        for key in ("grid_headings", "n_check", "n_keep", "max_iter"):
            if getattr(self, key) < 1:
                raise ConfigError(f"prerelocation.{key} must be >= 1, got {getattr(self, key)!r}")
        if self.straight_candidates < 0:
            raise ConfigError(f"prerelocation.straight_candidates must be >= 0, got {self.straight_candidates!r}")
        if self.reapproach not in ("library", "search", "both", "none"):
            raise ConfigError(
                f"prerelocation.reapproach must be library, search, both or none, got {self.reapproach!r}"
            )
        if self.n_refine < 0 or self.margin < 0.0 or self.loop_penalty < 0.0:
            raise ConfigError("prerelocation: n_refine, margin and loop_penalty must be >= 0")


@dataclass(frozen=True, eq=False)
class Prerelocation:
    """A box pushed to an intermediate pose and from there to its goal.

    Attributes:
        first: The push to the intermediate pose (role ``prerelocation``).
        final: The push from the intermediate pose to the goal (role ``delivery``).
        cost: Pushing length of both, metres.
        regrasp: Whether the robot lets go and re-approaches another face between the pushes.
        reapproach: The verified re-approach, rows ``[x, y, yaw, dir]`` from the end of the first push to the
            pre-push pose of the final one (``None``: no regrasp, or not verified yet).
        blockers: Boxes in the way of the final push (e.g. standing on the goal), to clear first.
    """

    first: Push
    final: Push
    cost: float
    regrasp: bool
    reapproach: FloatArray | None = None
    blockers: tuple[int, ...] = ()


@dataclass(frozen=True, eq=False)
class _Options:
    """Intermediate poses with their discrete choices, as arrays of ``Z`` rows."""

    z: FloatArray  # (Z, 3) box centre x, y and robot heading phi at the end of the first push
    k: FloatArray  # (Z,) first push side
    m: FloatArray  # (Z,) final push heading phi + m pi/2
    q: FloatArray  # (Z,) goal arrival heading goal_yaw + q pi/2
    cost: FloatArray  # (Z,) J


class PrerelocationPlanner:
    """Finds prerelocations of boxes in world states (one planning call; caches through the checker)."""

    def __init__(
        self,
        problem: Problem,
        checker: PushChecker,
        transits: TransitCache,
        mode: PrerelocationMode,
        config: PrerelocationConfig,
    ) -> None:
        """Bind the problem, the shared checks and transit cache, the mode and its settings."""
        if mode not in PRERELOCATION_MODES:
            raise ConfigError(f"prerelocation mode {mode!r}: expected one of {', '.join(PRERELOCATION_MODES)}")
        self.problem = problem
        self.checker = checker
        self.transits = transits
        self.mode = mode
        self.config = config
        self.n_calls = 0

    # ----------------------------------------------------------------------------------------------- public

    def find(self, state: WorldState, box: int, thorough: bool = False) -> tuple[Prerelocation, ...]:
        """The cheapest verified prerelocations of ``box`` in ``state``, cheapest first.

        Up to ``n_keep`` of the mode's own, and in the ``seeded`` mode up to ``straight_candidates`` straight
        slides besides.

        Args:
            state: The world.
            box: The box.
            thorough: Spend ``thorough_searches`` re-approach searches at the full transit budget instead of
                ``reapproach_searches`` at ``reapproach_expansions`` (for a box that would otherwise have no
                candidate at all: a false dead end costs the search much more).
        """
        if self.mode == "none":
            return ()
        self.n_calls += 1
        if self.mode == "straight":
            options = self._straight_options(state, box)
        elif self.mode == "optimized":
            options = self._optimized_options(state, box)
        else:
            seeded = self._accept(state, box, self._seeded_options(state, box), thorough)
            if not self.config.straight_candidates:
                return seeded
            # One candidate is wanted: check a few slides at a time (most of the cost is the exact check).
            straight = self._accept(state, box, self._straight_options(state, box), thorough, False, STRAIGHT_CHECK)
            extra = [pre for pre in straight if not any(_same(pre, s) for s in seeded)]
            return tuple(sorted((*seeded, *extra[: self.config.straight_candidates]), key=lambda pre: pre.cost))
        return self._accept(state, box, options, thorough)

    # ----------------------------------------------------------------------------------------------- costs

    def _offsets(self, box: int) -> tuple[float, float]:
        """Contact offsets of the box's even and odd faces."""
        off = self.problem.contact_offset(np.array([box, box]), np.array([0, 1]))
        return float(off[0]), float(off[1])

    def _leg_robot_poses(
        self, state: WorldState, box: int, z: FloatArray, k: FloatArray, m: FloatArray, q: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Start and end robot poses of both legs for option rows (all ``(Z, 3)``)."""
        p = self.problem
        start = state.poses[box]
        goal = p.goals[box]
        off = np.array(self._offsets(box))
        k = k.astype(np.int64)
        f = (k + m.astype(np.int64)) % 4  # face of the final push, relative to the box heading
        psi0 = wrap_angle(start[2] + k * HALF_PI)
        r0 = robot_behind(np.broadcast_to(start, z.shape), psi0, off[k % 2])
        r1 = robot_behind(z, z[:, 2], off[k % 2])
        h2 = wrap_angle(z[:, 2] + m * HALF_PI)
        r2 = robot_behind(z, h2, off[f % 2])
        h3 = wrap_angle(goal[2] + q * HALF_PI)
        r3 = robot_behind(np.broadcast_to(goal, z.shape), h3, off[f % 2])
        return r0, r1, r2, r3

    def _legs(self, a: FloatArray, b: FloatArray, r: float) -> tuple[FloatArray, BoolArray]:
        """Shortest lengths of pushes between robot poses and whether each is easy (no loop, by ``leg_test``)."""
        if self.config.leg_test == "long_path":
            return shortest_length(a, b, r), is_long_path(a, b, r)
        best = shortest(a, b, r)
        # A CSC word whose arcs stay below a half turn: the shortest path neither loops nor doubles back.
        half = math.pi * r
        easy = (best.words < 4) & (best.params[..., 0] <= half) & (best.params[..., 2] <= half)
        return best.lengths, np.asarray(easy)

    def _masked_legs(self, a: FloatArray, b: FloatArray, mask: BoolArray, r: float) -> FloatArray:
        """Lengths of the easy pushes between robot poses where ``mask`` holds, ``inf`` elsewhere.

        Only the masked pairs are solved (the footprint filters before it usually drop most of them).
        """
        out = np.full(mask.shape, np.inf)
        lengths, easy = self._legs(a[mask], b[mask], r)
        out[mask] = np.where(easy, lengths, np.inf)
        return out

    def _evaluate(
        self, state: WorldState, box: int, z: FloatArray, k: FloatArray, m: FloatArray, q: FloatArray
    ) -> tuple[FloatArray, BoolArray]:
        """Cost ``J`` of option rows and whether both legs are easy (see :meth:`_legs`)."""
        r = self.problem.spec.r_push
        r0, r1, r2, r3 = self._leg_robot_poses(state, box, z, k, m, q)
        l1, easy1 = self._legs(r0, r1, r)
        l2, easy2 = self._legs(r2, r3, r)
        return l1 + l2, easy1 & easy2

    def _grid_options(self, state: WorldState, box: int, z: FloatArray, allowed_k: BoolArray | None = None) -> _Options:
        """The cheapest valid choice (k, m, q) at each intermediate pose, sorted by cost.

        Vectorised in factored form: the first leg depends on (z, k), the final leg on (z, m, q) and the parity of
        the final face; placements on z and the same indices. Rows without a long-path (CSC) pair of legs, or
        with a footprint outside the workspace or on another box at ``z``, are dropped.

        Args:
            state: The world.
            box: The box to prerelocate.
            z: ``(Z, 3)`` intermediate poses (box centre, robot heading at the end of the first push).
            allowed_k: ``(Z, 4)`` first-push sides allowed per row (default: all).
        """
        p = self.problem
        r = p.spec.r_push
        empty = _Options(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
        start, goal = state.poses[box], p.goals[box]
        off = np.array(self._offsets(box))
        square = math.isclose(float(p.symmetry[box]), HALF_PI)
        parities = (0,) if square and off[0] == off[1] else (0, 1)
        others = np.array([j for j in range(p.n) if j != box], dtype=np.int64)
        obstacles = Obstacles.from_poses(state.poses[others], p.sizes[others])
        cfg = self.checker.config
        body = p.spec.footprint
        size = p.sizes[box]
        kk = np.arange(4)
        allowed = np.ones((len(z), 4), dtype=bool) if allowed_k is None else np.asarray(allowed_k, dtype=bool)
        # The first push starts where the box stands: only from sides the robot can approach.
        allowed = allowed & state.approachable(p, box, self.config.first_approach_room, cfg.robot_clearance)[None, :]
        # Cheapest filters first: the box at z (its heading phi - k pi/2 matters only modulo its symmetry).
        box_ok = np.zeros((len(z), 4), dtype=bool)
        for par in parities:
            yaw = z[:, 2] - par * HALF_PI
            free = footprints_free(np.column_stack([z[:, :2], yaw]), Rect(size[0], size[1]), obstacles, p.bounds,
                                   cfg.box_clearance)  # fmt: skip
            box_ok[:, kk % len(parities) == par] = free[:, None]
        allowed &= box_ok
        keep = allowed.any(axis=1)
        z, allowed = z[keep], allowed[keep]
        if not len(z):
            return empty
        # Robot at the final push's start, heading phi + m pi/2, per face parity; m = 0 is the first push's end.
        h2 = z[:, None, 2] + kk[None, :] * HALF_PI
        r2 = {pf: robot_behind(z[:, None, :], h2, off[pf]) for pf in parities}
        free2 = {
            pf: footprints_free(r2[pf].reshape(-1, 3), body, obstacles, p.bounds, cfg.robot_clearance).reshape(-1, 4)
            for pf in parities
        }
        room = self.config.approach_room
        if room > 0.0:
            # Reaching a pre-push pose on another face ends with a nearly straight run in: the robot must fit
            # behind that pose (backed off along its heading); in a pocket the manoeuvre is (nearly) infeasible.
            for pf in parities:
                todo = free2[pf][:, 1:]
                back = r2[pf][:, 1:][todo]
                back[:, 0] -= (room - self.problem.spec.prepush_gap) * np.cos(back[:, 2])
                back[:, 1] -= (room - self.problem.spec.prepush_gap) * np.sin(back[:, 2])
                todo[todo] = footprints_free(back, body, obstacles, p.bounds, cfg.robot_clearance)
                free2[pf][:, 1:] = todo
        # First leg: (Z, 4 k).
        r0 = robot_behind(np.broadcast_to(start, (4, 3)), start[2] + kk * HALF_PI, off[kk % 2])
        r1 = np.stack([r2[(k % 2) % len(parities)][:, 0] for k in range(4)], axis=1)
        ok1 = allowed & np.stack([free2[(k % 2) % len(parities)][:, 0] for k in range(4)], axis=1)
        r0b = np.broadcast_to(r0[None], r1.shape)
        j1 = self._masked_legs(r0b, r1, ok1, r)
        keep = np.isfinite(j1).any(axis=1)
        z, j1 = z[keep], j1[keep]
        Z = len(z)
        if not Z:
            return empty
        # Final leg: (Z, 4 m, 4 q) per face parity.
        j2 = {}
        for pf in parities:
            a = np.broadcast_to(r2[pf][keep][:, :, None, :], (Z, 4, 4, 3))
            r3 = robot_behind(np.broadcast_to(goal, (4, 3)), goal[2] + kk * HALF_PI, off[pf])  # (4 q, 3)
            b = np.broadcast_to(r3[None, None], (Z, 4, 4, 3))
            j2[pf] = self._masked_legs(a, b, np.broadcast_to(free2[pf][keep][:, :, None], (Z, 4, 4)), r)
        # Total over (k, m, q): (Z, 4, 4, 4).
        total = np.full((Z, 4, 4, 4), np.inf)
        for k in range(4):
            for m in range(4):
                pf = (k + m) % 2 if len(parities) == 2 else 0
                leg2 = j2[pf][:, m, :]
                if not square:
                    leg2 = np.where(((np.arange(4) - (k + m)) % 2 == 0)[None, :], leg2, np.inf)
                total[:, k, m, :] = j1[:, k, None] + leg2
        flat = total.reshape(Z, -1)
        # Ranked with the regrasp penalty (m != 0), reported without it (the pushing length).
        rank = flat + self.config.regrasp_penalty * np.broadcast_to(_REGRASP, (4, 4, 4)).reshape(1, -1)
        best = np.argmin(rank, axis=1)
        cost = flat[np.arange(Z), best]
        keep = np.isfinite(cost)
        k_best, m_best, q_best = np.unravel_index(best, (4, 4, 4))
        order = np.argsort(np.where(keep, rank[np.arange(Z), best], np.inf), kind="stable")[: int(keep.sum())]
        return _Options(
            z[order], k_best[order].astype(float), m_best[order].astype(float), q_best[order].astype(float), cost[order]
        )

    # ----------------------------------------------------------------------------------------------- modes

    def _straight_options(self, state: WorldState, box: int) -> _Options:
        cfg = self.config
        pose = state.poses[box]
        d = np.arange(cfg.straight_step, cfg.straight_max + 1e-9, cfg.straight_step)
        k = np.repeat(np.arange(4), len(d))
        dist = np.tile(d, 4)
        psi = wrap_angle(pose[2] + k * HALF_PI)
        z = np.column_stack([pose[0] + dist * np.cos(psi), pose[1] + dist * np.sin(psi), psi])
        allowed = np.arange(4)[None, :] == k[:, None]
        return self._grid_options(state, box, z, allowed)

    def _grid_points(self) -> FloatArray:
        cfg = self.config
        b = self.problem.bounds
        xs = np.arange(b.x_min + cfg.margin, b.x_max - cfg.margin + 1e-9, cfg.grid_step)
        ys = np.arange(b.y_min + cfg.margin, b.y_max - cfg.margin + 1e-9, cfg.grid_step)
        phis = wrap_angle(np.arange(cfg.grid_headings) * (2.0 * math.pi / cfg.grid_headings))
        X, Y, PHI = np.meshgrid(xs, ys, phis, indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel(), PHI.ravel()])

    def _goal_line_seeds(self, box: int) -> FloatArray:
        """Goal-line seeds: intermediate poses on the lines through the goal along its push headings ``h_q``.

        The final push from such a pose is straight when it starts heading ``h_q``, i.e. for
        ``phi = h_q - m pi/2``.
        """
        cfg = self.config
        goal = self.problem.goals[box]
        t = np.arange(cfg.goal_line_step, cfg.goal_line_max + 1e-9, cfg.goal_line_step)
        q, m, tt = np.meshgrid(np.arange(4.0), np.arange(4.0), t, indexing="ij")
        q, m, tt = q.ravel(), m.ravel(), tt.ravel()
        h = goal[2] + q * HALF_PI
        return np.column_stack([goal[0] - tt * np.cos(h), goal[1] - tt * np.sin(h), wrap_angle(h - m * HALF_PI)])

    def _seeded_options(self, state: WorldState, box: int) -> _Options:
        z = np.concatenate([self._goal_line_seeds(box), self._grid_points()])
        return self._grid_options(state, box, z)

    def _optimized_options(self, state: WorldState, box: int) -> _Options:
        """Uninformed start (ReloPush-BO): from the box where it is, for each first side, optimise ``J``."""
        pose = state.poses[box]
        zs = []
        for k in range(4):
            z0 = np.array([pose[0], pose[1], float(wrap_angle(pose[2] + k * HALF_PI))])
            # The final-push choice is the one that is cheapest where the box stands.
            m, q = min(
                ((float(m), float(q)) for m in range(4) for q in range(4)),
                key=lambda mq: self._penalised_cost(state, box, z0, float(k), mq[0], mq[1]),
            )
            cfg = self.config
            zs.append(
                self._refine(state, box, z0, float(k), m, q, cfg.uninformed_simplex, cfg.uninformed_loop_penalty)[0]
            )
        allowed = np.eye(4, dtype=bool)
        return self._grid_options(state, box, np.array(zs), allowed)

    # ----------------------------------------------------------------------------------------------- refinement

    def _penalised_cost(self, state: WorldState, box: int, z: FloatArray, k: float, m: float, q: float) -> float:
        """Cost ``J`` with smooth penalties at one point (see :class:`_Objective`)."""
        return _Objective.build(self, state, box, int(k), int(m), int(q))(z)

    def _refine(
        self,
        state: WorldState,
        box: int,
        z0: FloatArray,
        k: float,
        m: float,
        q: float,
        scale: float = 1.0,
        loop_penalty: float | None = None,
    ) -> tuple[FloatArray, float]:
        """Nelder-Mead from ``z0`` with the discrete choices fixed; returns the best point and its penalised cost.

        The initial simplex spans 0.2 m and 0.3 rad times ``scale`` (a seed is near a good point already; the
        uninformed start of the ``optimized`` mode is not).
        """
        simplex = np.vstack([z0, z0 + np.diag(scale * np.array([0.2, 0.2, 0.3]))])
        objective = _Objective.build(self, state, box, int(k), int(m), int(q))
        if loop_penalty is not None:
            objective = replace(objective, loop_penalty=loop_penalty)
        res = minimize(
            objective,
            z0,
            method="Nelder-Mead",
            options={"maxiter": self.config.max_iter, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4},
        )
        z = np.array(res.x, dtype=float)
        z[2] = float(wrap_angle(z[2]))
        return z, float(res.fun)

    # ----------------------------------------------------------------------------------------------- acceptance

    def _pushes(self, state: WorldState, box: int, opts: _Options) -> tuple[PushBatch, PushBatch]:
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

    def _verified(self, state: WorldState, box: int, opts: _Options) -> tuple[BoolArray, list[tuple[int, ...]]]:
        """Exact swept checks of both legs of option rows.

        The first leg must be free. The final leg may hit up to ``max_blockers`` undelivered boxes (typically a
        box standing on the goal), which the search then clears first (DESIGN 5.6).

        Returns:
            Which rows pass, and per row the boxes its final leg needs cleared.
        """
        first, final = self._pushes(state, box, opts)
        both = concat_pushes([first, final])
        ignore = np.zeros((len(both), self.problem.n), dtype=bool)
        ignore[:, box] = True
        res = self.checker.check(both, state.poses, ignore)
        n = len(opts.z)
        movable = ~np.array(state.delivered)
        hits = res.hits[n:]
        blockable = ~res.wall[n:] & (hits.sum(axis=1) <= self.config.max_blockers) & ~(hits & ~movable).any(axis=1)
        ok = res.free()[:n] & blockable
        blockers = [tuple(int(j) for j in np.flatnonzero(hits[i])) for i in range(n)]
        return np.asarray(ok), blockers

    def _accept(
        self, state: WorldState, box: int, options: _Options, thorough: bool, refine: bool = True, chunk: int = 0
    ) -> tuple[Prerelocation, ...]:
        """The first verified candidates, in cost order, that also have a re-approach.

        Options are verified ``chunk`` (default ``n_check``) at a time and refined if ``refine``. A batch whose
        verified rows all lack a re-approach gives way to the next batch, so a box is not written off while
        cheap but cramped candidates hide feasible ones further down the list.
        """
        cfg = self.config
        step = chunk or cfg.n_check
        for lo in range(0, len(options.z), step):
            sl = slice(lo, lo + step)
            part = _Options(options.z[sl], options.k[sl], options.m[sl], options.q[sl], options.cost[sl])
            ok, blockers = self._verified(state, box, part)
            if not ok.any():
                continue
            verified = _Options(part.z[ok], part.k[ok], part.m[ok], part.q[ok], part.cost[ok])
            kept = [blockers[i] for i in np.flatnonzero(ok)]
            if refine and self.mode == "seeded" and cfg.n_refine > 0:
                verified, kept = self._refined(state, box, verified, kept)
            found = self._with_reapproach(state, box, verified, kept, thorough)
            if found:
                return found
        return ()

    def _refined(
        self, state: WorldState, box: int, opts: _Options, blockers: list[tuple[int, ...]]
    ) -> tuple[_Options, list[tuple[int, ...]]]:
        """Refine the best verified candidates locally; keep a refined point only if it verifies and is cheaper.

        Returns the candidates, cheapest first, with the boxes in the way of each one's final push.
        """
        rows = [(opts.z[i], opts.k[i], opts.m[i], opts.q[i], opts.cost[i], blockers[i]) for i in range(len(opts.z))]
        for i in range(min(self.config.n_refine, len(rows))):
            z, k, m, q, cost, _ = rows[i]
            zr, _ = self._refine(state, box, z, float(k), float(m), float(q))
            cand = _Options(zr[None], np.array([k]), np.array([m]), np.array([q]), np.zeros(1))
            c, long = self._evaluate(state, box, cand.z, cand.k, cand.m, cand.q)
            if not (bool(long[0]) and float(c[0]) < cost - 1e-9):
                continue
            ok, found = self._verified(state, box, cand)
            if bool(ok[0]):
                rows.append((zr, k, m, q, float(c[0]), found[0]))
        rows.sort(key=lambda r: float(r[4]))
        refined = _Options(*(np.array([r[c] for r in rows]) for c in range(5)))
        return refined, [r[5] for r in rows]

    def _with_reapproach(
        self, state: WorldState, box: int, opts: _Options, blockers: list[tuple[int, ...]], thorough: bool
    ) -> tuple[Prerelocation, ...]:
        first, final = self._pushes(state, box, opts)
        out: list[Prerelocation] = []
        cfg = self.config
        mode = cfg.reapproach
        max_searches = cfg.thorough_searches if thorough else cfg.reapproach_searches
        budget = None if thorough else cfg.reapproach_expansions
        searches = 0
        for i in range(len(opts.z)):
            a, b = first.push(i), final.push(i)
            m = int(opts.m[i]) % 4
            path: FloatArray | None = None
            if m and mode in ("library", "both"):
                path = self._library_reapproach(state, box, a, b, m)
            if m and path is None and mode in ("search", "both") and searches < max_searches:
                searches += 1
                after = state.moved(box, a.box_end, a.robot_end)
                found = self.transits.plan(after, a.robot_end, self._prepush(b), budget)
                path = found.path
            if m and path is None and mode != "none":
                continue
            out.append(Prerelocation(a, b, a.length + b.length, m != 0, path, blockers[i]))
            if len(out) >= self.config.n_keep:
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
        m = int(np.round(wrap_angle(pre.final.robot_start[2] - pre.first.robot_end[2]) / HALF_PI)) % 4
        path = self._library_reapproach(state, box, pre.first, pre.final, m)
        return None if path is None else replace(pre, reapproach=path)

    def _prepush(self, push: Push) -> FloatArray:
        return robot_behind(push.box_start, push.robot_start[2], push.offset + self.problem.spec.prepush_gap)

    def _library_reapproach(self, state: WorldState, box: int, first: Push, final: Push, m: int) -> FloatArray | None:
        """A library manoeuvre from the end of ``first`` to the pre-push pose of ``final`` that is free here."""
        p = self.problem
        size = p.sizes[box]
        k = first.side % 2
        library = library_for(p.spec, (float(size[k]), float(size[1 - k])), first.offset,
                              final.offset + p.spec.prepush_gap, self.config.regrasp)  # fmt: skip
        others = np.array([j for j in range(p.n) if j != box], dtype=np.int64)
        obstacles = Obstacles.from_poses(state.poses[others], p.sizes[others])
        frame = np.array([first.box_end[0], first.box_end[1], first.robot_end[2]])
        return find_regrasp(library, frame, m, obstacles, p.bounds, p.spec, self.config.regrasp.clearance)


@dataclass(frozen=True)
class _Objective:
    """The prerelocation cost ``J(z)`` with smooth penalties, in plain Python for the local optimiser.

    ``J = L1 + L2`` (best CSC words of both legs, :func:`planner.motion.dubins.csc_path`) plus ``loop_penalty`` per leg
    that loops (by the leg test), plus ``penalty`` times the overlaps of circles covering the box at ``z`` and the robot
    at both ends of ``z`` (body: three circles of its half width along its axis) with the walls and with the
    other boxes' circumcircles. The circles only steer the optimiser; the exact swept checks decide afterwards.
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    off1: float
    off2: float
    turn2: float
    radius: float
    box_radius: float
    body_offsets: tuple[float, ...]
    body_radius: float
    bounds: tuple[float, float, float, float]
    obstacles: tuple[tuple[float, float, float], ...]
    clearance: float
    loop_penalty: float
    penalty: float
    long_path_legs: bool
    half_turn: float

    @classmethod
    def build(cls, planner: PrerelocationPlanner, state: WorldState, box: int, k: int, m: int, q: int) -> _Objective:
        """The objective of one box in one state, with the discrete choices (first side, final side, arrival)."""
        p = planner.problem
        off = planner._offsets(box)
        f = (k + m) % 4
        s = state.poses[box]
        g = p.goals[box]
        h0 = float(s[2] + k * HALF_PI)
        h3 = float(g[2] + q * HALF_PI)
        o1, o2 = off[k % 2], off[f % 2]
        start = (float(s[0]) - o1 * math.cos(h0), float(s[1]) - o1 * math.sin(h0), h0)
        goal = (float(g[0]) - o2 * math.cos(h3), float(g[1]) - o2 * math.sin(h3), h3)
        spec = p.spec
        hw = 0.5 * spec.width
        lo, hi = -spec.rear_overhang + hw, spec.front_overhang - hw
        others = [j for j in range(p.n) if j != box]
        obstacles = tuple(
            (float(state.poses[j, 0]), float(state.poses[j, 1]), 0.5 * float(np.hypot(*p.sizes[j]))) for j in others
        )
        return cls(
            start,
            goal,
            o1,
            o2,
            m * HALF_PI,
            spec.r_push,
            0.5 * float(np.hypot(*p.sizes[box])),
            (lo, 0.5 * (lo + hi), hi),
            hw,
            (p.bounds.x_min, p.bounds.y_min, p.bounds.x_max, p.bounds.y_max),
            obstacles,
            planner.checker.config.box_clearance,
            planner.config.loop_penalty,
            planner.config.penalty,
            planner.config.leg_test == "long_path",
            math.pi * spec.r_push,
        )

    def __call__(self, z: FloatArray) -> float:
        """``J(z)`` with penalties, metres."""
        x, y, phi = float(z[0]), float(z[1]), float(z[2])
        c1, s1 = math.cos(phi), math.sin(phi)
        r1 = (x - self.off1 * c1, y - self.off1 * s1, phi)
        h2 = phi + self.turn2
        c2, s2 = math.cos(h2), math.sin(h2)
        r2 = (x - self.off2 * c2, y - self.off2 * s2, h2)
        cost = 0.0
        for a, b in ((self.start, r1), (r2, self.goal)):
            length, t, q = csc_path(a, b, self.radius)
            cost += length
            # A loop, by the configured leg test (see PrerelocationPlanner._legs).
            easy = long_path(a, b, self.radius) if self.long_path_legs else max(t, q) <= self.half_turn
            if not easy:
                cost += self.loop_penalty
        circles = [(x, y, self.box_radius)]
        for rx, ry, c, s_ in ((r1[0], r1[1], c1, s1), (r2[0], r2[1], c2, s2)):
            circles.extend((rx + o * c, ry + o * s_, self.body_radius) for o in self.body_offsets)
        x_min, y_min, x_max, y_max = self.bounds
        over = 0.0
        for cx, cy, r in circles:
            over += max(0.0, x_min + r - cx) + max(0.0, cx + r - x_max) + max(0.0, y_min + r - cy)
            over += max(0.0, cy + r - y_max)
            for ox, oy, orad in self.obstacles:
                reach = r + orad + self.clearance
                dx, dy = cx - ox, cy - oy
                # Outside the reach box the term is zero: skip the square root (the sum is unchanged).
                if -reach < dx < reach and -reach < dy < reach:
                    over += max(0.0, reach - math.hypot(dx, dy))
        return cost + self.penalty * over


def _same(a: Prerelocation, b: Prerelocation) -> bool:
    """Whether two prerelocations put the box at the same intermediate pose (1 mm, 1 mrad) on the same side."""
    d = np.asarray(a.first.box_end) - np.asarray(b.first.box_end)
    return a.first.side == b.first.side and a.final.side == b.final.side and bool(np.abs(d).max() <= 1e-3)
