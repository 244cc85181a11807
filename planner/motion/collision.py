"""Vectorised swept collision checks of robot motions against boxes and the workspace walls.

DESIGN section 5.2. A motion is a batch of sampled robot rear-axle poses ``(P, M, 3)`` (``P`` paths, ``M``
samples each, spacing <= ``CollisionConfig.sample_step``), with rectangles rigidly attached to the robot pose: the
body, and while pushing the box on the bumper (a box pushed from side ``k`` is a :class:`Rect` in the robot frame
of length ``size[k % 2]`` centred ``contact_offset`` ahead of the rear axle; DESIGN section 2). Every attached
rectangle must stay inside the workspace at every sample, and is tested against every obstacle box with separating
axes. The result is a per-path, per-obstacle hit matrix rather than one flag, so that callers can ignore the box
being pushed (or the box being pushed into), name blockers, and cache results per obstacle pose.

A bounding-circle broad phase keeps the exact separating-axis tests to the few (sample, obstacle) pairs that can
touch. Clearances are parameters: the pushed box keeps ``box_clearance`` from other boxes, the robot body
``robot_clearance``, everything ``wall_clearance`` from the walls.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Self

import numpy as np
from numpy.typing import ArrayLike

from planner.motion.dubins import IntArray, poses_at
from relopush_env.config import check_fields, check_range
from relopush_env.geometry import MAX_SAMPLE_SPACING, BoolArray, Bounds, FloatArray, Rect, overlap_depth, rect_corners
from relopush_env.robot import RobotSpec

#: Penetration below this depth (metres) is rounding, not contact (touching faces are allowed).
TOUCH_EPS = 1e-9


@dataclass(frozen=True)
class CollisionConfig:
    """Swept-check settings (metres).

    Attributes:
        sample_step: Largest spacing of samples along a checked path.
        box_clearance: Gap the pushed box keeps from other boxes.
        robot_clearance: Gap the robot body keeps from boxes other than the one it pushes.
        wall_clearance: Gap every footprint keeps from the workspace boundary.
        chunk: Paths checked per vectorised batch (bounds memory; paths are grouped by length).
    """

    sample_step: float = 0.05
    box_clearance: float = 0.02
    robot_clearance: float = 0.02
    wall_clearance: float = 0.0
    chunk: int = 512

    def __post_init__(self) -> None:
        check_range("collision", "sample_step", self.sample_step, 0.0, MAX_SAMPLE_SPACING, open_low=True)
        check_fields(self, "collision", ("box_clearance", "robot_clearance", "wall_clearance"), 0.0)
        check_range("collision", "chunk", self.chunk, 1, integer=True)


@dataclass(frozen=True, eq=False)
class Obstacles:
    """Obstacle boxes of one world state.

    Attributes:
        corners: ``(n, 4, 2)`` corners, metres.
        centers: ``(n, 2)`` centres.
        radii: ``(n,)`` circumradii.
    """

    corners: FloatArray
    centers: FloatArray
    radii: FloatArray

    @classmethod
    def from_poses(cls, poses: ArrayLike, sizes: ArrayLike) -> Self:
        """Obstacles from box poses ``(n, 3)`` and sizes ``(n, 2)``."""
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        s = np.broadcast_to(np.asarray(sizes, dtype=float), (len(p), 2))
        return cls(rect_corners(p, s[:, 0], s[:, 1]), p[:, :2].copy(), 0.5 * np.hypot(s[:, 0], s[:, 1]))

    @classmethod
    def empty(cls) -> Self:
        """No obstacles."""
        return cls(np.zeros((0, 4, 2)), np.zeros((0, 2)), np.zeros(0))

    def __len__(self) -> int:
        return len(self.centers)


@dataclass(frozen=True)
class Attached:
    """Rectangles rigidly attached to the robot pose, one per path (all ``(P,)`` arrays, metres).

    Attributes:
        length: Extent along the robot heading.
        width: Extent across it.
        offset: Centre ahead of the rear axle.
        clearance: Gap required from obstacles.
    """

    length: FloatArray
    width: FloatArray
    offset: FloatArray
    clearance: FloatArray

    @classmethod
    def uniform(cls, rect: Rect, clearance: float, n: int) -> Attached:
        """The same rectangle on ``n`` paths."""
        full = np.full(n, 1.0)
        return cls(rect.length * full, rect.width * full, rect.offset * full, clearance * full)

    def take(self, index: ArrayLike) -> Attached:
        """The rectangles of a subset of paths."""
        i = np.asarray(index)
        return Attached(self.length[i], self.width[i], self.offset[i], self.clearance[i])


@dataclass(frozen=True)
class SweepResult:
    """Outcome of a swept check of ``P`` paths against ``n`` obstacles.

    Attributes:
        wall: ``(P,)`` some footprint leaves the workspace (or comes within ``wall_clearance``).
        hits: ``(P, n)`` the path overlaps obstacle ``j`` (within the clearances).
    """

    wall: BoolArray
    hits: BoolArray

    def free(self, ignore: ArrayLike | None = None) -> BoolArray:
        """Paths that stay inside and hit nothing, with obstacles marked in ``ignore`` (``(P, n)`` or ``(n,)``)."""
        hits = self.hits if ignore is None else self.hits & ~np.asarray(ignore, dtype=bool)
        return np.asarray(~self.wall & ~hits.any(axis=1))


def pushed_box_rect(size: ArrayLike, side: ArrayLike, contact_offset: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Length and width in the robot frame of a box pushed from ``side`` (its centre is ``contact_offset`` ahead)."""
    s = np.asarray(size, dtype=float)
    k = np.asarray(side) % 2
    along = np.where(k == 0, s[..., 0], s[..., 1])
    across = np.where(k == 0, s[..., 1], s[..., 0])
    return np.asarray(along), np.asarray(across)


