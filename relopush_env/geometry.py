"""Planar geometry on numpy arrays: poses, rectangle footprints and overlap tests.

Conventions (DESIGN section 2): metres and radians, yaw counter-clockwise from +x, angles wrapped to
(-pi, pi]. Every function accepts arrays and broadcasts over leading dimensions, so that a whole path or a whole
set of boxes is handled in one call. Pure numpy: no other module is imported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TWO_PI = 2.0 * np.pi
#: A quarter turn, radians: the step between the push headings of a box's four sides (DESIGN section 2).
HALF_PI = 0.5 * np.pi
#: Largest distance between consecutive samples of any plan path, metres: the Plan contract of DESIGN section 3,
#: which every path sampler and the validator share.
MAX_SAMPLE_SPACING = 0.05


class Pose(NamedTuple):
    """A planar pose: position in metres, heading ``yaw`` in radians (CCW from +x)."""

    x: float
    y: float
    yaw: float


class Bounds(NamedTuple):
    """An axis-aligned rectangle ``[x_min, x_max] x [y_min, y_max]`` in metres."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Wrap angles to (-pi, pi].

    Args:
        angle: Angles in radians, any shape.

    Returns:
        The same angles wrapped to (-pi, pi] (a 0-d array for a scalar input).
    """
    a = np.asarray(angle, dtype=float)
    # pi - ((pi - a) mod 2 pi) maps onto (-pi, pi], where numpy's plain mod would give [-pi, pi); angles already
    # in range are returned unchanged, bit for bit (the formula would round some of them).
    inside = (a > -np.pi) & (a <= np.pi)
    return np.asarray(np.where(inside, a, np.pi - np.mod(np.pi - a, TWO_PI)))


def angle_diff(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Signed smallest difference ``a - b`` wrapped to (-pi, pi], in radians."""
    return wrap_angle(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))


def angle_diff_mod(a: ArrayLike, b: ArrayLike, period: ArrayLike) -> FloatArray:
    """Absolute difference of two angles modulo a symmetry ``period`` (e.g. pi/2 for a square), in [0, period/2]."""
    per = np.asarray(period, dtype=float)
    d = np.mod(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), per)
    return np.asarray(np.minimum(d, per - d))


