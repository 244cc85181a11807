"""Local optimisation of an intermediate pose: the cost ``J(z)`` with smooth penalties and Nelder-Mead (DESIGN 5.5).

With the discrete choices ``(k, m, q)`` fixed, ``J`` is a function of ``z = (x, y, phi)`` alone. The optimiser
sees it with smooth penalties for leaving the workspace and overlapping other boxes (:class:`Objective`), so
that it slides off obstacles instead of stopping at their edges; the exact swept checks decide afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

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
    def build(
        cls,
        problem: Problem,
        config: PrerelocationConfig,
        clearance: float,
        state: WorldState,
        box: int,
        choice: tuple[int, int, int],
    ) -> Objective:
        """The objective of one box in one state.

        Args:
            problem: The planning problem.
            config: The prerelocation settings (penalties, leg test).
            clearance: Gap the box keeps from the other boxes (``CollisionConfig.box_clearance``), metres.
            state: The world.
            box: The box.
            choice: The discrete choices ``(k, m, q)``: first side, final push heading, goal arrival heading.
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
            clearance,
            config.loop_penalty,
            config.penalty,
            config.leg_test == "long_path",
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
            # A loop, by the configured leg test (see planner.prerelocation.legs).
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


class Refiner:
    """Nelder-Mead on :class:`Objective` for the boxes of one planning problem."""

    def __init__(self, problem: Problem, config: PrerelocationConfig, clearance: float) -> None:
        """Bind the problem, the settings and the box clearance of the swept checks (metres)."""
        self.problem = problem
        self.config = config
        self.clearance = clearance

    def objective(self, state: WorldState, box: int, k: float, m: float, q: float) -> Objective:
        """The objective of ``box`` in ``state`` with the choices ``(k, m, q)`` fixed."""
        return Objective.build(self.problem, self.config, self.clearance, state, box, (int(k), int(m), int(q)))

    def penalised_cost(self, state: WorldState, box: int, z: FloatArray, k: float, m: float, q: float) -> float:
        """Cost ``J`` with smooth penalties at one point (see :class:`Objective`)."""
        return self.objective(state, box, k, m, q)(z)

    def refine(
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
        uninformed start of the ``optimized`` mode is not). ``loop_penalty`` replaces the configured one.
        """
        simplex = np.vstack([z0, z0 + np.diag(scale * np.array([0.2, 0.2, 0.3]))])
        objective = self.objective(state, box, k, m, q)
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