def push_attachments(
    spec: RobotSpec,
    box_size: ArrayLike,
    side: ArrayLike,
    config: CollisionConfig,
) -> tuple[Attached, Attached]:
    """The robot body and the pushed box as attached rectangles for ``P`` pushes.

    Args:
        spec: Robot specification.
        box_size: ``(P, 2)`` or ``(2,)`` box sizes.
        side: ``(P,)`` pushed side of each box.
        config: Clearances.
    """
    k = np.atleast_1d(np.asarray(side))
    size = np.broadcast_to(np.asarray(box_size, dtype=float), (len(k), 2))
    along, across = pushed_box_rect(size, k, 0.0)
    offset = spec.front_overhang + 0.5 * along
    body = Attached.uniform(spec.footprint, config.robot_clearance, len(k))
    box = Attached(along, across, offset, np.full(len(k), config.box_clearance))
    return body, box


def sweep(
    poses: ArrayLike,
    path_id: ArrayLike,
    n_paths: int,
    attached: tuple[Attached, ...],
    obstacles: Obstacles,
    bounds: Bounds,
    wall_clearance: float = 0.0,
) -> SweepResult:
    """Swept check of sampled motions with attached rectangles.

    The samples of all paths are stored flat (no padding): ``poses[s]`` belongs to path ``path_id[s]``.

    Args:
        poses: ``(S, 3)`` rear-axle poses.
        path_id: ``(S,)`` path index of each sample, in ``0 .. n_paths - 1``.
        n_paths: Number of paths ``P``.
        attached: Rectangles on the robot, each with ``(P,)`` arrays.
        obstacles: Obstacle boxes.
        bounds: The workspace.
        wall_clearance: Gap from the workspace boundary, metres.

    Returns:
        Wall flags ``(P,)`` and obstacle hits ``(P, n)``.
    """
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    pid = np.asarray(path_id, dtype=np.int64).reshape(-1)
    n = len(obstacles)
    wall = np.zeros(n_paths, dtype=bool)
    hits = np.zeros((n_paths, n), dtype=bool)
    cos, sin = np.cos(q[:, 2]), np.sin(q[:, 2])
    x_min, y_min, x_max, y_max = (float(v) for v in bounds)
    for rect in attached:
        off, hl, hw = rect.offset[pid], 0.5 * rect.length[pid], 0.5 * rect.width[pid]
        cx = q[:, 0] + off * cos
        cy = q[:, 1] + off * sin
        # Half extents of the rectangle's axis-aligned bounding box: exact for the wall test (corners extremal).
        ex = np.abs(cos) * hl + np.abs(sin) * hw
        ey = np.abs(sin) * hl + np.abs(cos) * hw
        out = (
            (cx - ex < x_min + wall_clearance)
            | (cx + ex > x_max - wall_clearance)
            | (cy - ey < y_min + wall_clearance)
            | (cy + ey > y_max - wall_clearance)
        )
        wall[pid[out]] = True
        if n == 0:
            continue
        clr = rect.clearance[pid]
        si, ji = _near_pairs(cx, cy, np.hypot(hl, hw), clr, obstacles)
        if len(si) == 0:
            continue
        corners = rect_corners(q[si], 2.0 * hl[si], 2.0 * hw[si], off[si])
        depth = overlap_depth(corners, obstacles.corners[ji])
        c = clr[si]
        bad = depth > np.where(c > 0.0, -c, TOUCH_EPS)
        hits[pid[si[bad]], ji[bad]] = True
    return SweepResult(wall, hits)


#: Consecutive samples screened together against the obstacles before the per-sample distances.
NEAR_BLOCK = 16


