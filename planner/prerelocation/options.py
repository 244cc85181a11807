"""Where a box may be prerelocated to: the intermediate poses of each mode, ranked by the cost ``J`` (DESIGN 5.5).

Each mode proposes intermediate poses ``z = (x, y, phi)``:

* ``straight``: slides along each side of the box in fixed steps (ReloPush);
* ``seeded``: the goal-line seeds (the box lands on the line through the goal along a goal push heading, so the
  final push can be straight) and a coarse grid over ``(x, y, phi)`` (ReloPush-BOSS);
* ``optimized``: for each first side and goal arrival, the local optimum of ``J`` (with the uninformed
  objective's penalties) from the uninformed start, the box where it stands (ReloPush-BO).

:meth:`OptionGenerator.best_choices` then keeps, per pose, the cheapest choice ``(k, m, q)`` whose two legs are
easy and whose footprints at ``z`` are free, and sorts the rows by cost: the order the exact checks go through
them.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from planner.motion.collision import CollisionConfig, Obstacles, footprints_free
from planner.motion.dubins import IntArray
from planner.motion.push_pose import robot_behind
from planner.prerelocation.candidates import Options
from planner.prerelocation.config import PrerelocationConfig
from planner.prerelocation.legs import Legs, face_offsets
from planner.prerelocation.refinement import Refiner
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, BoolArray, FloatArray, Rect, wrap_angle

#: Uninformed optima (:meth:`OptionGenerator.uninformed_points`) by everything they depend on: the box's pose,
#: goal and size, the robot, the workspace, the settings and the choices ``(k, m, q)``. A pure function's results,
#: so sharing them between planning calls changes no plan; the least recently used are dropped beyond
#: :data:`OPTIMA_KEPT`.
_OPTIMA: OrderedDict[tuple[object, ...], FloatArray] = OrderedDict()
OPTIMA_KEPT = 65536


def _remember(key: tuple[object, ...], z: FloatArray) -> None:
    z = np.array(z, dtype=float)
    z.flags.writeable = False
    _OPTIMA[key] = z
    while len(_OPTIMA) > OPTIMA_KEPT:
        _OPTIMA.popitem(last=False)


#: The coarse grid reaches this far beyond the box's start and its goal, metres (as the transit planner's region,
#: docs/design.md section 5.3): a published room (at most 6 m) is covered whole, a large room only near the box.
GRID_REACH_M = 6.0
#: Most points of one box's coarse grid (positions times headings); a larger window is sampled coarser.
MAX_GRID_POINTS = 60_000

#: Over (k, m, q): 1 where the final push starts on another face than the first (m != 0), so the robot regrasps.
_REGRASP = (np.arange(4)[None, :, None] != 0).astype(float)


class OptionGenerator:
    """Proposes and ranks the intermediate poses of a box in a world state (one planning problem)."""

    def __init__(
        self,
        problem: Problem,
        collision: CollisionConfig,
        config: PrerelocationConfig,
        legs: Legs,
        refiner: Refiner,
    ) -> None:
        """Bind the problem, the clearances of the swept checks, the settings, the legs and the optimiser."""
        self.problem = problem
        self.collision = collision
        self.config = config
        self.legs = legs
        self.refiner = refiner
        self._uninformed: dict[tuple[bytes, int, bool], tuple[FloatArray, IntArray]] = {}

    # ----------------------------------------------------------------------------------------------- modes

    def straight(self, state: WorldState, box: int) -> Options:
        """Slides along each side of the box, ``straight_step`` to ``straight_max`` (the ``straight`` mode)."""
        cfg = self.config
        pose = state.poses[box]
        d = np.arange(cfg.straight_step, cfg.straight_max + 1e-9, cfg.straight_step)
        k = np.repeat(np.arange(4), len(d))
        dist = np.tile(d, 4)
        psi = wrap_angle(pose[2] + k * HALF_PI)
        z = np.column_stack([pose[0] + dist * np.cos(psi), pose[1] + dist * np.sin(psi), psi])
        allowed = np.arange(4)[None, :] == k[:, None]
        return self.best_choices(state, box, z, allowed)

    def seeded(self, state: WorldState, box: int) -> Options:
        """The goal-line seeds and the coarse grid (the ``seeded`` mode)."""
        z = np.concatenate([self.goal_line_seeds(box), self.grid_points(state.poses[box], self.problem.goals[box])])
        return self.best_choices(state, box, z)

    def uninformed(self, state: WorldState, box: int, every_face: bool = False) -> Options:
        """The ``optimized`` mode (ReloPush-BO): local optimisation of ``J`` from the box where it stands.

        The optimised points (:meth:`uninformed_points`) ranked in this state like any others
        (:meth:`best_choices`, each point with its first side, kept only where the robot can approach it).
        """
        z, k = self.uninformed_points(state, box, every_face)
        if not len(z):
            return Options.empty()
        allowed = np.arange(4)[None, :] == k[:, None]
        return self.best_choices(state, box, z, allowed)

    def uninformed_points(self, state: WorldState, box: int, every_face: bool = False) -> tuple[FloatArray, IntArray]:
        """The uninformed optima of a box where it stands in ``state``, and the first side of each.

        One optimisation per first side ``k`` and goal arrival ``q``, each from ``z0`` = the box's pose with the
        robot heading of side ``k``, on the uninformed objective (:mod:`.refinement`); the final face ``m`` is
        the one cheapest at ``z0``, or (``every_face``, a thorough look) each of them in turn, as the reference
        optimises once per first side for every direct edge that failed. Like the reference's, the uninformed
        objective sees the walls but not the other boxes, so its optima depend on the box's pose alone (and the
        fixed data): each is found once per process (:data:`_OPTIMA`; the search's one-box contexts ask for the
        same boxes again), and the exact checks decide in each state.
        """
        pose = state.poses[box]
        key = (pose.tobytes(), box, every_face)
        known = self._uninformed.get(key)
        if known is not None:
            return known
        p = self.problem
        square = math.isclose(float(p.symmetry[box]), HALF_PI)
        # Everything an optimum depends on besides the choices (the objective has no other boxes).
        inputs = (pose.tobytes(), p.goals[box].tobytes(), p.sizes[box].tobytes(), p.spec, p.bounds, self.config)
        zs, ks = [], []
        for k in range(4):
            z0 = np.array([pose[0], pose[1], float(wrap_angle(pose[2] + k * HALF_PI))])
            for q in range(4):
                # A rectangle arrives at its goal heading only from faces of the right parity.
                faces = [m for m in range(4) if square or (q - (k + m)) % 2 == 0]
                if not every_face:
                    cost = [self.refiner.penalised_cost(state, box, z0, k, f, q, uninformed=True) for f in faces]
                    faces = [faces[int(np.argmin(cost))]]
                for m in faces:
                    choice = (*inputs, k, m, q)
                    z = _OPTIMA.get(choice)
                    if z is None:
                        z, _ = self.refiner.refine(state, box, z0, float(k), float(m), float(q), uninformed=True)
                        _remember(choice, z)
                    else:
                        _OPTIMA.move_to_end(choice)
                    zs.append(z)
                    ks.append(k)
        found = (np.array(zs).reshape(-1, 3), np.array(ks, dtype=np.int64))
        self._uninformed[key] = found
        return found

    def grid_points(self, start: FloatArray, goal: FloatArray) -> FloatArray:
        """The coarse grid over ``(x, y, phi)`` of a box at ``start`` with goal ``goal``.

        Points ``grid_step`` apart from ``margin`` inside the walls, ``grid_headings`` headings, within
        :data:`GRID_REACH_M` of the rectangle spanned by the start and the goal, so that memory and time follow the
        box's neighbourhood and not the room; a window of more than :data:`MAX_GRID_POINTS` points keeps every
        ``s``-th row and column. The points are those of the whole room's grid (same values), so a room the window
        covers plans exactly as without it.
        """
        cfg = self.config
        b = self.problem.bounds
        xs = np.arange(b.x_min + cfg.margin, b.x_max - cfg.margin + 1e-9, cfg.grid_step)
        ys = np.arange(b.y_min + cfg.margin, b.y_max - cfg.margin + 1e-9, cfg.grid_step)
        lo = np.minimum(start[:2], goal[:2]) - GRID_REACH_M
        hi = np.maximum(start[:2], goal[:2]) + GRID_REACH_M
        xs = xs[(xs >= lo[0]) & (xs <= hi[0])]
        ys = ys[(ys >= lo[1]) & (ys <= hi[1])]
        stride = max(1, math.floor(math.sqrt(len(xs) * len(ys) * cfg.grid_headings / MAX_GRID_POINTS)))
        while -(-len(xs) // stride) * -(-len(ys) // stride) * cfg.grid_headings > MAX_GRID_POINTS:
            stride += 1
        xs, ys = xs[::stride], ys[::stride]
        phis = wrap_angle(np.arange(cfg.grid_headings) * (2.0 * math.pi / cfg.grid_headings))
        X, Y, PHI = np.meshgrid(xs, ys, phis, indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel(), PHI.ravel()])

    def goal_line_seeds(self, box: int) -> FloatArray:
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

    # ----------------------------------------------------------------------------------------------- ranking

    def best_choices(self, state: WorldState, box: int, z: FloatArray, allowed_k: BoolArray | None = None) -> Options:
        """The cheapest valid choice (k, m, q) at each intermediate pose, sorted by cost.

        Vectorised in factored form: the first leg depends on (z, k), the final leg on (z, m, q) and the parity of
        the final face; placements on z and the same indices. Rows without an easy pair of legs, or with a
        footprint outside the workspace or on another box at ``z``, are dropped.

        Args:
            state: The world.
            box: The box to prerelocate.
            z: ``(Z, 3)`` intermediate poses (box centre, robot heading at the end of the first push).
            allowed_k: ``(Z, 4)`` first-push sides allowed per row (default: all).
        """
        p = self.problem
        start, goal = state.poses[box], p.goals[box]
        off = np.array(face_offsets(p, box))
        square = math.isclose(float(p.symmetry[box]), HALF_PI)
        parities = (0,) if square and off[0] == off[1] else (0, 1)
        others = np.array([j for j in range(p.n) if j != box], dtype=np.int64)
        obstacles = Obstacles.from_poses(state.poses[others], p.sizes[others])
        cfg = self.collision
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
            return Options.empty()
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
                back[:, 0] -= (room - p.spec.prepush_gap) * np.cos(back[:, 2])
                back[:, 1] -= (room - p.spec.prepush_gap) * np.sin(back[:, 2])
                todo[todo] = footprints_free(back, body, obstacles, p.bounds, cfg.robot_clearance)
                free2[pf][:, 1:] = todo
        # First leg: (Z, 4 k).
        r0 = robot_behind(np.broadcast_to(start, (4, 3)), start[2] + kk * HALF_PI, off[kk % 2])
        r1 = np.stack([r2[(k % 2) % len(parities)][:, 0] for k in range(4)], axis=1)
        ok1 = allowed & np.stack([free2[(k % 2) % len(parities)][:, 0] for k in range(4)], axis=1)
        r0b = np.broadcast_to(r0[None], r1.shape)
        j1 = self.legs.easy_lengths(r0b, r1, ok1)
        keep = np.isfinite(j1).any(axis=1)
        z, j1 = z[keep], j1[keep]
        Z = len(z)
        if not Z:
            return Options.empty()
        # Final leg: (Z, 4 m, 4 q) per face parity.
        j2 = {}
        for pf in parities:
            a = np.broadcast_to(r2[pf][keep][:, :, None, :], (Z, 4, 4, 3))
            r3 = robot_behind(np.broadcast_to(goal, (4, 3)), goal[2] + kk * HALF_PI, off[pf])  # (4 q, 3)
            b = np.broadcast_to(r3[None, None], (Z, 4, 4, 3))
            j2[pf] = self.legs.easy_lengths(a, b, np.broadcast_to(free2[pf][keep][:, :, None], (Z, 4, 4)))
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
        return Options(
            z[order], k_best[order].astype(float), m_best[order].astype(float), q_best[order].astype(float), cost[order]
        )