def compose(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Compose poses: ``b`` expressed in the frame of ``a``, returned in the world frame.

    Args:
        a: Poses ``(..., 3)``.
        b: Poses ``(..., 3)`` relative to ``a`` (broadcast against ``a``).

    Returns:
        Poses ``(..., 3)`` with wrapped yaw.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(p: ArrayLike) -> FloatArray:
    """Return the inverse of poses ``(..., 3)``: composing a pose with its inverse gives the identity."""
    p = np.asarray(p, dtype=float)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    x = -(c * p[..., 0] + s * p[..., 1])
    y = s * p[..., 0] - c * p[..., 1]
    return np.stack([x, y, wrap_angle(-p[..., 2])], axis=-1)


def relative(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Pose ``b`` expressed in the frame of pose ``a`` (both ``(..., 3)``)."""
    return compose(inverse(a), b)


def transform_points(pose: ArrayLike, points: ArrayLike) -> FloatArray:
    """Map points given in a pose's frame into the world frame.

    Args:
        pose: Poses ``(..., 3)``.
        points: Local points ``(..., M, 2)`` (broadcast against ``pose[..., None, :]``).

    Returns:
        World points ``(..., M, 2)``.
    """
    pose = np.asarray(pose, dtype=float)
    pts = np.asarray(points, dtype=float)
    c = np.cos(pose[..., 2])[..., None]
    s = np.sin(pose[..., 2])[..., None]
    x = pose[..., 0, None] + c * pts[..., 0] - s * pts[..., 1]
    y = pose[..., 1, None] + s * pts[..., 0] + c * pts[..., 1]
    return np.stack([x, y], axis=-1)


@dataclass(frozen=True)
class Rect:
    """A rectangle attached to a reference pose.

    The rectangle spans ``[offset - length/2, offset + length/2]`` along the pose heading and ``width`` across
    it, centred on the heading line. A box is ``Rect(size_x, size_y)`` on its centre; the robot body is a
    ``Rect`` whose centre is ``offset`` metres ahead of the rear axle.

    Attributes:
        length: Extent along the heading, metres.
        width: Extent across the heading, metres.
        offset: Signed distance from the reference point to the rectangle centre along the heading, metres.
    """

    length: float
    width: float
    offset: float = 0.0

    @property
    def circumradius(self) -> float:
        """Radius of the circle about the rectangle centre that contains it, metres."""
        return 0.5 * float(np.hypot(self.length, self.width))

    def local_corners(self) -> FloatArray:
        """Corners ``(4, 2)`` in the reference frame, counter-clockwise from rear-right."""
        hl, hw = 0.5 * self.length, 0.5 * self.width
        o = self.offset
        return np.array([[o - hl, -hw], [o + hl, -hw], [o + hl, hw], [o - hl, hw]])

    def corners(self, poses: ArrayLike) -> FloatArray:
        """World corners ``(..., 4, 2)`` of the rectangle placed at reference poses ``(..., 3)``."""
        p = np.asarray(poses, dtype=float)
        return transform_points(p, np.broadcast_to(self.local_corners(), (*p.shape[:-1], 4, 2)))

    def centers(self, poses: ArrayLike) -> FloatArray:
        """World centres ``(..., 2)`` of the rectangle placed at reference poses ``(..., 3)``."""
        p = np.asarray(poses, dtype=float)
        return p[..., :2] + self.offset * np.stack([np.cos(p[..., 2]), np.sin(p[..., 2])], axis=-1)


def rect_corners(poses: ArrayLike, length: ArrayLike, width: ArrayLike, offset: ArrayLike = 0.0) -> FloatArray:
    """Corners ``(..., 4, 2)`` of rectangles with per-element sizes (see :class:`Rect` for the meaning).

    Args:
        poses: Reference poses ``(..., 3)``.
        length: Extents along the heading, broadcast to ``poses.shape[:-1]``, metres.
        width: Extents across the heading, metres.
        offset: Centre offsets along the heading, metres.
    """
    p = np.asarray(poses, dtype=float)
    hl = 0.5 * np.asarray(length, dtype=float)
    hw = 0.5 * np.asarray(width, dtype=float)
    o = np.asarray(offset, dtype=float)
    u = np.stack([o - hl, o + hl, o + hl, o - hl], axis=-1)
    v = np.stack([-hw, -hw, hw, hw], axis=-1)
    u, v = np.broadcast_arrays(u, v)
    local = np.stack([u, v], axis=-1)
    local = np.broadcast_to(local, (*np.broadcast_shapes(p.shape[:-1], local.shape[:-2]), 4, 2))
    return transform_points(p, local)


def _frames(corners: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centres ``(..., 2)``, unit edge directions ``(..., 2)`` x2 and half extents ``(...)`` x2 of rectangles."""
    e1 = corners[..., 1, :] - corners[..., 0, :]
    e2 = corners[..., 3, :] - corners[..., 0, :]
    n1 = np.hypot(e1[..., 0], e1[..., 1])
    n2 = np.hypot(e2[..., 0], e2[..., 1])
    u1 = e1 / np.where(n1 > 0.0, n1, 1.0)[..., None]
    u2 = e2 / np.where(n2 > 0.0, n2, 1.0)[..., None]
    centre = 0.5 * (corners[..., 0, :] + corners[..., 2, :])
    return centre, u1, u2, 0.5 * n1, 0.5 * n2


def overlap_depth(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Separating-axis penetration depth of rectangle pairs.

    For two rectangles the result is the smallest overlap of their projections over the four edge normals:
    positive when they interpenetrate (by at least that much along some axis), negative when a separating axis
    exists (its magnitude is a lower bound of the gap along that axis). On an axis ``u`` the projections overlap
    by ``r_a(u) + r_b(u) - |(c_b - c_a) . u|``, with ``r(u)`` the projected half width of a rectangle about its
    centre ``c``: a closed form over centres, edge directions and half extents (no corner projections).

    Args:
        a: Corners ``(..., 4, 2)`` of rectangles (counter-clockwise or clockwise, consecutive corners).
        b: Corners ``(..., 4, 2)``, broadcast against ``a``.

    Returns:
        Depths ``(...)`` in metres.
    """
    ca, a1, a2, ha1, ha2 = _frames(np.asarray(a, dtype=float))
    cb, b1, b2, hb1, hb2 = _frames(np.asarray(b, dtype=float))
    dx = cb[..., 0] - ca[..., 0]
    dy = cb[..., 1] - ca[..., 1]
    # Dot products between the edge directions of a and of b (shared by all four axes).
    c11 = np.abs(a1[..., 0] * b1[..., 0] + a1[..., 1] * b1[..., 1])
    c12 = np.abs(a1[..., 0] * b2[..., 0] + a1[..., 1] * b2[..., 1])
    c21 = np.abs(a2[..., 0] * b1[..., 0] + a2[..., 1] * b1[..., 1])
    c22 = np.abs(a2[..., 0] * b2[..., 0] + a2[..., 1] * b2[..., 1])
    over = ha1 + hb1 * c11 + hb2 * c12 - np.abs(dx * a1[..., 0] + dy * a1[..., 1])
    over = np.minimum(over, ha2 + hb1 * c21 + hb2 * c22 - np.abs(dx * a2[..., 0] + dy * a2[..., 1]))
    over = np.minimum(over, hb1 + ha1 * c11 + ha2 * c21 - np.abs(dx * b1[..., 0] + dy * b1[..., 1]))
    over = np.minimum(over, hb2 + ha1 * c12 + ha2 * c22 - np.abs(dx * b2[..., 0] + dy * b2[..., 1]))
    return np.asarray(over)


def rects_overlap(a: ArrayLike, b: ArrayLike, clearance: float = 0.0) -> BoolArray:
    """Whether rectangle pairs overlap or come closer than ``clearance`` along a separating axis.

    Args:
        a: Corners ``(..., 4, 2)``.
        b: Corners ``(..., 4, 2)``, broadcast against ``a`` (use ``a[:, None]`` and ``b[None]`` for all pairs).
        clearance: Required gap in metres; 0 means touching is allowed, a negative value tolerates that much
            penetration.

    Returns:
        Booleans ``(...)``.
    """
    return overlap_depth(a, b) > -clearance


def rects_inside(corners: ArrayLike, bounds: Bounds | ArrayLike, margin: float = 0.0) -> BoolArray:
    """Whether every corner of each rectangle lies inside axis-aligned bounds shrunk by ``margin``.

    Args:
        corners: Corners ``(..., 4, 2)`` (any polygon works: every vertex is tested).
        bounds: ``(x_min, y_min, x_max, y_max)`` in metres.
        margin: Required distance to the boundary in metres (negative tolerates that much overshoot).

    Returns:
        Booleans ``(...)``.
    """
    c = np.asarray(corners, dtype=float)
    x_min, y_min, x_max, y_max = (float(v) for v in np.asarray(bounds, dtype=float))
    ok = (
        (c[..., 0] >= x_min + margin)
        & (c[..., 0] <= x_max - margin)
        & (c[..., 1] >= y_min + margin)
        & (c[..., 1] <= y_max - margin)
    )
    return np.asarray(ok.all(axis=-1))


def outside_depth(corners: ArrayLike, bounds: Bounds | ArrayLike) -> FloatArray:
    """How far each polygon sticks out of the bounds: max over vertices of the overshoot, metres (<= 0 inside)."""
    c = np.asarray(corners, dtype=float)
    x_min, y_min, x_max, y_max = (float(v) for v in np.asarray(bounds, dtype=float))
    over = np.stack([x_min - c[..., 0], c[..., 0] - x_max, y_min - c[..., 1], c[..., 1] - y_max], axis=-1)
    return np.asarray(over.max(axis=(-1, -2)))


def arc_length(path: ArrayLike) -> float:
    """Length of a polyline through poses or points ``(M, >=2)``, metres (straight segments between samples)."""
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).sum())
