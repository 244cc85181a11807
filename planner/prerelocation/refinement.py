"""Local optimisation of an intermediate pose: the cost ``J(z)`` with smooth penalties and Nelder-Mead (DESIGN 5.5).

With the discrete choices ``(k, m, q)`` fixed, ``J`` is a function of ``z = (x, y, phi)`` alone. The optimiser
sees it with smooth penalties for leaving the workspace and overlapping other boxes (:class:`Objective`), so
that it slides off obstacles instead of stopping at their edges; the exact swept checks decide afterwards.

The uninformed optimisation of the ``optimized`` mode (ReloPush-BO) starts where the box stands, and there
``J`` alone is at its minimum: a first push of length zero followed by the direct push is as short as any pair of
legs through a point of the direct path (the two legs together are one path from the start to the goal). Its
objective therefore has the two further terms of DESIGN 5.5: a penalty for ending the first push inside the
minimum turning circles at its start (the start lies on them), and a graded penalty for a leg that is not easy
(loops and doubling back, which is what a direct push that needs a prerelocation usually does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from planner.motion.dubins import csc_path, long_path
from planner.prerelocation.config import PrerelocationConfig
from planner.prerelocation.legs import face_offsets
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, FloatArray, wrap_angle


@dataclass(frozen=True)
class Objective:
    """The prerelocation cost ``J(z)`` with smooth penalties, in plain Python for the local optimiser.

    ``J = L1 + L2`` (best CSC words of both legs, :func:`planner.motion.dubins.csc_path`) plus ``loop_penalty`` per
    leg that loops (by the leg test), plus ``penalty`` times the overlaps of circles covering the box at ``z`` and
    the robot at both ends of ``z`` (body: three circles of its half width along its axis) with the walls and
    with the other boxes' circumcircles. The circles only steer the optimiser; the exact swept checks decide
    afterwards.

    The uninformed objective (``optimized`` mode) has no other boxes (``obstacles`` empty) and adds
    ``loop_slope`` metres per radian that an arc of a leg's best CSC word turns beyond a half turn, and
    ``circle_penalty`` per metre that the robot at the end of the first push lies inside either minimum turning
    circle at the start contact pose (radius ``radius`` grown by ``circle_margin``); both are 0 otherwise.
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
    loop_slope: float = 0.0
    circle_penalty: float = 0.0
    circle_margin: float = 0.0

    @classmethod
    def build(
        cls,
        problem: Problem,
        config: PrerelocationConfig,
        clearance: float,
        state: WorldState,
        box: int,
        choice: tuple[int, int, int],
        uninformed: bool = False,
    ) -> Objective:
        """The objective of one box in one state.

        Args:
            problem: The planning problem.
            config: The prerelocation settings (penalties, leg test).
            clearance: Gap the box keeps from the other boxes (``CollisionConfig.box_clearance``), metres.
            state: The world.
            box: The box.
            choice: The discrete choices ``(k, m, q)``: first side, final push heading, goal arrival heading.
            uninformed: The objective of the ``optimized`` mode's uninformed start (its ``uninformed_*``
                penalties, and no other boxes) instead of the refinement's.
        """
        k, m, q = choice
        p = problem
        off = face_offsets(p, box)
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
        # The uninformed objective sees only the walls, as the reference's does: its optima depend on the box's
        # pose alone (OptionGenerator.uninformed_points caches them per pose).
        others = [] if uninformed else [j for j in range(p.n) if j != box]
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
            clearance,
            config.uninformed_loop_penalty if uninformed else config.loop_penalty,
            config.penalty,
            config.leg_test == "long_path",
            math.pi * spec.r_push,
            config.uninformed_loop_slope if uninformed else 0.0,
            config.uninformed_circle_penalty if uninformed else 0.0,
            config.uninformed_circle_margin if uninformed else 0.0,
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
            # A loop, by the configured leg test (see planner.prerelocation.legs).
            easy = long_path(a, b, self.radius) if self.long_path_legs else max(t, q) <= self.half_turn
            if not easy:
                cost += self.loop_penalty
            if self.loop_slope:
                cost += self.loop_slope * max(0.0, max(t, q) - self.half_turn) / self.radius
        if self.circle_penalty:
            # The two circles of radius r_push tangent to the start contact pose: ending the first push inside
            # them would need a loop; the start itself lies on both, hence the margin.
            sx, sy, sh = self.start
            reach = self.radius + self.circle_margin
            for sign in (1.0, -1.0):
                cx, cy = sx - sign * self.radius * math.sin(sh), sy + sign * self.radius * math.cos(sh)
                cost += self.circle_penalty * max(0.0, reach - math.hypot(r1[0] - cx, r1[1] - cy))
        bx, by, br = self.box_radius, self.body_radius, self.clearance
        circles = [(x, y, self.box_radius)]
        for rx, ry, c, s_ in ((r1[0], r1[1], c1, s1), (r2[0], r2[1], c2, s2)):
            circles.extend([(rx + o * c, ry + o * s_, by) for o in self.body_offsets])
        x_min, y_min, x_max, y_max = self.bounds
        # Only obstacles within reach of the circles' bounding box can add a term (most are farther): the others
        # are left out of the loop below, which changes nothing in the sum.
        grow = (bx if bx > by else by) + br
        xs = [c[0] for c in circles]
        ys = [c[1] for c in circles]
        lo_x, hi_x, lo_y, hi_y = min(xs) - grow, max(xs) + grow, min(ys) - grow, max(ys) + grow
        near = [o for o in self.obstacles if lo_x - o[2] < o[0] < hi_x + o[2] and lo_y - o[2] < o[1] < hi_y + o[2]]
        over = 0.0
        for cx, cy, r in circles:
            # max(0, d) written out (the same values; a call costs more than the comparison).
            d1, d2, d3, d4 = x_min + r - cx, cx + r - x_max, y_min + r - cy, cy + r - y_max
            over += ((d1 if d1 > 0.0 else 0.0) + (d2 if d2 > 0.0 else 0.0)) + (d3 if d3 > 0.0 else 0.0)
            over += d4 if d4 > 0.0 else 0.0
            for ox, oy, orad in near:
                reach = r + orad + br
                dx, dy = cx - ox, cy - oy
                # Outside the reach box the term is zero: skip the square root (the sum is unchanged).
                if -reach < dx < reach and -reach < dy < reach:
                    gap = reach - math.hypot(dx, dy)
                    over += gap if gap > 0.0 else 0.0
        return cost + self.penalty * over


