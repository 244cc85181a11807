"""Contact and pre-push poses of the robot for a box side, and the rigid box-on-bumper model.

DESIGN section 2: pushing side ``k`` of a box at heading ``theta`` means the robot pushes in direction
``psi_k = theta + k pi/2`` from the opposite face. In contact the rear axle is ``contact_offset(h)`` behind the box
centre along ``psi`` (``h``: half extent of the box along ``psi``); at the pre-push pose it is
``prepush_offset(h)`` behind. While pushing, the box is rigidly attached: it keeps its centre ``contact_offset(h)``
ahead of the rear axle and turns with the robot, so the pushed face keeps its index ``k`` and the box heading is
``robot_yaw - k pi/2``. Every function broadcasts over leading dimensions.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.geometry import HALF_PI, FloatArray, wrap_angle

#: Pushing sides of a box.
SIDES = (0, 1, 2, 3)


def push_heading(box_yaw: ArrayLike, side: ArrayLike) -> FloatArray:
    """Push direction ``theta + k pi/2`` of side ``k``, radians."""
    return wrap_angle(np.asarray(box_yaw, dtype=float) + np.asarray(side, dtype=float) * HALF_PI)


def robot_behind(box_pose: ArrayLike, heading: ArrayLike, offset: ArrayLike) -> FloatArray:
    """Rear-axle pose ``offset`` metres behind the box centre along ``heading`` (radians), facing ``heading``."""
    b = np.asarray(box_pose, dtype=float)
    h = np.asarray(heading, dtype=float)
    d = np.asarray(offset, dtype=float)
    x = b[..., 0] - d * np.cos(h)
    y = b[..., 1] - d * np.sin(h)
    x, y, h = np.broadcast_arrays(x, y, wrap_angle(h))
    return np.stack([x, y, h], axis=-1)


def contact_pose(box_pose: ArrayLike, side: ArrayLike, contact_offset: ArrayLike) -> FloatArray:
    """Robot pose with the bumper on the face behind side ``k`` of a box at ``box_pose``.

    Args:
        box_pose: Box poses ``(..., 3)``.
        side: Side indices ``k`` (0..3).
        contact_offset: Box centre to rear axle in contact, metres (``RobotSpec.contact_offset(h)``).
    """
    b = np.asarray(box_pose, dtype=float)
    return robot_behind(b, push_heading(b[..., 2], side), contact_offset)


def box_from_robot(robot_pose: ArrayLike, side: ArrayLike, contact_offset: ArrayLike) -> FloatArray:
    """Pose of a box rigidly on the bumper: centre ``contact_offset`` ahead, heading ``robot_yaw - k pi/2``."""
    r = np.asarray(robot_pose, dtype=float)
    d = np.asarray(contact_offset, dtype=float)
    x = r[..., 0] + d * np.cos(r[..., 2])
    y = r[..., 1] + d * np.sin(r[..., 2])
    yaw = wrap_angle(r[..., 2] - np.asarray(side, dtype=float) * HALF_PI)
    x, y, yaw = np.broadcast_arrays(x, y, yaw)
    return np.stack([x, y, yaw], axis=-1)


def arrival_headings(target_yaw: ArrayLike, side: ArrayLike, symmetry: float) -> FloatArray:
    """Final robot headings that leave a box pushed from side ``k`` at ``target_yaw`` modulo its symmetry.

    The box heading at the end of a push is ``psi_end - k pi/2``; it matches ``target_yaw`` modulo ``symmetry``
    (pi/2 for squares: four headings; pi for rectangles: two) for ``psi_end = target_yaw + k pi/2 + j symmetry``.

    Returns:
        Headings ``(..., round(2 pi / symmetry))`` in radians.
    """
    n = round(2.0 * math.pi / symmetry)
    j = np.arange(n, dtype=float)
    base = np.asarray(target_yaw, dtype=float) + np.asarray(side, dtype=float) * HALF_PI
    return wrap_angle(base[..., None] + j * symmetry)
