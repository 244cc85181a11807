"""Regrasp manoeuvres: letting go of a box and re-approaching another of its faces (DESIGN 5.5).

A prerelocation whose final push starts on another face needs the robot to back off the box at its intermediate
pose and drive to that face's pre-push pose. These manoeuvres have the same shape wherever the box stands, so they
are planned once per robot and box, in the frame of the box (origin at the box centre, x along the push that
brought it there), and reused: placing the library at a box pose is a rigid transform, and checking it is one
vectorised footprint check of all its manoeuvres against the other boxes and the walls. This turns the
re-approach check of every prerelocation candidate from a transit search (hundreds of milliseconds, and the full
expansion budget when it fails) into a lookup.

Each manoeuvre is a pair of Reeds-Shepp paths at ``r_free`` through a waypoint (the direct path is the pair through
the goal), collision-free with the box itself: the library keeps the shortest ones and the most compact ones (that
stay closest to the box, for tight spots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.motion.collision import Obstacles, footprints_free
from planner.motion.reeds_shepp import reeds_shepp_batch, sample_batch
from relopush_env.config import check_fields, check_range
from relopush_env.errors import ConfigError
from relopush_env.geometry import (
    HALF_PI,
    MAX_SAMPLE_SPACING,
    BoolArray,
    Bounds,
    FloatArray,
    Rect,
    compose,
    overlap_depth,
)
from relopush_env.robot import RobotSpec

#: Sample spacing of the library's first, cheap collision pass, metres.
COARSE_STEP = MAX_SAMPLE_SPACING
#: A query checks every this many samples of all manoeuvres first, then the survivors in full.
QUERY_STRIDE = 4
#: Survivors checked in full per batch (the first free one ends the query).
QUERY_CHUNK = 16


@dataclass(frozen=True)
class RegraspConfig:
    """How the library is built and used (metres, radians).

    Attributes:
        radii: Distances of the waypoints from the box centre.
        bearings: Waypoint directions about the box.
        headings: Robot headings per waypoint.
        n_shortest: Shortest manoeuvres kept per target face.
        n_compact: Most compact manoeuvres kept per target face (smallest reach from the box centre).
        clearance: Gap the robot keeps from the other boxes and the walls (and from the box itself away from the
            contact poses).
        contact_zone: Rear-axle distance from the start or the end within which touching the box is allowed.
        sample_step: Spacing of the path samples (<= 0.05 m, the Plan contract).
    """

    radii: tuple[float, ...] = (0.5, 0.7, 0.9, 1.1, 1.3, 1.6, 1.9)
    bearings: int = 32
    headings: int = 12
    n_shortest: int = 384
    n_compact: int = 128
    clearance: float = 0.01
    contact_zone: float = 0.2
    sample_step: float = 0.02

    def __post_init__(self) -> None:
        if not self.radii:
            raise ConfigError("regrasp: radii must be a non-empty list of distances, got []")
        for i, radius in enumerate(self.radii):
            check_range("regrasp", f"radii[{i}]", radius, 0.0, open_low=True)
        check_fields(self, "regrasp", ("bearings", "headings", "n_shortest"), 1, integer=True)
        check_range("regrasp", "n_compact", self.n_compact, 0, integer=True)
        check_fields(self, "regrasp", ("clearance", "contact_zone"), 0.0)
        check_range("regrasp", "sample_step", self.sample_step, 0.0, MAX_SAMPLE_SPACING, open_low=True)


@dataclass(frozen=True, eq=False)
class RegraspLibrary:
    """Manoeuvres in the box frame, from the contact pose of face 0 to the pre-push pose of face ``m``.

    Attributes:
        paths: Per target face ``m`` (1, 2, 3), the manoeuvres' samples ``(K, M, 4)`` rows ``[x, y, yaw, dir]``,
            padded by repeating each path's last row, shortest first.
        counts: Per target face, the real number of samples of each manoeuvre ``(K,)``.
        lengths: Per target face, the driven lengths ``(K,)``, metres.
    """

    paths: dict[int, FloatArray]
    counts: dict[int, np.ndarray]
    lengths: dict[int, FloatArray]


def _frame_poses(contact: float, prepush: float) -> tuple[FloatArray, dict[int, FloatArray]]:
    start = np.array([-contact, 0.0, 0.0])
    goals = {
        m: np.array([-prepush * math.cos(m * HALF_PI), -prepush * math.sin(m * HALF_PI), m * HALF_PI])
        for m in (1, 2, 3)
    }
    return start, goals


def build_library(
    spec: RobotSpec, box_size: tuple[float, float], contact: float, prepush: float, config: RegraspConfig
) -> RegraspLibrary:
    """Plan the manoeuvres of one robot and box (see the module docstring).

    Args:
        spec: Robot specification (``r_free``, footprint).
        box_size: The box rectangle, metres.
        contact: Box centre to rear axle in contact, metres.
        prepush: Box centre to rear axle at the pre-push pose, metres.
        config: Waypoints, clearances, how many to keep.
    """
    start, goals = _frame_poses(contact, prepush)
    r = spec.r_free
    bear = np.arange(config.bearings) * (2.0 * math.pi / config.bearings)
    head = np.arange(config.headings) * (2.0 * math.pi / config.headings) - math.pi
    rad = np.asarray(config.radii, dtype=float)
    R, B, H = np.meshgrid(rad, bear, head, indexing="ij")
    way = np.column_stack([(R * np.cos(B)).ravel(), (R * np.sin(B)).ravel(), H.ravel()])
    box = Rect(box_size[0], box_size[1]).corners(np.zeros(3))[None]
    out_paths: dict[int, FloatArray] = {}
    out_counts: dict[int, np.ndarray] = {}
    out_lengths: dict[int, FloatArray] = {}
    for m, goal in goals.items():
        w = np.concatenate([goal[None], way])
        n = len(w)
        batch = reeds_shepp_batch(np.concatenate([np.broadcast_to(start, (n, 3)), w]),
                                  np.concatenate([w, np.broadcast_to(goal, (n, 3))]), r)  # fmt: skip
        totals = batch.lengths[:n] + batch.lengths[n:]
        both = np.concatenate([np.arange(n), np.arange(n) + n])
        # A coarse pass (the contract's 5 cm) rejects most pairs cheaply; the survivors are sampled finely and
        # checked again, since a turning body sweeps its corners between samples.
        rows, starts = sample_batch(batch, both, max(config.sample_step, COARSE_STEP))
        clear = _clear_of_box(rows, starts, spec, box, start, goal, config)
        coarse_ok = np.flatnonzero(clear[:n] & clear[n:])
        rows, starts = sample_batch(batch, np.concatenate([coarse_ok, coarse_ok + n]), config.sample_step)
        clear = _clear_of_box(rows, starts, spec, box, start, goal, config)
        c = len(coarse_ok)
        kept: list[tuple[float, float, FloatArray]] = []
        for j in np.argsort(totals[coarse_ok], kind="stable"):
            if not (clear[j] and clear[j + c]):
                continue
            path = np.concatenate([rows[starts[j] : starts[j + 1]], rows[starts[j + c] + 1 : starts[j + c + 1]]])
            reach = float(np.hypot(path[:, 0], path[:, 1]).max())
            kept.append((float(totals[coarse_ok[j]]), reach, path))
        shortest = kept[: config.n_shortest]
        compact = sorted(kept, key=lambda t: (t[1], t[0]))[: config.n_compact]
        chosen: list[tuple[float, float, FloatArray]] = []
        for item in (*shortest, *compact):
            if not any(item[2] is c[2] for c in chosen):
                chosen.append(item)
        chosen.sort(key=lambda t: t[0])
        longest = max((len(c[2]) for c in chosen), default=1)
        padded = np.zeros((len(chosen), longest, 4))
        for j, (_, _, path) in enumerate(chosen):
            padded[j, : len(path)] = path
            padded[j, len(path) :] = path[-1]
        out_paths[m] = padded
        out_counts[m] = np.array([len(c[2]) for c in chosen], dtype=np.int64)
        out_lengths[m] = np.array([c[0] for c in chosen])
    return RegraspLibrary(out_paths, out_counts, out_lengths)


def _clear_of_box(
    rows: FloatArray,
    starts: np.ndarray,
    spec: RobotSpec,
    box: FloatArray,
    start: FloatArray,
    goal: FloatArray,
    config: RegraspConfig,
) -> BoolArray:
    """Which paths of ``rows`` keep off the box (path ``i`` is ``rows[starts[i]:starts[i + 1]]``).

    The robot may touch the box only near the start and the end, and keeps the clearance from it elsewhere.
    """
    corners = spec.footprint.corners(rows[:, :3])
    depth = overlap_depth(corners, box)
    xy = rows[:, :2]
    near = (np.hypot(*(xy - start[:2]).T) <= config.contact_zone) | (
        np.hypot(*(xy - goal[:2]).T) <= config.contact_zone
    )
    bad = (depth > np.where(near, 1e-6, -config.clearance)).astype(np.intp)
    return np.asarray(np.add.reduceat(bad, starts[:-1]) == 0)


@cache
def _library(spec: RobotSpec, box_size: tuple[float, float], contact: float, prepush: float,
             config: RegraspConfig) -> RegraspLibrary:  # fmt: skip
    return build_library(spec, box_size, contact, prepush, config)


def library_for(
    spec: RobotSpec, box_size: tuple[float, float], contact: float, prepush: float, config: RegraspConfig
) -> RegraspLibrary:
    """The library of a robot and box, built once per process (frozen inputs, cached)."""
    return _library(spec, (float(box_size[0]), float(box_size[1])), float(contact), float(prepush), config)


def find_regrasp(
    library: RegraspLibrary,
    frame: FloatArray,
    m: int,
    obstacles: Obstacles,
    bounds: Bounds,
    spec: RobotSpec,
    clearance: float,
) -> FloatArray | None:
    """The shortest manoeuvre of the library to face ``m`` that is free at a box pose.

    Args:
        library: Manoeuvres of this robot and box.
        frame: The box frame in the world ``(x, y, phi)``: box centre and the heading of the push that ended there.
        m: Target face, 1..3 quarter turns counter-clockwise of the current one.
        obstacles: The other boxes (not the regrasped one: the library keeps clear of it).
        bounds: The workspace.
        spec: Robot specification (footprint).
        clearance: Gap from the other boxes and the walls, metres.

    Returns:
        World rows ``(M, 4)`` ``[x, y, yaw, dir]`` from the contact pose to the pre-push pose, or ``None`` (none
        is free here, or the library has none to that face: around a long thin box every candidate may hit it).
    """
    paths = library.paths[m % 4]
    K, M = paths.shape[:2]
    if K == 0:
        return None
    # Every QUERY_STRIDE-th row first (a subset of the samples: a hit there is a hit of the path), then every
    # row of the survivors in order, a few at a time: the answer is the first wholly free manoeuvre either way.
    coarse = paths[:, ::QUERY_STRIDE, :3]
    rows = compose(frame, coarse.reshape(-1, 3))
    free = footprints_free(rows, spec.footprint, obstacles, bounds, clearance, wall_clearance=clearance)
    survivors = np.flatnonzero(free.reshape(K, -1).all(axis=1))
    for lo in range(0, len(survivors), QUERY_CHUNK):
        idx = survivors[lo : lo + QUERY_CHUNK]
        world = compose(frame, paths[idx, :, :3].reshape(-1, 3))
        # Padding repeats each path's last row, so checking whole rows checks every real sample (and no more).
        free = footprints_free(world, spec.footprint, obstacles, bounds, clearance, wall_clearance=clearance)
        ok = free.reshape(len(idx), M).all(axis=1)
        if ok.any():
            j = int(np.flatnonzero(ok)[0])
            n = int(library.counts[m % 4][idx[j]])
            return np.column_stack([world.reshape(len(idx), M, 3)[j, :n], paths[idx[j], :n, 3]])
    return None
