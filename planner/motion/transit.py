"""Transit planning: the robot driving without a box, forward and reverse (DESIGN sections 3 and 5.3).

Hybrid A* over ``(x, y, yaw)``: from each expanded pose, arcs at a few curvatures in ``[-1/r_free, 1/r_free]``,
forward and in reverse, of two lengths (a long one makes progress, a short one fits tight manoeuvres); the continuous
pose of the cheapest node per ``(x, y, yaw)`` cell is kept. Costs favour driving forward: reverse length is
multiplied by ``reverse_penalty`` and every direction switch adds ``switch_penalty`` metres. A Reeds-Shepp analytic
expansion toward the goal, and toward approach poses from which a short forward run (straight or an arc at
``r_free``) ends at the goal, is tried regularly; the first collision-free one ends the search. The search order
weights the heuristic (``heuristic_weight``), which trades path length for far fewer expansions; paths are
feasible, not optimal. A query that the search from the start cannot end within ``forward_expansions`` is handed to
a search from the goal back to the start, of the time-reversed car, with the rest of the budget.

The heuristic is the larger of two lower bounds of the remaining path length:

* the obstacle-free Reeds-Shepp length at ``r_free`` (:mod:`planner.motion.reeds_shepp`), and
* a 2-D grid distance to the goal of a reference point ``a`` metres ahead of the rear axle, computed for this goal
  by a breadth-first wavefront (scipy) and cached per world and goal cell. The point is the one nearest the rear
  axle about which a disc of the robot's half width fits inside the footprint (``a = 0.0225`` m for the mushr car),
  so a collision-free pose keeps it at least the half width from every box and wall; the grid blocks only cells
  entirely within that distance of a box or wall (gaps narrower than the car are closed). Sampling any feasible
  path of the point every ``h`` metres (the cell size) visits free cells that are king-move neighbours, so a path of
  length ``L_a`` gives ``D <= L_a / h + 1`` moves. The point moves at most ``sqrt(1 + (a / r_free)^2)`` times as far
  as the rear axle (it is ``a`` ahead and the heading turns at most ``1 / r_free`` per metre), so
  ``h * (D - 1) / sqrt(1 + (a / r_free)^2)`` never exceeds the remaining rear-axle length.

Collision checks go through the world's configuration-space lookup (:mod:`planner.motion.cspace`); poses it
cannot decide are checked exactly with separating axes, and every returned path is re-checked exactly at every
sample.

Clearance: away from the start and the goal the footprint must keep ``clearance`` from boxes and walls; within
``contact_zone`` metres (rear-axle distance) of the start or the goal only penetration counts, because the start is
often a contact pose (bumper touching a box) and the goal a pre-push pose 1 cm from a box face.

Size: both grids cover the world's *planning region*, not necessarily the whole workspace (in a room of 100 m
the boxes' neighbourhood is what matters): :func:`planning_region` is the workspace within ``region_margin`` of
the boxes, their goals and the robot, and the search keeps the robot's reference point in it (its walls are still
the workspace's). A region whose lookup would exceed ``max_grid_cells`` is tabulated with proportionally coarser
cells (the lookup stays conservative and the heuristic admissible at any cell size; only more poses go to the
exact check), so the memory of a world is bounded whatever the room. Its construction and each query call an
optional ``deadline`` between their parts (a planner's time budget: it raises to stop them).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Generator
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from planner.motion.cspace import (
    FREE,
    HIT,
    UNKNOWN,
    ConfigurationSpace,
    Deadline,
    collision_depth,
    grid_count,
    grow_rects,
    shrink_bounds,
)
from planner.motion.dubins import poses_at
from planner.motion.dubins import shortest as dubins_shortest
from planner.motion.dubins import shortest_length as dubins_length
from planner.motion.reeds_shepp import IntArray, ReedsSheppBatch, reeds_shepp_batch, reeds_shepp_lengths, sample_batch
from relopush_env.config import check_fields, check_range
from relopush_env.errors import ConfigError
from relopush_env.geometry import MAX_SAMPLE_SPACING, BoolArray, Bounds, FloatArray, wrap_angle
from relopush_env.robot import RobotSpec

#: Least cell budget of a world (a few cells per heading bin in each direction).
MIN_GRID_CELLS = 100_000
#: The heuristic's 2-D grid gets at most this fraction of the cell budget (its cells cost about 100 times more).
HEURISTIC_SHARE = 0.01


@dataclass(frozen=True)
class TransitConfig:
    """Settings of the transit planner. Lengths in metres, times in seconds.

    Attributes:
        resolution: Cell size of the search's duplicate detection in x and y, m.
        heading_bins: Number of heading cells of the search over the full turn.
        primitive_length: Arc length of the motion primitives, m (more than a cell diagonal, so that children leave
            their parent's cell).
        short_primitive_length: Arc length of a second, shorter set of primitives for tight manoeuvres, m (0: none).
        steering_samples: Number of curvatures per direction, evenly spaced in ``[-1/r_free, 1/r_free]``
            (odd, so that straight motion is one of them).
        sample_step: Largest arc length between collision-checked (and returned) path samples, m (<= 0.05, the
            Plan contract). Finer than the contract: near a contact pose only penetration counts, and a turning
            body sweeps its corners between samples (at 5 cm, up to about 9 mm into the box it touches).
        reverse_penalty: Cost per metre of reverse driving, relative to forward (>= 1).
        switch_penalty: Cost of each change between forward and reverse, m (>= 0).
        heuristic_weight: Factor on the heuristic in the search order (1: plain A*; larger: greedier, far fewer
            expansions, somewhat longer paths).
        analytic_period: A Reeds-Shepp expansion toward the goal is tried every this many expansions.
        analytic_near: ... and at every expansion whose Reeds-Shepp distance to the goal is below this, m.
        approach_lengths: Arc lengths before the goal of approach poses that analytic expansions also aim at,
            finishing with a forward run into the goal, m.
        approach_turns: Whether that run may also be a left or right arc at ``r_free`` (else straight only).
        max_expansions: Expansion budget of one query.
        time_limit_s: Wall-time budget of one query, s: a safety net far above what the expansion budget takes, so
            that the expansion budget binds and results do not depend on the machine's load.
        clearance: Gap kept from boxes and walls away from the start and the goal, m.
        contact_zone: Rear-axle distance from the start or the goal within which only penetration counts, m.
        penetration_tol: Overlap depth below which footprints touch rather than collide, m.
        cspace_resolution: Cell size of the configuration-space lookup, m.
        cspace_heading_bins: Heading bins of the configuration-space lookup.
        heuristic_resolution: Cell size of the 2-D grid distance of the heuristic, m.
        waypoint_shots: Before searching, try two Reeds-Shepp shots through each of a set of free waypoints
            around the start and the goal (and the direct shot); the shortest free one is the path.
        waypoint_spacing: Spacing of the waypoint positions, m.
        waypoint_radius: Least radius of the disc of waypoints about the start-goal midpoint, m (it grows to
            three quarters of the start-goal distance).
        waypoint_headings: Headings per waypoint position.
        waypoint_checks: Shortest waypoint shots checked for collisions before falling back to the search.
        reverse: Whether the robot may reverse. Without reverse (pushing a box, the MP-only baseline) the
            primitives go forward only and the analytic shots and the heuristic use Dubins paths.
        forward_expansions: With reverse, the search from the start gets this part of ``max_expansions``; when
            it finds no path in it, the search from the goal back to the start gets the rest (``max_expansions``
            or more: the search from the start only).
        region_margin: The planning region reaches this far beyond the boxes, their goals and the robot, m
            (:func:`planning_region`). A room whose sides are at most this long is always covered whole, so the
            default (6 m) leaves every published and generated family's plans as they were.
        max_grid_cells: Most cells of a world's configuration-space lookup (``x * y * heading``, one byte each);
            a larger region is tabulated with coarser cells, and the heuristic grid is kept to a hundredth of it.
    """

    resolution: float = 0.1
    heading_bins: int = 72
    primitive_length: float = 0.3
    short_primitive_length: float = 0.12
    steering_samples: int = 3
    sample_step: float = 0.02
    reverse_penalty: float = 1.5
    switch_penalty: float = 0.5
    heuristic_weight: float = 3.0
    analytic_period: int = 5
    analytic_near: float = 0.5
    approach_lengths: tuple[float, ...] = (0.1, 0.3, 0.6)
    approach_turns: bool = True
    max_expansions: int = 1500
    time_limit_s: float = 30.0
    clearance: float = 0.01
    contact_zone: float = 0.2
    penetration_tol: float = 1e-6
    cspace_resolution: float = 0.02
    cspace_heading_bins: int = 72
    heuristic_resolution: float = 0.05
    waypoint_shots: bool = True
    waypoint_spacing: float = 0.3
    waypoint_radius: float = 1.2
    waypoint_headings: int = 8
    waypoint_checks: int = 64
    reverse: bool = True
    forward_expansions: int = 200
    region_margin: float = 6.0
    max_grid_cells: int = 20_000_000

    def __post_init__(self) -> None:
        owner = "transit"
        check_fields(self, owner, ("resolution", "primitive_length", "time_limit_s", "cspace_resolution",
                                   "heuristic_resolution", "waypoint_spacing", "waypoint_radius"), 0.0,
                     open_low=True)  # fmt: skip
        check_range(owner, "sample_step", self.sample_step, 0.0, MAX_SAMPLE_SPACING, open_low=True)
        check_fields(self, owner, ("short_primitive_length", "switch_penalty", "analytic_near", "clearance",
                                   "contact_zone", "penetration_tol", "region_margin"), 0.0)  # fmt: skip
        check_fields(self, owner, ("reverse_penalty", "heuristic_weight"), 1.0)
        check_fields(self, owner, ("heading_bins", "analytic_period", "max_expansions", "forward_expansions",
                                   "cspace_heading_bins", "waypoint_headings", "waypoint_checks",
                                   "steering_samples"), 1, integer=True)  # fmt: skip
        check_range(owner, "max_grid_cells", self.max_grid_cells, MIN_GRID_CELLS, integer=True)
        for key in ("reverse", "waypoint_shots", "approach_turns"):
            if not isinstance(getattr(self, key), bool):
                raise ConfigError(f"{owner}: {key} must be true or false, got {getattr(self, key)!r}")
        if self.steering_samples % 2 == 0:
            raise ConfigError(f"{owner}: steering_samples must be odd, got {self.steering_samples!r}")
        if self.primitive_length <= math.sqrt(2.0) * self.resolution:
            raise ConfigError(
                f"{owner}: primitive_length must exceed the cell diagonal sqrt(2) * resolution ="
                f" {math.sqrt(2.0) * self.resolution:.4f} m, got {self.primitive_length!r}"
            )
        if self.short_primitive_length >= self.primitive_length:
            raise ConfigError(
                f"{owner}: short_primitive_length must be 0 or shorter than primitive_length"
                f" ({self.primitive_length!r} m), got {self.short_primitive_length!r}"
            )
        lengths = tuple(self.approach_lengths)
        for i, a in enumerate(lengths):
            check_range(owner, f"approach_lengths[{i}]", a, 0.0, open_low=True)
        object.__setattr__(self, "approach_lengths", tuple(float(a) for a in lengths))


@dataclass(frozen=True)
class _ForwardBatch:
    """Dubins shots (forward only) in the shape the search uses for Reeds-Shepp batches."""

    starts: FloatArray
    goals: FloatArray
    radius: float
    lengths: FloatArray
    words: IntArray
    params: FloatArray

    def __len__(self) -> int:
        return len(self.lengths)


ShotBatch = ReedsSheppBatch | _ForwardBatch


def _shot_lengths(reverse: bool, starts: FloatArray, goals: FloatArray, r: float) -> FloatArray:
    """Obstacle-free shortest lengths: Reeds-Shepp with reverse, Dubins without."""
    return reeds_shepp_lengths(starts, goals, r) if reverse else dubins_length(starts, goals, r)


def _shot_batch(reverse: bool, starts: FloatArray, goals: FloatArray, r: float) -> ShotBatch:
    if reverse:
        return reeds_shepp_batch(starts, goals, r)
    best = dubins_shortest(starts, goals, r)
    return _ForwardBatch(np.asarray(starts), np.asarray(goals), r, best.lengths, best.words, best.params)


def _shot_samples(batch: ShotBatch, indices: ArrayLike, step: float) -> tuple[FloatArray, IntArray]:
    """Rows ``[x, y, yaw, dir]`` of several shots one after the other and where each starts (``(n + 1,)``)."""
    if isinstance(batch, ReedsSheppBatch):
        return sample_batch(batch, indices, step)
    idx = np.asarray(indices, dtype=np.intp).reshape(-1)
    lengths = batch.lengths[idx]
    counts = np.ceil(lengths / step - 1e-9).astype(np.intp) + 1
    owner = np.repeat(np.arange(len(idx)), counts)
    first = np.cumsum(counts) - counts
    arc = np.minimum((np.arange(len(owner)) - first[owner]) * step, lengths[owner])
    rows = idx[owner]
    poses = poses_at(batch.starts[rows], batch.words[rows], batch.params[rows], batch.radius, arc[:, None])[:, 0]
    ends = first + counts - 1
    poses[first] = batch.starts[idx]
    poses[ends] = batch.goals[idx]
    poses[:, 2] = wrap_angle(poses[:, 2])
    out = np.column_stack([poses, np.ones(len(poses))])
    return out, np.concatenate([first, [len(owner)]]).astype(np.intp)


@dataclass(frozen=True)
class TransitResult:
    """The answer to one transit query.

    Attributes:
        path: ``(M, 4)`` rows ``[x, y, yaw, dir]`` (``dir`` +1 forward, -1 reverse: the direction of travel from
            the previous row to this one; row 0 repeats the first motion's), at most ``sample_step`` apart, row 0
            exactly the start and the last row exactly the goal; ``None`` on failure.
        length_m: Arc length of the path, metres (0 on failure).
        n_expanded: Search nodes expanded.
        reason: Why the query failed (``None`` on success).
        time_s: Wall time of the query, seconds.
    """

    path: FloatArray | None
    length_m: float
    n_expanded: int
    reason: str | None
    time_s: float

    @property
    def success(self) -> bool:
        """Whether a path was found."""
        return self.path is not None


@dataclass(frozen=True)
class _Primitives:
    """The motion primitives in the local frame of the pose they start from."""

    direction: FloatArray  # (P,) +1 / -1
    length: FloatArray  # (P,) arc length of each, m
    offsets: FloatArray  # (P, S, 3) sample poses along each primitive, padded with its end pose
    n_samples: tuple[int, ...]  # (P,) real samples of each (the last is the end pose)


def _make_primitives(r: float, config: TransitConfig) -> _Primitives:
    kappa = np.linspace(-1.0 / r, 1.0 / r, config.steering_samples)
    lengths = [config.primitive_length]
    if config.short_primitive_length > 0.0:
        lengths.append(config.short_primitive_length)
    n_max = max(1, math.ceil(config.primitive_length / config.sample_step - 1e-9))
    dirs, lens, offs, counts = [], [], [], []
    for length in lengths:
        n_s = max(1, math.ceil(length / config.sample_step - 1e-9))
        s = length * np.arange(1, n_s + 1) / n_s
        s = np.concatenate([s, np.full(n_max - n_s, length)])
        for d in (1.0, -1.0) if config.reverse else (1.0,):
            for k in kappa:
                ss = d * s
                if abs(k) < 1e-12:
                    o = np.stack([ss, np.zeros_like(ss), np.zeros_like(ss)], axis=-1)
                else:
                    o = np.stack([np.sin(k * ss) / k, (1.0 - np.cos(k * ss)) / k, wrap_angle(k * ss)], axis=-1)
                dirs.append(d)
                lens.append(length)
                offs.append(o)
                counts.append(n_s)
    offsets = np.array(offs)
    offsets.setflags(write=False)
    return _Primitives(np.array(dirs), np.array(lens), offsets, tuple(counts))


def _compose(pose: tuple[float, float, float], offsets: FloatArray) -> FloatArray:
    """Local poses ``(..., 3)`` placed at ``pose`` (the same arithmetic in search and in path assembly)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    out: FloatArray = offsets @ rot
    out += pose
    out[..., 2] = wrap_angle(out[..., 2])
    return out


@dataclass(frozen=True)
class _Grid2D:
    """The grid of the 2-D heuristic's reference point (blocked cells lie entirely in forbidden space)."""

    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]  # (ny, nx)
    node: NDArray[np.int64] = field(repr=False)  # (ny * nx,) graph node of each flat cell, -1 where blocked
    cells: NDArray[np.int64] = field(repr=False)  # flat cell of each graph node
    graph: object = field(repr=False)  # scipy CSR adjacency of king moves between free cells
    ahead: float  # the reference point is this far ahead of the rear axle, m
    scale: float  # metres of rear-axle path per king move, at least (cell / sqrt(1 + (ahead / r)^2))


def planning_region(bounds: Bounds, points: ArrayLike, margin: float) -> Bounds:
    """The part of the workspace within ``margin`` metres (along x and y) of the bounding box of ``points``.

    Transits are planned there (see the module docstring): in the published rooms it is the whole room; in a
    large one, the neighbourhood of what the robot must reach.

    Args:
        bounds: The workspace.
        points: Positions ``(k, 2)``, or poses ``(k, 3)``, that the robot must reach: boxes, goals, the robot.
        margin: Metres beyond their bounding box.

    Returns:
        The region, inside ``bounds`` (the whole workspace when there are no points inside it).
    """
    p = np.asarray(points, dtype=float)
    p = p.reshape(-1, p.shape[-1]) if p.ndim else p.reshape(0, 2)
    ws = Bounds(*(float(v) for v in bounds))
    if len(p) == 0:
        return ws
    lo, hi = p[:, :2].min(axis=0) - margin, p[:, :2].max(axis=0) + margin
    x0, x1 = max(ws.x_min, float(lo[0])), min(ws.x_max, float(hi[0]))
    y0, y1 = max(ws.y_min, float(lo[1])), min(ws.y_max, float(hi[1]))
    if not (x1 > x0 and y1 > y0):
        return ws
    return Bounds(x0, y0, x1, y1)


def _cell_within_budget(width: float, height: float, cell: float, per_cell: int, budget: float) -> float:
    """The least cell size >= ``cell`` (metres) at which the grid over ``width x height`` has <= ``budget`` cells.

    ``per_cell`` counts the cells stacked on each (x, y) cell (the lookup's heading bins).
    """

    def count(c: float) -> int:
        return per_cell * grid_count(width, c) * grid_count(height, c)

    if count(cell) <= budget:
        return cell
    c = max(cell, math.sqrt(per_cell * width * height / budget))
    while count(c) > budget:
        c *= 1.01
    return c


class TransitWorld:
    """One world state for transit queries: workspace, boxes as obstacles, robot, settings. Immutable.

    Construction tabulates the configuration-space lookup and the heuristic's blocked grid (``build_time_s``)
    over the planning region; grid distances to goals are computed on demand and cached per goal cell.

    Args:
        bounds: The workspace.
        obstacles: Box corners ``(n, 4, 2)`` (``n`` may be 0).
        spec: The robot (``r_free`` and ``footprint`` are used).
        config: Planner settings.
        region: Where transits are planned (:func:`planning_region`; default: the whole workspace), clipped to
            the workspace.
        deadline: Called between the parts of the construction; may raise to stop it (a planner's time budget).

    Attributes:
        region: The planning region; both grids cover it, and the search keeps the robot in it.
        cspace: The configuration-space lookup; its ``resolution`` is the configured ``cspace_resolution``, or
            coarser where the region would need more than ``max_grid_cells`` cells.
    """

    def __init__(
        self,
        bounds: Bounds,
        obstacles: ArrayLike,
        spec: RobotSpec,
        config: TransitConfig | None = None,
        *,
        region: Bounds | None = None,
        deadline: Deadline | None = None,
    ) -> None:
        t0 = time.perf_counter()
        self.config = TransitConfig() if config is None else config
        self.bounds = Bounds(*(float(v) for v in bounds))
        b = self.bounds
        if not (all(math.isfinite(v) for v in b) and b.x_max > b.x_min and b.y_max > b.y_min):
            raise ConfigError(f"transit world: the workspace must be a finite non-empty rectangle, got {tuple(b)!r}")
        r = b if region is None else Bounds(*(float(v) for v in region))
        self.region = Bounds(max(b.x_min, r.x_min), max(b.y_min, r.y_min), min(b.x_max, r.x_max), min(b.y_max, r.y_max))
        reg = self.region
        if not (reg.x_max > reg.x_min and reg.y_max > reg.y_min):
            raise ConfigError(f"transit world: the region {tuple(r)!r} lies outside the workspace {tuple(b)!r}")
        obs = np.array(obstacles, dtype=float)
        if obs.size == 0:
            obs = np.zeros((0, 4, 2))
        if obs.ndim != 3 or obs.shape[1:] != (4, 2) or not np.isfinite(obs).all():
            raise ConfigError(f"transit world: obstacles must be finite box corners (n, 4, 2), got shape {obs.shape}")
        obs.setflags(write=False)
        self.obstacles: FloatArray = obs
        self.spec = spec
        self.radius = float(spec.r_free)
        self.footprint = spec.footprint
        cfg = self.config
        width, height = reg.x_max - reg.x_min, reg.y_max - reg.y_min
        budget = cfg.max_grid_cells
        self.cspace = ConfigurationSpace(
            self.bounds,
            obs,
            self.footprint,
            resolution=_cell_within_budget(width, height, cfg.cspace_resolution, cfg.cspace_heading_bins, budget),
            heading_bins=cfg.cspace_heading_bins,
            clearance=cfg.clearance,
            penetration_tol=cfg.penetration_tol,
            region=reg,
            max_cells=budget,
            deadline=deadline,
        )
        #: Motion primitives of the search lattice (shared by every query of this world).
        self.primitives = _make_primitives(self.radius, cfg)
        cell = _cell_within_budget(width, height, cfg.heuristic_resolution, 1, HEURISTIC_SHARE * budget)
        self._grid = self._make_grid(cell, deadline)
        # Per goal cell: the move counts (ny, nx) and the same with a border of inf cells, flat.
        self._distances: dict[int, tuple[FloatArray, FloatArray]] = {}
        gny, gnx = self._grid.shape
        inv = 1.0 / self._grid.cell
        self._grid_shift = np.array([1.0 - reg.x_min * inv, 1.0 - reg.y_min * inv])
        self._grid_upper = np.array([gnx + 1.0, gny + 1.0])
        self._grid_strides = np.array([1, gnx + 2], dtype=np.intp)
        self._nx = max(1, math.ceil(width / cfg.resolution))
        self._ny = max(1, math.ceil(height / cfg.resolution))
        inv, inv_b = 1.0 / cfg.resolution, cfg.heading_bins / (2.0 * math.pi)
        self._key_scale = np.array([inv, inv, inv_b])
        self._key_shift = np.array([-reg.x_min * inv, -reg.y_min * inv, math.pi * inv_b])
        self._key_upper = np.array([self._nx - 1e-9, self._ny - 1e-9, cfg.heading_bins - 1e-9])
        self._key_strides = np.array([1, self._nx, self._nx * self._ny], dtype=np.int64)
        self.build_time_s = time.perf_counter() - t0

    @property
    def heuristic_shape(self) -> tuple[int, int]:
        """``(ny, nx)`` cells of the heuristic's 2-D grid over the region."""
        return self._grid.shape

    def covers(self, poses: ArrayLike) -> BoolArray:
        """Whether poses ``(M, 3)`` lie in the planning region (their heuristic reference point is on its grid)."""
        _, ok = self._grid_cell(self._reference_points(np.asarray(poses, dtype=float).reshape(-1, 3)))
        return np.asarray(ok)

    # ------------------------------------------------------------------ collision queries

    def is_free(self, poses: ArrayLike, clearance: float = 0.0) -> BoolArray:
        """Exact separating-axis check of rear-axle poses ``(M, 3)``.

        A pose is free when the footprint lies inside the workspace shrunk by ``clearance`` (metres) and overlaps
        no box grown by ``clearance``; touching is allowed (penetration up to the penetration tolerance).
        """
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        obs = grow_rects(self.obstacles, clearance)
        depth = collision_depth(p, self.footprint, obs, shrink_bounds(self.bounds, clearance))
        return np.asarray(depth <= self.config.penetration_tol)

    def lookup_free(self, poses: ArrayLike) -> BoolArray:
        """Configuration-space lookup of poses ``(M, 3)``: one array lookup each.

        True only where the pose is certainly free with the configured clearance. Conservative: near contacts it
        answers False even for free poses; :meth:`is_free` decides those.
        """
        return self.cspace.lookup_free(poses)

    # ------------------------------------------------------------------ heuristic grid

    def _heuristic_disc(self) -> tuple[float, float]:
        """The heuristic's reference point and disc: ``(a, radius)`` in metres.

        The centre-line point ``a`` ahead of the rear axle nearest to it about which the largest disc inside the
        footprint fits (radius: half the width, or half the length if that is shorter).
        """
        f = self.footprint
        back, front = f.offset - 0.5 * f.length, f.offset + 0.5 * f.length
        radius = 0.5 * min(f.width, f.length)
        return float(np.clip(0.0, back + radius, front - radius)), radius

    def _make_grid(self, h: float, deadline: Deadline | None) -> _Grid2D:
        """The heuristic grid over the region at cell size ``h`` (walls are the workspace's)."""
        b, reg = self.bounds, self.region
        nx = grid_count(reg.x_max - reg.x_min, h)
        ny = grid_count(reg.y_max - reg.y_min, h)
        ahead, radius = self._heuristic_disc()
        r_in = radius - 1e-6  # a little less blocking keeps the bound safe from rounding
        x0 = reg.x_min + np.arange(nx) * h
        y0 = reg.y_min + np.arange(ny) * h
        # Forbidden for the reference point: closer than r_in to a box or a wall. A cell is blocked only when all of
        # it is forbidden: when it lies within r_in of one wall, or its four corners within r_in of one box (a box
        # grown by a disc is convex), or -- for cells covered by several grown boxes and walls together -- when in
        # each quarter of the cell the distance phi to the nearest box or wall at the quarter's centre is below
        # r_in by the quarter's half diagonal (phi is 1-Lipschitz).
        bx = (x0 + h < b.x_min + r_in) | (x0 > b.x_max - r_in)
        by = (y0 + h < b.y_min + r_in) | (y0 > b.y_max - r_in)
        blocked = by[:, None] | bx[None, :]
        # phi at the centres of the four quarters of each cell: (2 ny, 2 nx).
        q = 0.5 * h
        mx, my = np.meshgrid(reg.x_min + (np.arange(2 * nx) + 0.5) * q, reg.y_min + (np.arange(2 * ny) + 0.5) * q)
        phi = np.minimum(np.minimum(mx - b.x_min, b.x_max - mx), np.minimum(my - b.y_min, b.y_max - my))
        if len(self.obstacles) and r_in > 0.0:
            px, py = np.meshgrid(np.append(x0, x0[-1] + h), np.append(y0, y0[-1] + h))  # (ny + 1, nx + 1) corners
            for box in self.obstacles:
                centre = box.mean(axis=0)
                e1, e2 = box[1] - box[0], box[3] - box[0]
                h1, h2 = 0.5 * np.linalg.norm(e1), 0.5 * np.linalg.norm(e2)
                e1, e2 = e1 / (2.0 * h1), e2 / (2.0 * h2)
                a = np.maximum(np.abs((px - centre[0]) * e1[0] + (py - centre[1]) * e1[1]) - h1, 0.0)
                c = np.maximum(np.abs((px - centre[0]) * e2[0] + (py - centre[1]) * e2[1]) - h2, 0.0)
                inside = a * a + c * c < r_in * r_in
                blocked |= inside[:-1, :-1] & inside[1:, :-1] & inside[:-1, 1:] & inside[1:, 1:]
                a = np.maximum(np.abs((mx - centre[0]) * e1[0] + (my - centre[1]) * e1[1]) - h1, 0.0)
                c = np.maximum(np.abs((mx - centre[0]) * e2[0] + (my - centre[1]) * e2[1]) - h2, 0.0)
                phi = np.minimum(phi, np.hypot(a, c))
                if deadline is not None:
                    deadline()
        quarter = (phi + q * math.sqrt(0.5) < r_in).reshape(ny, 2, nx, 2)  # each quarter entirely forbidden
        blocked |= quarter.all(axis=(1, 3))
        flat = np.flatnonzero(~blocked.reshape(-1))
        node = np.full(ny * nx, -1, dtype=np.int64)
        node[flat] = np.arange(len(flat))
        node2 = node.reshape(ny, nx)
        rows, cols = [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):  # king moves, each pair once (undirected)
            a = node2[0 : ny - dy, max(0, -dx) : nx - max(0, dx)]
            c = node2[dy:ny, max(0, dx) : nx - max(0, -dx)]
            ok = (a >= 0) & (c >= 0)
            rows.append(a[ok])
            cols.append(c[ok])
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(len(flat), len(flat))).tocsr()
        scale = h / math.sqrt(1.0 + (ahead / self.radius) ** 2)
        return _Grid2D((reg.x_min, reg.y_min), h, (ny, nx), node, flat, graph, ahead, scale)

    def _grid_cell(self, xy: FloatArray) -> tuple[FloatArray, BoolArray]:
        g = self._grid
        fx = np.floor((xy[..., 0] - g.origin[0]) / g.cell)
        fy = np.floor((xy[..., 1] - g.origin[1]) / g.cell)
        ok = (fx >= 0) & (fx < g.shape[1]) & (fy >= 0) & (fy < g.shape[0])
        flat = np.where(ok, fy * g.shape[1] + fx, 0.0)
        return flat, ok

    def _reference_points(self, poses: FloatArray) -> FloatArray:
        """The heuristic's reference points ``(M, 2)`` of poses ``(M, 3)``."""
        a = self._grid.ahead
        if a == 0.0:
            return poses[:, :2]
        return poses[:, :2] + a * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])

    def goal_distances(self, goal: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """King-move counts from every heuristic-grid cell to the goal's cell, cached per goal cell.

        Returns:
            The counts ``(ny, nx)`` (inf: unreachable), and the same flat with a border of inf cells, the form
            :meth:`grid_bound` takes.
        """
        g = self._grid
        ref = self._reference_points(np.asarray(goal, dtype=float).reshape(1, 3))
        flat, ok = self._grid_cell(ref[0])
        key = int(flat) if bool(ok) else -1
        cached = self._distances.get(key)
        if cached is not None:
            return cached
        out = np.full(g.shape[0] * g.shape[1], np.inf)
        src = int(g.node[key]) if key >= 0 else -1
        if src >= 0:
            out[g.cells] = shortest_path(g.graph, directed=False, unweighted=True, indices=src)
        out = out.reshape(g.shape)
        out.setflags(write=False)
        padded = np.full((g.shape[0] + 2, g.shape[1] + 2), np.inf)
        padded[1:-1, 1:-1] = out
        padded.setflags(write=False)
        self._distances[key] = (out, padded.reshape(-1))
        return self._distances[key]

    def grid_heuristic(self, poses: ArrayLike, goal: ArrayLike) -> FloatArray:
        """The 2-D grid lower bound of the remaining rear-axle path length from poses ``(M, 3)`` to ``goal``, metres.

        Infinite where the goal cannot be reached from the pose's cell.
        """
        return self.grid_bound(np.asarray(poses, dtype=float).reshape(-1, 3), self.goal_distances(goal)[1])

    def grid_bound(self, poses: FloatArray, padded: FloatArray) -> FloatArray:
        """``scale * max(D - 1, 0)`` for the poses' cells (inf off the grid), given the goal's padded move counts."""
        g = self._grid
        ref = poses[:, :2] + g.ahead * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
        ref *= 1.0 / g.cell
        ref += self._grid_shift
        np.clip(ref, 0.0, self._grid_upper, out=ref)  # off-grid points land in the border, at inf
        moves = padded[ref.astype(np.intp) @ self._grid_strides]
        return np.asarray(g.scale * np.maximum(moves - 1.0, 0.0))

    def cell_keys(self, poses: FloatArray) -> list[int]:
        """Search-lattice cells of poses ``(M, 3)`` (inside the workspace, yaw in (-pi, pi]) as flat integers."""
        f = poses * self._key_scale + self._key_shift
        np.clip(f, 0.0, self._key_upper, out=f)
        keys: list[int] = (f.astype(np.int64) @ self._key_strides).tolist()
        return keys


# --------------------------------------------------------------------------------------------------- the search


def _pose3(p: ArrayLike, what: str) -> tuple[float, float, float]:
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise ValueError(f"{what}: expected a finite pose (x, y, yaw), got {np.asarray(p).tolist()!r}")
    yaw = float(a[2])
    if not -math.pi < yaw <= math.pi:  # wrap only when needed: wrapping is not exact for angles already in range
        yaw = float(wrap_angle(yaw))
    return (float(a[0]), float(a[1]), yaw)


class _Query:
    """The state of one transit query (kept out of TransitWorld so that worlds stay immutable)."""

    def __init__(
        self,
        world: TransitWorld,
        start: tuple[float, float, float],
        goal: tuple[float, float, float],
        max_expansions: int,
        deadline: Deadline | None = None,
        backward: bool = False,
    ):
        self.world = world
        self.cfg = world.config
        self.max_expansions = max_expansions
        self.deadline = deadline
        self.start = start
        self.goal = goal
        #: Whether this query runs time backwards: from the transit's goal to its start (:func:`_from_both_ends`).
        self.backward = backward
        self.zone2 = self.cfg.contact_zone**2

    def relaxed(self, poses: FloatArray) -> BoolArray:
        """Poses within the contact zone of the start or the goal (only penetration counts there)."""
        sx, sy = self.start[0], self.start[1]
        gx, gy = self.goal[0], self.goal[1]
        x, y = poses[:, 0], poses[:, 1]
        ds = (x - sx) ** 2 + (y - sy) ** 2
        dg = (x - gx) ** 2 + (y - gy) ** 2
        return np.asarray((ds <= self.zone2) | (dg <= self.zone2))

    def free(self, poses: FloatArray) -> BoolArray:
        """Collision status of poses ``(M, 3)``: lookup first, exact checks where the lookup cannot tell."""
        cs = self.world.cspace
        cls = cs.classify(poses)
        ok = cls == FREE
        unknown = np.flatnonzero(cls == UNKNOWN)
        if len(unknown):
            sub = poses[unknown]
            ok[unknown] = cs.exact_free(sub, self.relaxed(sub))
        return np.asarray(ok)

    def path_free(self, samples: FloatArray) -> bool:
        """Whether every sample of a candidate path is free (cheap rejection on a certain hit first)."""
        cls = self.world.cspace.classify(samples)
        if (cls == HIT).any():
            return False
        unknown = np.flatnonzero(cls == UNKNOWN)
        if len(unknown) == 0:
            return True
        sub = samples[unknown]
        return bool(self.world.cspace.exact_free(sub, self.relaxed(sub)).all())


def _bounds_text(b: Bounds) -> str:
    return f"[{b.x_min:g}, {b.x_max:g}] x [{b.y_min:g}, {b.y_max:g}] m"


def _fail(reason: str, n_expanded: int, t0: float) -> TransitResult:
    return TransitResult(None, 0.0, n_expanded, reason, time.perf_counter() - t0)


def plan_transit(
    world: TransitWorld,
    start: ArrayLike,
    goal: ArrayLike,
    max_expansions: int | None = None,
    deadline: Deadline | None = None,
) -> TransitResult:
    """Plan a collision-free forward/reverse path of the robot from ``start`` to ``goal`` (rear-axle poses).

    Deterministic: the same world and query give the same path, bit for bit, unless the time limit ends the
    search (then the result depends on the machine's speed).

    Args:
        world: The world state and settings.
        start: Start pose ``(x, y, yaw)``; it may touch a box (contact pose).
        goal: Goal pose ``(x, y, yaw)``; it may be close to a box (pre-push pose).
        max_expansions: This query's expansion budget (default: the world's ``config.max_expansions``).
        deadline: Called every few expansions; may raise to stop the query (a planner's time budget).

    Returns:
        The path, or ``path=None`` with a reason: ``"start outside the workspace"``, ``"goal outside the
        workspace"``, ``"start outside the planning region"``, ``"goal outside the planning region"``,
        ``"start in collision"``, ``"goal in collision"`` (all found at once, zero clearance),
        ``"no path"`` (the goal is unreachable: found by the 2-D grid at once, or when the search runs out of
        nodes), ``"expansion budget exhausted (N)"``, ``"time limit (T s) reached after N expansions"``.

    Raises:
        ValueError: ``start`` or ``goal`` is not a finite pose.
    """
    t0 = time.perf_counter()
    s = _pose3(start, "start")
    g = _pose3(goal, "goal")
    tol = world.config.penetration_tol
    ends = np.array([s, g])
    outside = collision_depth(ends, world.footprint, np.zeros((0, 4, 2)), world.bounds) > tol
    if outside[0]:
        return _fail("start outside the workspace", 0, t0)
    if outside[1]:
        return _fail("goal outside the workspace", 0, t0)
    covered = world.covers(ends)
    for k, end in enumerate(("start", "goal")):
        if not covered[k]:
            return _fail(f"{end} outside the planning region {_bounds_text(world.region)}", 0, t0)
    hit = ~world.is_free(ends)
    if hit[0]:
        return _fail("start in collision", 0, t0)
    if hit[1]:
        return _fail("goal in collision", 0, t0)
    if s == g:
        return TransitResult(np.array([[*s, 1.0]]), 0.0, 0, None, time.perf_counter() - t0)
    if not math.isfinite(float(world.grid_heuristic(ends[:1], g)[0])):
        return _fail("no path", 0, t0)
    q = _Query(world, s, g, world.config.max_expansions if max_expansions is None else max_expansions, deadline)
    if world.config.waypoint_shots:
        shot = _waypoint_shot(q)
        if shot is not None:
            h = float(_shot_lengths(world.config.reverse, ends[:1], ends[1:], world.radius)[0])
            root = _Tree([s], [0.0], [-1], [-1], [0.0], [h], world.cell_keys(ends[:1]))
            return _assemble(q, root, 0, shot, 0, t0)
    return _from_both_ends(q, t0)


#: A search in progress (:func:`_search`): it pauses when its budget is spent and returns its result.
_Searching = Generator[None, None, "TransitResult"]


def _from_both_ends(q: _Query, t0: float) -> TransitResult:
    """Search from the start with the first ``forward_expansions`` of the budget, then from the goal with the rest.

    Why (DESIGN 5.3): the goal of most transits is a pre-push pose in a gap between boxes. Most queries end within
    a few hundred expansions from the start; the hard ones spend the budget turning about the gap's mouth, while
    the search leaving the gap reaches open ground within a few expansions. A search from the goal that runs out
    of nodes proves nothing (its lattice starts at the goal and may not fit through the gap that a shot from the
    other side threads), so the search from the start then resumes with what is left of the budget. Without
    reverse the car cannot be driven backwards in time: the search from the start has the whole budget.
    """
    cfg = q.cfg
    budget = q.max_expansions
    if not cfg.reverse or cfg.forward_expansions >= budget:
        return _finish(_search(q, t0))
    q.max_expansions = cfg.forward_expansions
    ahead = _search(q, t0)
    paused = _pause(ahead)
    if paused is not None:
        return paused
    back = _finish(_search(_Query(q.world, q.goal, q.start, budget - q.max_expansions, q.deadline, True), t0))
    if back.reason == "no path":
        q.max_expansions = budget - back.n_expanded
        result = _finish(ahead)
        spent = result.n_expanded + back.n_expanded
    else:
        result, spent = back, q.max_expansions + back.n_expanded
    if not result.success and (result.reason or "").startswith("expansion budget"):
        return _fail(f"expansion budget exhausted ({budget})", spent, t0)
    return replace(result, n_expanded=spent)


def _pause(search: _Searching) -> TransitResult | None:
    """Run a search until it ends (its result) or spends its query's budget (``None``: it can be resumed)."""
    try:
        next(search)
    except StopIteration as end:
        result: TransitResult = end.value
        return result
    return None


def _finish(search: _Searching) -> TransitResult:
    """Run a search to its end, giving it no more budget than its query's."""
    while True:
        result = _pause(search)
        if result is not None:
            return result


def _waypoints(q: _Query) -> FloatArray:
    """Free poses on a disc about the start-goal midpoint (several headings each), and the goal itself."""
    cfg = q.cfg
    (sx, sy, _), (gx, gy, _) = q.start, q.goal
    mx, my = 0.5 * (sx + gx), 0.5 * (sy + gy)
    span = max(cfg.waypoint_radius, 0.75 * math.hypot(gx - sx, gy - sy))
    u = np.arange(-span, span + 1e-9, cfg.waypoint_spacing)
    ux, uy = np.meshgrid(u, u, indexing="ij")
    disc = ux * ux + uy * uy <= span * span
    xy = np.column_stack([mx + ux[disc], my + uy[disc]])
    b = q.world.bounds
    xy = xy[(xy[:, 0] > b.x_min) & (xy[:, 0] < b.x_max) & (xy[:, 1] > b.y_min) & (xy[:, 1] < b.y_max)]
    yaw = np.arange(cfg.waypoint_headings) * (2.0 * math.pi / cfg.waypoint_headings) - math.pi
    poses = np.column_stack([np.repeat(xy, len(yaw), axis=0), np.tile(yaw, len(xy))])
    poses = poses[q.free(poses)] if len(poses) else poses
    return np.concatenate([np.array([q.goal]), poses])


def _waypoint_shot(q: _Query) -> tuple[FloatArray, float] | None:
    """The shortest collision-free pair of Reeds-Shepp shots start -> waypoint -> goal, or None.

    The direct shot is the pair through the goal itself. The shortest ``waypoint_checks`` pairs are sampled and
    looked up at once; the exact check runs pair by pair, in order of total length, on what the lookup cannot
    decide.
    """
    cfg = q.cfg
    way = _waypoints(q)
    n = len(way)
    start = np.broadcast_to(np.array(q.start), (n, 3))
    goal = np.broadcast_to(np.array(q.goal), (n, 3))
    batch = _shot_batch(cfg.reverse, np.concatenate([start, way]), np.concatenate([way, goal]), q.world.radius)
    totals = batch.lengths[:n] + batch.lengths[n:]
    order = np.argsort(totals, kind="stable")[: cfg.waypoint_checks]
    m = len(order)
    rows, starts = _shot_samples(batch, np.concatenate([order, order + n]), cfg.sample_step)
    cls = q.world.cspace.classify(rows[:, :3])
    hit = np.add.reduceat((cls == HIT).astype(np.intp), starts[:-1]) > 0
    for j, i in enumerate(order):
        if hit[j] or hit[j + m]:
            continue
        legs = [rows[starts[j] : starts[j + 1]], rows[starts[j + m] : starts[j + m + 1]]]
        samples = np.concatenate([legs[0], legs[1][1:]])
        unknown = np.flatnonzero(q.world.cspace.classify(samples[:, :3]) == UNKNOWN)
        if len(unknown) and not q.world.cspace.exact_free(samples[unknown, :3], q.relaxed(samples[unknown, :3])).all():
            continue
        return samples, float(totals[i])
    return None


@dataclass(frozen=True)
class _Target:
    """Where an analytic expansion may end: the goal, or an approach pose with the straight run to the goal."""

    pose: tuple[float, float, float]
    suffix: FloatArray | None  # (K, 4) samples from the approach pose to the goal
    length: float  # of the suffix, m


def _targets(q: _Query) -> list[_Target]:
    """The goal and the approach poses from which a free forward run (straight or an arc) ends at the goal."""
    out = [_Target(q.goal, None, 0.0)]
    step = q.cfg.sample_step
    curvatures = (0.0, 1.0 / q.world.radius, -1.0 / q.world.radius) if q.cfg.approach_turns else (0.0,)
    for a in q.cfg.approach_lengths:
        n = max(1, math.ceil(a / step - 1e-9))
        t = a * np.arange(0, n + 1) / n - a  # arc length relative to the goal: -a .. 0
        for k in curvatures:
            if k == 0.0:
                local = np.column_stack([t, np.zeros_like(t), np.zeros_like(t)])
            else:
                local = np.column_stack([np.sin(k * t) / k, (1.0 - np.cos(k * t)) / k, k * t])
            samples = np.column_stack([_compose(q.goal, local), np.ones(n + 1)])
            samples[-1, :3] = q.goal
            if q.path_free(samples[:, :3]):
                p = samples[0]
                out.append(_Target((float(p[0]), float(p[1]), float(p[2])), samples, a))
    return out


@dataclass
class _Tree:
    """The search tree: parallel per-node lists (append-only; a node's index is its id)."""

    poses: list[tuple[float, float, float]]
    g: list[float]
    parent: list[int]
    prim: list[int]
    direction: list[float]
    h_rs: list[float]
    key: list[int]


def _search(q: _Query, t0: float) -> _Searching:
    """Hybrid A* from the start to the goal (see the module docstring).

    When it has spent the query's ``max_expansions`` it pauses (yields): the caller may raise the budget and resume
    it, or resume it as it is to end it with ``expansion budget exhausted``.

    A backward query searches the time-reversed car: its forward primitives are the robot's reverse motion and
    pay ``reverse_penalty``, and no approach poses are aimed at (they end the transit, which here is the start).
    """
    world, cfg = q.world, q.cfg
    prims = world.primitives
    n_prims, n_s = prims.offsets.shape[:2]
    r = world.radius
    goal = np.array(q.goal)
    w = cfg.heuristic_weight
    forward = -1.0 if q.backward else 1.0  # the sign of the robot's forward motion, in the search's time
    step_cost = [
        float(n) * (1.0 if d * forward > 0 else cfg.reverse_penalty)
        for n, d in zip(prims.length, prims.direction, strict=True)
    ]
    directions = [float(d) for d in prims.direction]
    targets = [_Target(q.goal, None, 0.0)] if q.backward else _targets(q)
    target_poses = np.array([t.pose for t in targets])
    target_extra = np.array([t.length for t in targets])
    dist = world.goal_distances(q.goal)[1]

    start = np.array([q.start])
    h_rs0 = float(_shot_lengths(cfg.reverse, start, goal, r)[0])
    tree = _Tree([q.start], [0.0], [-1], [-1], [0.0], [h_rs0], world.cell_keys(start))
    best: dict[int, int] = {tree.key[0]: 0}  # cell -> node with the lowest cost reaching it
    closed: set[int] = set()
    h0 = max(h_rs0, float(world.grid_bound(start, dist)[0]))
    heap: list[tuple[float, float, int]] = [(w * h0, h0, 0)]  # (f, h, id): ties to the lower h, then older
    n_expanded = 0

    while heap:
        if n_expanded >= q.max_expansions:
            yield
            if n_expanded >= q.max_expansions:
                return _fail(f"expansion budget exhausted ({q.max_expansions})", n_expanded, t0)
        if n_expanded % 16 == 0:
            if q.deadline is not None:
                q.deadline()
            if time.perf_counter() - t0 > cfg.time_limit_s:
                reason = f"time limit ({cfg.time_limit_s:g} s) reached after {n_expanded} expansions"
                return _fail(reason, n_expanded, t0)
        _, _, nid = heapq.heappop(heap)
        key = tree.key[nid]
        if key in closed or best.get(key) != nid:
            continue  # a stale entry: the cell was expanded, or reached more cheaply since
        closed.add(key)
        n_expanded += 1
        pose = tree.poses[nid]

        # Children: every primitive whose samples are all free and whose end can still reach the goal.
        children = _compose(pose, prims.offsets)  # (P, S, 3)
        ok = q.free(children.reshape(-1, 3)).reshape(n_prims, n_s).all(axis=1)
        idx = np.flatnonzero(ok)
        ends = children[idx, -1]
        hg = world.grid_bound(ends, dist)
        reach = np.isfinite(hg)
        idx, ends, hg = idx[reach], ends[reach], hg[reach]

        # One Reeds-Shepp call per expansion: the children's heuristic and, when due, the analytic shots.
        shoot = (n_expanded - 1) % cfg.analytic_period == 0 or tree.h_rs[nid] <= cfg.analytic_near
        if shoot:
            batch = _shot_batch(
                cfg.reverse,
                np.concatenate([ends, np.broadcast_to(np.array(pose), target_poses.shape)]),
                np.concatenate([np.broadcast_to(goal, ends.shape), target_poses]),
                r,
            )
            hr = batch.lengths[: len(idx)]
            shot = _analytic(q, batch, len(idx), targets, target_extra)
            if shot is not None:
                return _assemble(q, tree, nid, shot, n_expanded, t0)
        elif len(idx):
            hr = _shot_lengths(cfg.reverse, ends, goal, r)
        if len(idx) == 0:
            continue

        keys = world.cell_keys(ends)
        d_parent = tree.direction[nid]
        g_here = tree.g[nid]
        for j in range(len(idx)):
            k = keys[j]
            if k in closed:
                continue
            p = int(idx[j])
            d = directions[p]
            cost = g_here + step_cost[p]
            if d_parent != 0.0 and d != d_parent:
                cost += cfg.switch_penalty
            other = best.get(k)
            if other is not None and tree.g[other] <= cost:
                continue
            cid = len(tree.poses)
            e = ends[j]
            hrj = float(hr[j])
            tree.poses.append((float(e[0]), float(e[1]), float(e[2])))
            tree.g.append(cost)
            tree.parent.append(nid)
            tree.prim.append(p)
            tree.direction.append(d)
            tree.h_rs.append(hrj)
            tree.key.append(k)
            best[k] = cid
            h = max(hrj, float(hg[j]))
            heapq.heappush(heap, (cost + w * h, h, cid))
    return _fail("no path", n_expanded, t0)


def _analytic(
    q: _Query, batch: ShotBatch, first: int, targets: list[_Target], extra: FloatArray
) -> tuple[FloatArray, float] | None:
    """The first collision-free Reeds-Shepp shot (pairs ``first:`` of ``batch``), shortest total first.

    All the shots are sampled and looked up at once; the exact check runs shot by shot in order, only on the
    samples the lookup cannot decide, and stops at the first free one.

    Returns:
        The shot's samples ``(K, 4)`` (from the node's pose to the goal) and its length, or None.
    """
    rows, starts = _shot_samples(batch, np.arange(first, len(batch)), q.cfg.sample_step)
    cls = q.world.cspace.classify(rows[:, :3])
    hit = np.add.reduceat((cls == HIT).astype(np.intp), starts[:-1]) > 0
    totals = batch.lengths[first:] + extra
    for i in np.argsort(totals, kind="stable"):
        if hit[i]:
            continue
        a, b = int(starts[i]), int(starts[i + 1])
        unknown = a + np.flatnonzero(cls[a:b] == UNKNOWN)
        if len(unknown):
            sub = rows[unknown, :3]
            if not q.world.cspace.exact_free(sub, q.relaxed(sub)).all():
                continue
        samples = rows[a:b]
        suffix = targets[int(i)].suffix  # checked free when the targets were made
        if suffix is not None:
            samples = np.concatenate([samples, suffix[1:]])
        return samples, float(totals[i])
    return None


def _time_reversed(path: FloatArray) -> FloatArray:
    """The path driven the other way: rows reversed, and each motion's direction flipped."""
    out = path[::-1].copy()
    # Row j is reached from row j - 1 by undoing the motion that led from the old row n - j - 1 to n - j.
    out[1:, 3] = -path[:0:-1, 3]
    out[0, 3] = out[1, 3] if len(out) > 1 else 1.0
    return out


def _assemble(
    q: _Query, tree: _Tree, nid: int, shot: tuple[FloatArray, float], n_expanded: int, t0: float
) -> TransitResult:
    """Join the primitives from the start to node ``nid`` and the analytic shot; verify exactly; return."""
    world = q.world
    prims = world.primitives
    chain = []
    k = nid
    while k > 0:
        chain.append(k)
        k = tree.parent[k]
    chain.reverse()
    rows = [np.array([[*q.start, 0.0]])]
    length = 0.0
    for c in chain:
        p = tree.prim[c]
        # The very samples the search checked (without the padding).
        seg = _compose(tree.poses[tree.parent[c]], prims.offsets[p, : prims.n_samples[p]])
        rows.append(np.column_stack([seg, np.full(len(seg), prims.direction[p])]))
        length += float(prims.length[p])
    samples, shot_length = shot
    rows.append(samples[1:])
    length += shot_length
    path = np.concatenate(rows)
    path[0, 3] = path[1, 3] if len(path) > 1 else 1.0
    path[-1, :3] = q.goal
    if q.backward:
        path = _time_reversed(path)
    # Independent re-check with the shared separating-axis code (relopush_env.geometry), zone by zone.
    relaxed = q.relaxed(path[:, :3])
    cfg = world.config
    depth = np.empty(len(path))
    depth[relaxed] = collision_depth(path[relaxed, :3], world.footprint, world.obstacles, world.bounds)
    loose = ~relaxed
    depth[loose] = collision_depth(
        path[loose, :3], world.footprint, world.cspace.grown_obstacles, shrink_bounds(world.bounds, cfg.clearance)
    )
    bad = np.flatnonzero(depth > cfg.penetration_tol)
    if len(bad):
        # The lookup is conservative by construction and tested to be; this is the last line of defence.
        return _fail(f"internal error: path sample {int(bad[0])} failed the exact collision check", n_expanded, t0)
    return TransitResult(path, length, n_expanded, None, time.perf_counter() - t0)