def _near_pairs(
    cx: FloatArray, cy: FloatArray, radius: FloatArray, clearance: FloatArray, obstacles: Obstacles
) -> tuple[IntArray, IntArray]:
    """The (sample, obstacle) pairs whose bounding circles overlap, clearance included (in no particular order).

    Per sample: the rectangle's centre ``(cx, cy)``, circumradius ``radius`` and ``clearance``. Samples are
    screened ``NEAR_BLOCK`` at a time first: an obstacle outside the box around a block's centres, widened by the
    block's largest reach, cannot be near any of them (consecutive samples are at most a sample step apart, so a
    block covers a short stretch of a path), and the per-sample distances are computed only for the pairs left.
    The pairs are those of testing every sample against every obstacle; the hits do not depend on their order.
    """
    ox, oy, r = obstacles.centers[:, 0], obstacles.centers[:, 1], obstacles.radii
    n_s = len(cx)
    starts = np.arange(0, n_s, NEAR_BLOCK)
    lo_x, hi_x = np.minimum.reduceat(cx, starts), np.maximum.reduceat(cx, starts)
    lo_y, hi_y = np.minimum.reduceat(cy, starts), np.maximum.reduceat(cy, starts)
    # Widened by a nanometre: the screen must never drop a pair the exact sum below keeps.
    widest = np.maximum.reduceat(radius + clearance, starts)[:, None] + r[None, :] + 1e-9
    near = (
        (ox[None, :] >= lo_x[:, None] - widest)
        & (ox[None, :] <= hi_x[:, None] + widest)
        & (oy[None, :] >= lo_y[:, None] - widest)
        & (oy[None, :] <= hi_y[:, None] + widest)
    )
    bi, ji = np.nonzero(near)
    first = starts[bi]
    count = np.minimum(first + NEAR_BLOCK, n_s) - first
    si = np.repeat(first, count) + (np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count))
    ji = np.repeat(ji, count)
    dx = cx[si] - ox[ji]
    dy = cy[si] - oy[ji]
    lim = radius[si] + r[ji] + clearance[si]
    close = dx * dx + dy * dy < lim * lim
    return si[close], ji[close]


@dataclass(frozen=True)
class PathBatch:
    """Dubins paths of one turning radius (all arrays ``(P, ...)``).

    Attributes:
        starts: ``(P, 3)`` start poses.
        words: ``(P,)`` word codes.
        params: ``(P, 3)`` segment lengths, metres.
        lengths: ``(P,)`` path lengths, metres.
        radius: Turning radius, metres.
    """

    starts: FloatArray
    words: IntArray
    params: FloatArray
    lengths: FloatArray
    radius: float

    def __len__(self) -> int:
        return len(self.lengths)


def sample_flat(paths: PathBatch, step: float) -> tuple[FloatArray, IntArray]:
    """Sample every path at arc-length spacing ``step``, the last sample exactly at each path's end.

    Returns:
        Poses ``(S, 3)`` and the path index ``(S,)`` of each sample (``ceil(length / step) + 1`` samples a path).
    """
    counts = np.ceil(paths.lengths / step - 1e-9).astype(np.int64) + 1
    pid = np.repeat(np.arange(len(paths), dtype=np.int64), counts)
    first = np.cumsum(counts) - counts
    s = np.minimum((np.arange(len(pid)) - first[pid]) * step, paths.lengths[pid])
    poses = poses_at(paths.starts[pid], paths.words[pid], paths.params[pid], paths.radius, s[:, None])[:, 0]
    return poses, pid


def sweep_paths(
    paths: PathBatch,
    attached: tuple[Attached, ...],
    obstacles: Obstacles,
    bounds: Bounds,
    config: CollisionConfig,
) -> SweepResult:
    """Swept check of Dubins paths in batches of ``config.chunk`` paths (bounds memory).

    Args:
        paths: The paths.
        attached: Rectangles on the robot with ``(P,)`` arrays (see :func:`push_attachments`).
        obstacles: Obstacle boxes.
        bounds: The workspace.
        config: Sampling step, clearances and batch size.
    """
    P = len(paths)
    wall = np.zeros(P, dtype=bool)
    hits = np.zeros((P, len(obstacles)), dtype=bool)
    for lo in range(0, P, config.chunk):
        idx = np.arange(lo, min(P, lo + config.chunk))
        part_paths = PathBatch(paths.starts[idx], paths.words[idx], paths.params[idx], paths.lengths[idx], paths.radius)
        poses, pid = sample_flat(part_paths, config.sample_step)
        part = sweep(
            poses, pid, len(idx), tuple(a.take(idx) for a in attached), obstacles, bounds, config.wall_clearance
        )
        wall[idx] = part.wall
        hits[idx] = part.hits
    return SweepResult(wall, hits)


def footprints_free(
    poses: ArrayLike,
    rect: Rect,
    obstacles: Obstacles,
    bounds: Bounds,
    clearance: float = 0.0,
    wall_clearance: float = 0.0,
) -> BoolArray:
    """Whether one rectangle placed at many reference poses is inside the workspace and clear of every obstacle.

    Args:
        poses: ``(R, 3)`` reference poses.
        rect: The rectangle relative to each pose.
        obstacles: Obstacle boxes.
        bounds: The workspace.
        clearance: Gap required from obstacles, metres.
        wall_clearance: Gap required from the walls, metres.

    Returns:
        ``(R,)`` booleans.
    """
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    R = len(q)
    res = sweep(
        q, np.arange(R), R, (Attached.uniform(rect, clearance, R),), obstacles, bounds, wall_clearance=wall_clearance
    )
    return res.free()
