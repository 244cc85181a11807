"""What the prerelocation search handles: option rows on the way in, accepted prerelocations on the way out.

An option is an intermediate pose ``z = (x, y, phi)`` of the box with its discrete choices (DESIGN 5.5): the side
``k`` of the first push, the heading ``phi + m pi/2`` the final push starts with, and the arrival heading
``goal_yaw + q pi/2`` at the goal. Options travel as arrays of rows (:class:`Options`); the ones that pass every
check become :class:`Prerelocation` objects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planner.pushing import Push
from relopush_env.geometry import FloatArray


@dataclass(frozen=True, eq=False)
class Options:
    """Intermediate poses with their discrete choices, as arrays of ``Z`` rows.

    Attributes:
        z: ``(Z, 3)`` box centre x, y (metres) and robot heading ``phi`` (radians) at the end of the first push.
        k: ``(Z,)`` side of the first push, relative to the box heading where it stands.
        m: ``(Z,)`` the final push starts heading ``phi + m pi/2`` (0: the robot keeps pushing the same face).
        q: ``(Z,)`` the final push arrives at the goal heading ``goal_yaw + q pi/2``.
        cost: ``(Z,)`` the cost ``J``: both pushing lengths, metres.
    """

    z: FloatArray
    k: FloatArray
    m: FloatArray
    q: FloatArray
    cost: FloatArray

    @classmethod
    def empty(cls) -> Options:
        """No rows."""
        return cls(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return len(self.z)

    def take(self, index: ArrayLike | slice) -> Options:
        """The rows at ``index`` (a slice, a boolean mask or indices), in that order."""
        i = index if isinstance(index, slice) else np.asarray(index)
        return Options(self.z[i], self.k[i], self.m[i], self.q[i], self.cost[i])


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


def same_place(a: Prerelocation, b: Prerelocation) -> bool:
    """Whether two prerelocations put the box at the same intermediate pose (1 mm, 1 mrad) on the same sides."""
    d = np.asarray(a.first.box_end) - np.asarray(b.first.box_end)
    return a.first.side == b.first.side and a.final.side == b.final.side and bool(np.abs(d).max() <= 1e-3)
