"""The two pushing legs of a prerelocation, vectorised over option rows (DESIGN 5.5).

For an intermediate pose ``z = (x, y, phi)`` and the choices ``(k, m, q)`` (:class:`~.candidates.Options`), the
first leg runs from the contact pose of side ``k`` of the box where it stands to the robot pose behind ``z`` at
heading ``phi``; the final leg from the robot pose behind ``z`` at heading ``phi + m pi/2`` to the contact pose at
the goal with heading ``goal_yaw + q pi/2``. Both are shortest Dubins paths at ``r_push``; the cost is
``J = L(first) + L(final)``. A leg is *easy* by the configured leg test: ``long_path`` (DESIGN 5.1) or ``csc``
(the shortest word is CSC with both arcs under a half turn).
"""

from __future__ import annotations

import math

import numpy as np

from planner.motion.dubins import is_long_path, shortest, shortest_length
from planner.motion.push_pose import robot_behind
from planner.prerelocation.config import LegTest
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, BoolArray, FloatArray, wrap_angle


def face_offsets(problem: Problem, box: int) -> tuple[float, float]:
    """Box centre to rear axle in contact with the box's even and odd faces, metres."""
    off = problem.contact_offset(np.array([box, box]), np.array([0, 1]))
    return float(off[0]), float(off[1])


class Legs:
    """Robot poses, lengths and the leg test of both legs of option rows, for one planning problem."""

    def __init__(self, problem: Problem, leg_test: LegTest) -> None:
        """Bind the problem (its robot's ``r_push``) and the leg test."""
        self.problem = problem
        self.leg_test = leg_test

    def robot_poses(
        self, state: WorldState, box: int, z: FloatArray, k: FloatArray, m: FloatArray, q: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Start and end robot poses of both legs for option rows (all ``(Z, 3)``)."""
        p = self.problem
        start = state.poses[box]
        goal = p.goals[box]
        off = np.array(face_offsets(p, box))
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

    def lengths(self, a: FloatArray, b: FloatArray) -> tuple[FloatArray, BoolArray]:
        """Shortest lengths of pushes between robot poses and whether each is easy (no loop, by the leg test)."""
        r = self.problem.spec.r_push
        if self.leg_test == "long_path":
            return shortest_length(a, b, r), is_long_path(a, b, r)
        best = shortest(a, b, r)
        # A CSC word whose arcs stay below a half turn: the shortest path neither loops nor doubles back.
        half = math.pi * r
        easy = (best.words < 4) & (best.params[..., 0] <= half) & (best.params[..., 2] <= half)
        return best.lengths, np.asarray(easy)

    def easy_lengths(self, a: FloatArray, b: FloatArray, mask: BoolArray) -> FloatArray:
        """Lengths of the easy pushes between robot poses where ``mask`` holds, ``inf`` elsewhere.

        Only the masked pairs are solved (the footprint filters before it usually drop most of them).
        """
        out = np.full(mask.shape, np.inf)
        lengths, easy = self.lengths(a[mask], b[mask])
        out[mask] = np.where(easy, lengths, np.inf)
        return out

    def cost(
        self, state: WorldState, box: int, z: FloatArray, k: FloatArray, m: FloatArray, q: FloatArray
    ) -> tuple[FloatArray, BoolArray]:
        """Cost ``J`` of option rows and whether both legs are easy."""
        r0, r1, r2, r3 = self.robot_poses(state, box, z, k, m, q)
        l1, easy1 = self.lengths(r0, r1)
        l2, easy2 = self.lengths(r2, r3)
        return l1 + l2, easy1 & easy2