class Refiner:
    """Nelder-Mead on :class:`Objective` for the boxes of one planning problem."""

    def __init__(self, problem: Problem, config: PrerelocationConfig, clearance: float) -> None:
        """Bind the problem, the settings and the box clearance of the swept checks (metres)."""
        self.problem = problem
        self.config = config
        self.clearance = clearance

    def objective(
        self, state: WorldState, box: int, k: float, m: float, q: float, uninformed: bool = False
    ) -> Objective:
        """The objective of ``box`` in ``state`` with the choices ``(k, m, q)`` fixed (see :meth:`Objective.build`)."""
        choice = (int(k), int(m), int(q))
        return Objective.build(self.problem, self.config, self.clearance, state, box, choice, uninformed)

    def penalised_cost(
        self, state: WorldState, box: int, z: FloatArray, k: float, m: float, q: float, uninformed: bool = False
    ) -> float:
        """Cost ``J`` with smooth penalties at one point (see :class:`Objective`)."""
        return self.objective(state, box, k, m, q, uninformed)(z)

    def refine(
        self,
        state: WorldState,
        box: int,
        z0: FloatArray,
        k: float,
        m: float,
        q: float,
        uninformed: bool = False,
    ) -> tuple[FloatArray, float]:
        """Nelder-Mead from ``z0`` with the discrete choices fixed; returns the best point and its penalised cost.

        The initial simplex spans 0.2 m and 0.3 rad (a seed is near a good point already); from the uninformed
        start of the ``optimized`` mode (``uninformed``) it is ``uninformed_simplex`` times larger, the
        objective is the uninformed one (:meth:`Objective.build`) and the optimiser is restarted
        ``uninformed_restarts`` times from its result.
        """
        cfg = self.config
        scale = cfg.uninformed_simplex if uninformed else 1.0
        objective = self.objective(state, box, k, m, q, uninformed)
        z = np.asarray(z0, dtype=float)
        # Nelder-Mead's simplex shrinks onto the first basin it finds; from the uninformed start it is restarted
        # from its result with a fresh simplex (each restart can only lower the cost).
        for _ in range(1 + (cfg.uninformed_restarts if uninformed else 0)):
            simplex = np.vstack([z, z + np.diag(scale * np.array([0.2, 0.2, 0.3]))])
            iters = cfg.uninformed_max_iter if uninformed else cfg.max_iter
            options = {"maxiter": iters, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4}
            res = minimize(objective, z, method="Nelder-Mead", options=options)
            z = np.array(res.x, dtype=float)
        z[2] = float(wrap_angle(z[2]))
        return z, float(res.fun)
