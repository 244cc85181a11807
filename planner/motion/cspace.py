"""Configuration-space lookup of the robot footprint among boxes in a workspace (DESIGN section 5.3).

For one world state (the box rectangles and the workspace), the robot's configuration space is tabulated on an
``(x, y)`` grid of the rear-axle position per heading bin, so that the collision status of a pose costs one array
lookup. Each cell of each heading bin is classified as

* ``FREE``: every pose in the cell and the heading bin is free with the world's clearance (so certainly free);
* ``HIT``: every pose in the cell and the bin penetrates a box or leaves the workspace by more than the
  penetration tolerance (so certainly in collision, with any clearance);
* ``UNKNOWN``: near a contact; the exact check (:meth:`ConfigurationSpace.exact_depth`) decides.

The tabulation is conservative by construction, not by sampling. For a box ``A`` and the footprint ``F(theta)``
(relative to the rear axle), the rear-axle positions in collision form the Minkowski sum ``A + (-F(theta))``, a
convex octagon whose edge normals are the box's and the footprint's (the separating axes). Within a heading bin the
footprint moves by at most ``delta = 2 rho sin(width / 4)`` (``rho``: the footprint's farthest corner from the rear
axle), so the octagon of the bin centre grown by ``delta`` (and by the cell's extent along each normal) contains
every octagon of the bin, and the octagon shrunk likewise is contained in all of them. The cells are filled by
rasterising these octagons row by row.

Clearance: a pose is free with clearance ``c`` when the footprint overlaps no box grown by ``c`` on every side
(:func:`grow_rects`) and stays inside the workspace shrunk by ``c``. Touching is not a collision: only penetration
deeper than the penetration tolerance is.

Size: the table has ``heading_bins x ny x nx`` one-byte cells over its ``region`` (default: the whole workspace;
poses outside it are ``UNKNOWN``, which the exact check decides), at most ``max_cells`` of them; a long
tabulation calls a ``deadline`` callable between its parts, which may raise to stop it (a planner's time budget).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relopush_env.geometry import BoolArray, Bounds, FloatArray, Rect, outside_depth, overlap_depth

Int8Array = NDArray[np.int8]

#: Cell classes of the lookup.
FREE, UNKNOWN, HIT = 1, 0, -1
#: Added to every margin of the tabulation so that floating-point rounding cannot make it optimistic, metres.
_ROUND = 1e-8
#: Default largest number of cells of a lookup (one byte each; the tabulation needs about three times as much).
MAX_CELLS = 200_000_000
#: Heading bins tabulated between two calls of the deadline.
_BIN_CHUNK = 8

#: Called between the parts of a long computation; raises to stop it (e.g. a planner's time budget).
Deadline = Callable[[], None]


def grid_count(extent: float, cell: float) -> int:
    """Cells of size ``cell`` that cover ``extent`` metres (at least one; a hair's overshoot adds none)."""
    return max(1, math.ceil(extent / cell - 1e-9))


def grow_rects(corners: ArrayLike, margin: float) -> FloatArray:
    """Rectangles grown by ``margin`` metres on every side (each corner moved out along both edge directions).

    Args:
        corners: Rectangle corners ``(n, 4, 2)`` in order around the rectangle (either orientation).
        margin: Growth, metres (0 returns a copy).

    Returns:
        Corners ``(n, 4, 2)``.
    """
    c = np.array(corners, dtype=float).reshape(-1, 4, 2)
    if margin == 0.0 or len(c) == 0:
        return c
    e1 = c[:, 1] - c[:, 0]
    e2 = c[:, 3] - c[:, 0]
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 /= np.linalg.norm(e2, axis=-1, keepdims=True)
    d = c - c.mean(axis=1, keepdims=True)
    s1 = np.sign(np.einsum("nkd,nd->nk", d, e1))[..., None]
    s2 = np.sign(np.einsum("nkd,nd->nk", d, e2))[..., None]
    return np.asarray(c + margin * (s1 * e1[:, None] + s2 * e2[:, None]))


def shrink_bounds(bounds: Bounds, margin: float) -> Bounds:
    """The workspace shrunk by ``margin`` metres on every side."""
    return Bounds(bounds.x_min + margin, bounds.y_min + margin, bounds.x_max - margin, bounds.y_max - margin)


def collision_depth(poses: ArrayLike, footprint: Rect, obstacles: ArrayLike, bounds: Bounds) -> FloatArray:
    """How deep the footprint at each pose penetrates a box or leaves the workspace, metres.

    Args:
        poses: Rear-axle poses ``(M, 3)``.
        footprint: The robot body relative to the rear axle.
        obstacles: Box corners ``(n, 4, 2)`` (possibly ``n = 0``).
        bounds: The workspace.

    Returns:
        ``(M,)``: the largest of the separating-axis penetration depths with the boxes and the distance by which a
        footprint corner is outside the bounds (<= 0: free, with touching allowed).
    """
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    robot = footprint.corners(p)  # (M, 4, 2)
    depth = outside_depth(robot[:, None], bounds) if len(p) else np.zeros(0)
    depth = np.asarray(depth).reshape(len(p))
    obs = np.asarray(obstacles, dtype=float).reshape(-1, 4, 2)
    if len(obs) and len(p):
        depth = np.maximum(depth, overlap_depth(robot[:, None], obs[None]).max(axis=1))
    return np.asarray(depth)


def _rect_axes(corners: FloatArray) -> tuple[FloatArray, FloatArray]:
    e1 = corners[:, 1] - corners[:, 0]
    e2 = corners[:, 3] - corners[:, 0]
    return (
        e1 / np.linalg.norm(e1, axis=-1, keepdims=True),
        e2 / np.linalg.norm(e2, axis=-1, keepdims=True),
    )


class ConfigurationSpace:
    """A conservative collision lookup for one world state (see the module docstring).

    Immutable after construction. Cells are indexed ``[bin, iy, ix]``: ``ix = floor((x - region.x_min) /
    resolution)``, ``bin = floor((yaw + pi) / (2 pi / heading_bins))``; poses outside the grid are ``UNKNOWN``.

    Attributes:
        bounds: The workspace.
        region: The part of the plane the grid covers (the workspace unless given).
        obstacles: Box corners ``(n, 4, 2)``.
        footprint: The robot body relative to the rear axle.
        resolution: Cell size, metres.
        heading_bins: Number of heading bins over the full turn.
        clearance: Clearance of the ``FREE`` class, metres.
        penetration_tol: Penetration (metres) below which an overlap is contact, not collision.
        shape: ``(heading_bins, ny, nx)``.
        build_time_s: Wall time the tabulation took, seconds.
    """

    def __init__(
        self,
        bounds: Bounds,
        obstacles: ArrayLike,
        footprint: Rect,
        *,
        resolution: float = 0.02,
        heading_bins: int = 72,
        clearance: float = 0.0,
        penetration_tol: float = 1e-6,
        region: Bounds | None = None,
        max_cells: int = MAX_CELLS,
        deadline: Deadline | None = None,
    ) -> None:
        """Tabulate the lookup (see the class docstring).

        Args:
            bounds: The workspace (its walls are obstacles).
            obstacles: Box corners ``(n, 4, 2)``.
            footprint: The robot body relative to the rear axle.
            resolution: Cell size, metres.
            heading_bins: Number of heading bins over the full turn.
            clearance: Clearance of the ``FREE`` class, metres.
            penetration_tol: Penetration below which an overlap is contact, metres.
            region: The part of the plane to tabulate (default: the workspace); poses outside it are ``UNKNOWN``.
            max_cells: Largest number of cells allowed.
            deadline: Called between the parts of the tabulation; may raise to stop it.

        Raises:
            ValueError: A bad setting, or more than ``max_cells`` cells.
        """
        t0 = time.perf_counter()
        if not resolution > 0.0:
            raise ValueError(f"resolution must be > 0 m, got {resolution!r}")
        if heading_bins < 1:
            raise ValueError(f"heading_bins must be >= 1, got {heading_bins!r}")
        if not (clearance >= 0.0 and penetration_tol >= 0.0):
            raise ValueError(f"clearance and penetration_tol must be >= 0, got {clearance!r}, {penetration_tol!r}")
        self.bounds = Bounds(*(float(v) for v in bounds))
        self.region = self.bounds if region is None else Bounds(*(float(v) for v in region))
        reg = self.region
        if not (reg.x_max > reg.x_min and reg.y_max > reg.y_min and all(math.isfinite(v) for v in reg)):
            raise ValueError(f"region must be a finite non-empty rectangle, got {tuple(reg)!r}")
        cells = (
            heading_bins * grid_count(reg.x_max - reg.x_min, resolution) * grid_count(reg.y_max - reg.y_min, resolution)
        )
        if cells > max_cells:
            raise ValueError(
                f"a configuration-space lookup of {reg.x_max - reg.x_min:g} x {reg.y_max - reg.y_min:g} m at"
                f" {resolution:g} m and {heading_bins} headings has {cells} cells, more than max_cells={max_cells}"
            )
        obs = np.array(obstacles, dtype=float).reshape(-1, 4, 2)
        obs.setflags(write=False)
        self.obstacles: FloatArray = obs
        grown = grow_rects(obs, clearance)
        grown.setflags(write=False)
        self._grown: FloatArray = grown
        # Box centres, unit edge directions and half extents, for the closed-form exact check.
        self._box_centre = obs.mean(axis=1)
        e1, e2 = obs[:, 1] - obs[:, 0], obs[:, 3] - obs[:, 0]
        n1, n2 = np.linalg.norm(e1, axis=-1), np.linalg.norm(e2, axis=-1)
        self._box_half = 0.5 * np.stack([n1, n2], axis=-1)
        self._box_e1 = e1 / n1[:, None]
        self._box_e2 = e2 / n2[:, None]
        self.footprint = footprint
        self.resolution = float(resolution)
        self.heading_bins = int(heading_bins)
        self.clearance = float(clearance)
        self.penetration_tol = float(penetration_tol)
        self._nx = grid_count(reg.x_max - reg.x_min, self.resolution)
        self._ny = grid_count(reg.y_max - reg.y_min, self.resolution)
        self.shape = (self.heading_bins, self._ny, self._nx)
        self._bin_width = 2.0 * math.pi / self.heading_bins
        status = self._tabulate(deadline).reshape(self.shape)
        # Stored with a border of UNKNOWN cells around (x, y), so that a lookup only clips its indices.
        padded = np.zeros((self.heading_bins, self._ny + 2, self._nx + 2), dtype=np.int8)
        padded[:, 1:-1, 1:-1] = status
        padded.setflags(write=False)
        self._padded: Int8Array = padded.reshape(-1)
        # Cell coordinates of a pose: poses * scale + shift, then (x, y) clipped into the border and the bin wrapped.
        inv, inv_b = 1.0 / self.resolution, 1.0 / self._bin_width
        self._scale = np.array([inv, inv, inv_b])
        self._shift = np.array([1.0 - reg.x_min * inv, 1.0 - reg.y_min * inv, math.pi * inv_b])
        self._upper = np.array([self._nx + 1.0, self._ny + 1.0, self.heading_bins - 1e-9])
        self._strides = np.array([1, self._nx + 2, (self._nx + 2) * (self._ny + 2)], dtype=np.intp)
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ queries

    @property
    def grown_obstacles(self) -> FloatArray:
        """Box corners ``(n, 4, 2)`` grown by the clearance (what ``FREE`` keeps clear of)."""
        return self._grown

    @property
    def status(self) -> Int8Array:
        """The classes ``(heading_bins, ny, nx)`` (read-only)."""
        return self._padded.reshape(self.heading_bins, self._ny + 2, self._nx + 2)[:, 1:-1, 1:-1]

    def classify(self, poses: ArrayLike) -> Int8Array:
        """Classes (``FREE``, ``UNKNOWN``, ``HIT``) of poses ``(M, 3)``: one lookup each."""
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        f = p * self._scale + self._shift
        f[:, 2] %= self.heading_bins  # any yaw
        # Off-grid positions clip into the UNKNOWN border (truncation equals floor for the non-negative values).
        np.clip(f, 0.0, self._upper, out=f)
        out: Int8Array = self._padded[f.astype(np.intp) @ self._strides]
        return out

    def lookup_free(self, poses: ArrayLike) -> BoolArray:
        """Poses ``(M, 3)`` the lookup guarantees free with the clearance (conservative: may miss free poses)."""
        return np.asarray(self.classify(poses) == FREE)

    def exact_depth(self, poses: ArrayLike, relaxed: ArrayLike | None = None) -> FloatArray:
        """Exact separating-axis collision depth with the clearance, metres.

        The same quantity as :func:`collision_depth` of the footprint against the boxes grown by the clearance
        in the workspace shrunk by it, in closed form for rectangles with the boxes' projections precomputed
        (this is the search's inner loop).

        Args:
            poses: Rear-axle poses ``(M, 3)``.
            relaxed: Optional ``(M,)`` booleans: those poses are checked with zero clearance (contact allowed),
                the others with the lookup's clearance.

        Returns:
            ``(M,)``; a pose is free when its depth is at most ``penetration_tol``.
        """
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        cl = np.full(len(p), self.clearance)
        if relaxed is not None:
            cl[np.asarray(relaxed, dtype=bool).reshape(-1)] = 0.0
        f = self.footprint
        hl, hw = 0.5 * f.length, 0.5 * f.width
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        rx, ry = p[:, 0] + f.offset * c, p[:, 1] + f.offset * s  # footprint centres
        ex, ey = hl * np.abs(c) + hw * np.abs(s), hl * np.abs(s) + hw * np.abs(c)  # half extents along x, y
        b = self.bounds
        depth = np.maximum(
            np.maximum(b.x_min - (rx - ex), rx + ex - b.x_max), np.maximum(b.y_min - (ry - ey), ry + ey - b.y_max)
        )
        depth += cl
        if len(self._box_centre):
            bc, e1, e2 = self._box_centre, self._box_e1, self._box_e2
            h1 = self._box_half[:, 0][None] + cl[:, None]  # (M, n): box half extents grown by the clearance
            h2 = self._box_half[:, 1][None] + cl[:, None]
            dx, dy = bc[:, 0][None] - rx[:, None], bc[:, 1][None] - ry[:, None]
            cu, su = c[:, None], s[:, None]
            a = np.abs(cu * e1[:, 0] + su * e1[:, 1])  # |u.e1| = |v.e2|
            bb = np.abs(cu * e2[:, 0] + su * e2[:, 1])  # |u.e2| = |v.e1|
            over_u = hl + h1 * a + h2 * bb - np.abs(dx * cu + dy * su)
            over_v = hw + h1 * bb + h2 * a - np.abs(dy * cu - dx * su)
            over_1 = h1 + hl * a + hw * bb - np.abs(dx * e1[:, 0] + dy * e1[:, 1])
            over_2 = h2 + hl * bb + hw * a - np.abs(dx * e2[:, 0] + dy * e2[:, 1])
            pen = np.minimum(np.minimum(over_u, over_v), np.minimum(over_1, over_2))
            depth = np.maximum(depth, pen.max(axis=1))
        return np.asarray(depth)

    def exact_free(self, poses: ArrayLike, relaxed: ArrayLike | None = None) -> BoolArray:
        """Exact check of poses ``(M, 3)`` with the clearance (zero clearance where ``relaxed``)."""
        return np.asarray(self.exact_depth(poses, relaxed) <= self.penetration_tol)

    def is_free(self, poses: ArrayLike, relaxed: ArrayLike | None = None) -> BoolArray:
        """Lookup first, the exact check only for ``UNKNOWN`` poses; identical to :meth:`exact_free` in result."""
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        cls = self.classify(p)
        free = cls == FREE
        unknown = np.flatnonzero(cls == UNKNOWN)
        if len(unknown):
            rel = None if relaxed is None else np.asarray(relaxed, dtype=bool).reshape(-1)[unknown]
            free[unknown] = self.exact_free(p[unknown], rel)
        return np.asarray(free)

    # ------------------------------------------------------------------ tabulation

    def _tabulate(self, deadline: Deadline | None) -> Int8Array:
        res, nb, nx, ny = self.resolution, self.heading_bins, self._nx, self._ny
        half = 0.5 * res
        theta = -math.pi + (np.arange(nb) + 0.5) * self._bin_width  # bin centres
        local = self.footprint.local_corners()
        rho = float(np.linalg.norm(local, axis=1).max())
        delta = 2.0 * rho * math.sin(0.25 * self._bin_width)  # footprint motion within a bin

        # Footprint at the bin centres: corners (B, 4, 2), heading axes u and normal axes v (B, 2).
        c, s = np.cos(theta), np.sin(theta)
        u = np.stack([c, s], axis=-1)
        v = np.stack([-s, c], axis=-1)
        foot = np.stack(
            [c[:, None] * local[:, 0] - s[:, None] * local[:, 1], s[:, None] * local[:, 0] + c[:, None] * local[:, 1]],
            axis=-1,
        )

        # Walls first: the footprint's extent along x and y at each bin centre, moved by at most delta in the bin.
        xs = self.region.x_min + (np.arange(nx) + 0.5) * res
        ys = self.region.y_min + (np.arange(ny) + 0.5) * res
        lo_x, hi_x = foot[:, :, 0].min(axis=1), foot[:, :, 0].max(axis=1)
        lo_y, hi_y = foot[:, :, 1].min(axis=1), foot[:, :, 1].max(axis=1)
        m = delta + half + _ROUND
        inner = shrink_bounds(self.bounds, self.clearance)
        fx = (xs[None] + lo_x[:, None] - m >= inner.x_min) & (xs[None] + hi_x[:, None] + m <= inner.x_max)
        fy = (ys[None] + lo_y[:, None] - m >= inner.y_min) & (ys[None] + hi_y[:, None] + m <= inner.y_max)
        t = self.penetration_tol + m
        b = self.bounds
        hx = (xs[None] + lo_x[:, None] + t < b.x_min) | (xs[None] + hi_x[:, None] - t > b.x_max)
        hy = (ys[None] + lo_y[:, None] + t < b.y_min) | (ys[None] + hi_y[:, None] - t > b.y_max)
        # FREE = 1, UNKNOWN = 0, HIT = -1 (a wall-free cell cannot be a wall-hit cell); a few bins at a time.
        status: Int8Array = np.empty((nb, ny, nx), dtype=np.int8)
        for b0 in range(0, nb, _BIN_CHUNK):
            b1 = min(b0 + _BIN_CHUNK, nb)
            wall_free = (fy[b0:b1, :, None] & fx[b0:b1, None, :]).view(np.int8)
            wall_hit = (hy[b0:b1, :, None] | hx[b0:b1, None, :]).view(np.int8)
            np.subtract(wall_free, wall_hit, out=status[b0:b1])
            if deadline is not None:
                deadline()
        if len(self.obstacles):
            self._rasterise(status, foot, u, v, delta, deadline)
        return status.reshape(-1)

    def _rasterise(
        self, status: Int8Array, foot: FloatArray, u: FloatArray, v: FloatArray, delta: float, deadline: Deadline | None
    ) -> None:
        """Lower (in place) the classes of the cells whose centres lie in the octagons ``box + (-footprint)``.

        Two octagons per box and bin: the grown box's, pushed out along each of its normals ``n`` by ``delta`` plus
        the cell's half extent along ``n`` (a cell outside every such octagon is free everywhere in it and in the
        bin; a cell inside becomes at most ``UNKNOWN``), and the box's, pulled in by ``delta * (|n.u| + |n.v|)``
        (the support loss of the footprint eroded by ``delta``), the cell's half extent and the penetration
        tolerance (a cell inside is in collision everywhere in it and in the bin: ``HIT``).
        """
        res, nb, nx, ny = self.resolution, self.heading_bins, self._nx, self._ny
        half = 0.5 * res
        boxes = self.obstacles
        n_box = len(boxes)
        centre = boxes.mean(axis=1)  # (n, 2); coordinates below are relative to it
        e1, e2 = _rect_axes(boxes)  # (n, 2)
        # One normal per pair of opposite separating axes (n, B, 4, 2): the box's two and the footprint's two.
        normals = np.concatenate(
            [
                np.broadcast_to(np.stack([e1, e2], axis=1)[:, None], (n_box, nb, 2, 2)),
                np.broadcast_to(np.stack([u, v], axis=1)[None], (n_box, nb, 2, 2)),
            ],
            axis=2,
        )
        # Make every representative point to +x (so dividing by its x component keeps the inequality's sense).
        normals = np.where(normals[..., :1] < 0.0, -normals, normals)
        # Supports of box + (-footprint) along +n and -n: h_A(n) + h_{-F}(n) = max_k n.a_k + max_j (-n).f_j.
        pa = np.einsum("nbkd,ncd->nbkc", normals, self._grown - centre[:, None])
        pb = np.einsum("nbkd,ncd->nbkc", normals, boxes - centre[:, None])
        pf = np.einsum("nbkd,bcd->nbkc", normals, foot)
        fp, fm = (-pf).max(axis=-1), pf.max(axis=-1)  # h_{-F}(n), h_{-F}(-n)
        cell = half * (np.abs(normals[..., 0]) + np.abs(normals[..., 1]))
        loss = np.abs(np.einsum("nbkd,bd->nbk", normals, u)) + np.abs(np.einsum("nbkd,bd->nbk", normals, v))
        grow = delta + cell + _ROUND
        pull = delta * loss + cell + self.penetration_tol + _ROUND
        h_plus = np.stack([pa.max(axis=-1) + fp + grow, pb.max(axis=-1) + fp - pull])  # (2, n, B, 4)
        h_minus = np.stack([(-pa).max(axis=-1) + fm + grow, (-pb).max(axis=-1) + fm - pull])

        # Row by row the octagon is an interval of x: for each pair, -h_minus <= n.p <= h_plus.
        nxs = np.maximum(normals[..., 0], 1e-9)  # an exactly vertical normal becomes a 1e-9 tilt (1e-9 m at 1 m)
        slope = normals[..., 1] / nxs
        a_up, a_lo = h_plus / nxs, -h_minus / nxs

        # A square window of cells around each box that contains its octagons in every bin.
        reach = float(np.linalg.norm(self._grown - centre[:, None], axis=-1).max())
        reach += float(np.linalg.norm(foot, axis=-1).max()) + delta + res
        w = math.floor(2.0 * reach / res) + 2
        reg = self.region
        ox = np.ceil((centre[:, 0] - reach - reg.x_min) / res - 0.5).astype(int)  # window origins, cells
        oy = np.ceil((centre[:, 1] - reach - reg.y_min) / res - 0.5).astype(int)
        offs = np.arange(w)
        yrel = reg.y_min + (oy[:, None] + offs[None] + 0.5) * res - centre[:, 1:2]  # (n, W) row centres
        y4 = yrel[None, :, None, :]  # (1, n, 1, W)
        xr = np.full((2, n_box, nb, w), np.inf)
        xl = np.full((2, n_box, nb, w), -np.inf)
        for k in range(4):
            sk = slope[None, :, :, k, None] * y4
            np.minimum(xr, a_up[..., k, None] - sk, out=xr)
            np.maximum(xl, a_lo[..., k, None] - sk, out=xl)
        # Columns (window-relative) of the first and last cell centre inside each row's interval.
        base = (centre[:, 0] - reg.x_min) / res - 0.5 - ox  # (n,)
        lim = float(w + 1)
        c0 = np.ceil(np.clip(xl / res + base[None, :, None, None], -1.0, lim)).astype(np.intp)
        c1 = np.floor(np.clip(xr / res + base[None, :, None, None], -1.0, lim)).astype(np.intp)
        table = _row_masks(w)
        lo = np.clip(c0, 0, w)
        hi = np.clip(c1, -1, w - 1) + 1
        # Class bound per window cell: 1 outside the outer octagon, 0 inside it, -1 inside the inner one.
        cap = 1 - table[lo[0], hi[0]] - table[lo[1], hi[1]]  # (n, B, W rows, W cols)
        for k in range(n_box):
            x0, y0 = max(ox[k], 0), max(oy[k], 0)
            x1, y1 = min(ox[k] + w, nx), min(oy[k] + w, ny)
            if x0 >= x1 or y0 >= y1:
                continue
            win = status[:, y0:y1, x0:x1]
            np.minimum(win, cap[k, :, y0 - oy[k] : y1 - oy[k], x0 - ox[k] : x1 - ox[k]], out=win)
            if deadline is not None:
                deadline()


@functools.cache
def _row_masks(w: int) -> Int8Array:
    """``table[a, b, c] = 1`` where ``a <= c < b`` (``0 <= a, b <= w``): the cells of a row interval, as int8."""
    c = np.arange(w)
    a = np.arange(w + 1)[:, None, None]
    b = np.arange(w + 1)[None, :, None]
    table = ((c >= a) & (c < b)).astype(np.int8)
    table.setflags(write=False)
    return table
