"""Dubins pushing paths: construction in batches, the pushes themselves, and cached swept checks.

A push moves one box rigidly on the bumper (DESIGN section 2) along a Dubins path of the rear axle at the pushing
radius ``r_push``, from the contact pose of a side of the box to the contact pose at the box's target pose
(DESIGN section 5.4). Everything above this module builds thousands of candidate pushes per search node, so they
are built as a :class:`PushBatch` (arrays) and checked together.

The :class:`PushChecker` caches, per push, whether it leaves the workspace and, per (push, obstacle pose), whether
it hits that obstacle. A world state differs from its parent by the poses of the boxes just moved, so the next
search node re-checks only those boxes (DESIGN 5.7 "configuration-space lookups cached per world state, lazy
feasibility checks").
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planner.cache import CacheTable, unbounded_table
from planner.motion.collision import (
    Attached,
    CollisionConfig,
    Obstacles,
    PathBatch,
    SweepResult,
    push_attachments,
    sample_flat,
    sweep,
)
from planner.motion.dubins import IntArray, is_long_path, sample_path, shortest
from planner.motion.push_pose import box_from_robot, contact_pose, robot_behind
from planner.world import Problem
from relopush_env.geometry import MAX_SAMPLE_SPACING, BoolArray, FloatArray

#: Sample spacing of the coarse wall pre-check, metres.
COARSE_STEP = 0.25


@dataclass(frozen=True, eq=False)
class Push:
    """One pushing path.

    Attributes:
        box: Index of the pushed box.
        side: Pushed side ``k`` relative to the box heading at the start (the same face all along).
        box_start: Box pose at first contact ``(3,)``.
        box_end: Box pose at the end ``(3,)``.
        robot_start: Contact pose ``(3,)`` (rear axle).
        robot_end: Robot pose at the end ``(3,)``.
        word: Dubins word code.
        params: Segment lengths ``(3,)``, metres.
        length: Pushing length, metres.
        radius: Turning radius of the path, metres.
        offset: Box centre to rear axle during the push, metres.
    """

    box: int
    side: int
    box_start: FloatArray
    box_end: FloatArray
    robot_start: FloatArray
    robot_end: FloatArray
    word: int
    params: FloatArray
    length: float
    radius: float
    offset: float

    def robot_path(self, step: float = MAX_SAMPLE_SPACING) -> FloatArray:
        """Rear-axle poses ``(M, 3)`` at spacing <= ``step`` metres, exactly from contact to the end pose."""
        return sample_path(self.robot_start, self.word, self.params, self.radius, step, goal=self.robot_end)

    def box_path(self, step: float = MAX_SAMPLE_SPACING) -> FloatArray:
        """Box poses ``(M, 3)`` along the push (rigid on the bumper)."""
        return box_from_robot(self.robot_path(step), self.side, self.offset)


@dataclass(frozen=True, eq=False)
class PushBatch:
    """Many pushes as arrays (``P`` rows each); see :class:`Push` for the fields."""

    box: IntArray
    side: IntArray
    box_start: FloatArray
    box_end: FloatArray
    robot_start: FloatArray
    robot_end: FloatArray
    words: IntArray
    params: FloatArray
    lengths: FloatArray
    offset: FloatArray
    radius: float

    def __len__(self) -> int:
        return len(self.lengths)

    @property
    def paths(self) -> PathBatch:
        """The rear-axle Dubins paths."""
        return PathBatch(self.robot_start, self.words, self.params, self.lengths, self.radius)

    def push(self, i: int) -> Push:
        """Row ``i`` as a :class:`Push`."""
        return Push(
            int(self.box[i]),
            int(self.side[i]),
            self.box_start[i],
            self.box_end[i],
            self.robot_start[i],
            self.robot_end[i],
            int(self.words[i]),
            self.params[i],
            float(self.lengths[i]),
            self.radius,
            float(self.offset[i]),
        )

    def take(self, index: ArrayLike) -> PushBatch:
        """A subset of rows."""
        i = np.asarray(index, dtype=np.int64)
        return PushBatch(
            self.box[i],
            self.side[i],
            self.box_start[i],
            self.box_end[i],
            self.robot_start[i],
            self.robot_end[i],
            self.words[i],
            self.params[i],
            self.lengths[i],
            self.offset[i],
            self.radius,
        )

    def long_path(self) -> BoolArray:
        """Which pushes are long-path pairs (DESIGN 5.1: the optimum is CSC and no loop is optimal)."""
        return is_long_path(self.robot_start, self.robot_end, self.radius)

    def keys(self) -> list[bytes]:
        """Cache keys: a push is fixed by its start contact pose, end pose, and the box rectangle on the bumper."""
        side_parity = (self.side % 2).astype(np.float64)
        rows = np.concatenate([self.robot_start, self.robot_end, self.offset[:, None], side_parity[:, None]], axis=1)
        return [r.tobytes() for r in rows]


def make_pushes(
    problem: Problem,
    box: ArrayLike,
    side: ArrayLike,
    box_start: ArrayLike,
    target: ArrayLike,
    arrival: ArrayLike,
) -> PushBatch:
    """Build the shortest Dubins pushes for many (box, side, start pose, target pose, arrival heading) rows.

    Args:
        problem: The planning problem (robot spec, box sizes).
        box: ``(P,)`` box indices.
        side: ``(P,)`` pushed side at the start.
        box_start: ``(P, 3)`` box poses at first contact.
        target: ``(P, 3)`` or ``(P, 2)`` target box centres (a heading column is ignored).
        arrival: ``(P,)`` robot heading at the end, radians (see ``push_pose.arrival_headings``).

    Returns:
        The pushes; the box ends at ``target`` with heading ``arrival - side pi/2``.
    """
    b = np.asarray(box, dtype=np.int64).reshape(-1)
    k = np.asarray(side, dtype=np.int64).reshape(-1)
    start = np.asarray(box_start, dtype=float).reshape(-1, 3)
    tgt = np.asarray(target, dtype=float).reshape(len(b), -1)
    head = np.asarray(arrival, dtype=float).reshape(-1)
    offset = problem.contact_offset(b, k)
    r0 = contact_pose(start, k, offset)
    r1 = robot_behind(np.column_stack([tgt[:, :2], head]), head, offset)
    best = shortest(r0, r1, problem.spec.r_push)
    box_end = box_from_robot(r1, k, offset)
    return PushBatch(b, k, start, box_end, r0, r1, best.words, best.params, best.lengths, offset, problem.spec.r_push)


def batch_of(pushes: Sequence[Push]) -> PushBatch:
    """A batch holding the given pushes (same radius)."""
    if not pushes:
        raise ValueError("batch_of needs at least one push")
    return PushBatch(
        np.array([p.box for p in pushes], dtype=np.int64),
        np.array([p.side for p in pushes], dtype=np.int64),
        np.array([p.box_start for p in pushes]),
        np.array([p.box_end for p in pushes]),
        np.array([p.robot_start for p in pushes]),
        np.array([p.robot_end for p in pushes]),
        np.array([p.word for p in pushes], dtype=np.int64),
        np.array([p.params for p in pushes]),
        np.array([p.length for p in pushes]),
        np.array([p.offset for p in pushes]),
        pushes[0].radius,
    )


def concat_pushes(batches: list[PushBatch]) -> PushBatch:
    """One batch of the rows of several (same radius)."""
    if not batches:
        raise ValueError("concat_pushes needs at least one batch")
    cat = np.concatenate
    return PushBatch(
        cat([b.box for b in batches]),
        cat([b.side for b in batches]),
        cat([b.box_start for b in batches]),
        cat([b.box_end for b in batches]),
        cat([b.robot_start for b in batches]),
        cat([b.robot_end for b in batches]),
        cat([b.words for b in batches]),
        cat([b.params for b in batches]),
        cat([b.lengths for b in batches]),
        cat([b.offset for b in batches]),
        batches[0].radius,
    )


@dataclass
class _Entry:
    """What is known of one push: whether it leaves the workspace and, per obstacle key checked, whether it hits."""

    wall: bool
    hits: dict[bytes, bool]
    #: The obstacle keys it hits (the ``True`` entries of ``hits``; usually none).
    hit: set[bytes]


#: Bytes of one obstacle key of an entry's hit table (a 40-byte ``bytes`` object) and its ``bool``.
_HIT_BYTES = sys.getsizeof(b"\0" * 40) + 8


def _entry_nbytes(entry: _Entry) -> int:
    """Estimated bytes of one push's entry (the generic estimate is too slow for the thousands made per node).

    The keys in ``hit`` are those of ``hits`` (shared objects): the set adds only its own table.
    """
    return sys.getsizeof(entry) + sys.getsizeof(entry.hits) + _HIT_BYTES * len(entry.hits) + sys.getsizeof(entry.hit)


class PushChecker:
    """Swept checks of pushes against the walls and obstacle boxes, cached per push and obstacle pose.

    One checker serves one problem (a planning call, or an environment's planning contexts of one scenario); it is
    not thread-safe. Its entries are valid in every world state: a push's entry says, per obstacle pose, whether
    it hits that obstacle.
    """

    def __init__(self, problem: Problem, config: CollisionConfig, cache: CacheTable | None = None) -> None:
        """Checks for ``problem`` with the clearances of ``config``, cached in ``cache`` (default: unbounded)."""
        self.problem = problem
        self.config = config
        self._cache = (
            unbounded_table("push", sizer=_entry_nbytes) if cache is None else cache.child("push", sizer=_entry_nbytes)
        )
        #: Pushes swept at full resolution so far (what the cache saves shows here).
        self.n_swept = 0

    def _attachments(self, batch: PushBatch) -> tuple[Attached, Attached]:
        return push_attachments(self.problem.spec, self.problem.sizes[batch.box], batch.side, self.config)

    def _sweep(self, batch: PushBatch, obstacles: Obstacles) -> SweepResult:
        attached = self._attachments(batch)
        bounds, wall_clearance = self.problem.bounds, self.config.wall_clearance
        # A coarse pass rejects the many long looping paths that leave the workspace before the fine pass samples
        # them densely (a coarse miss is caught by the fine pass, which decides).
        poses, pid = sample_flat(batch.paths, COARSE_STEP)
        coarse = sweep(poses, pid, len(batch), attached, Obstacles.empty(), bounds, wall_clearance)
        keep = np.flatnonzero(~coarse.wall)
        wall = coarse.wall.copy()
        hits = np.zeros((len(batch), len(obstacles)), dtype=bool)
        if len(keep):
            sub = batch.take(keep)
            poses, pid = sample_flat(sub.paths, self.config.sample_step)
            fine = sweep(poses, pid, len(sub), tuple(a.take(keep) for a in attached), obstacles, bounds, wall_clearance)
            wall[keep] = fine.wall
            hits[keep] = fine.hits
        self.n_swept += len(keep)
        return SweepResult(wall, hits)

    def check(
        self, batch: PushBatch, poses: ArrayLike, ignore: ArrayLike, keys: Sequence[bytes] | None = None
    ) -> SweepResult:
        """Swept check of pushes against the walls and every box not ignored, through the cache.

        Args:
            batch: The pushes.
            poses: ``(n, 3)`` poses of every box of the problem (the world state).
            ignore: ``(P, n)`` boxes each push may overlap (the pushed box, the box it is pushed into).
            keys: The batch's :meth:`PushBatch.keys`, if the caller has them already.

        Returns:
            Wall flags ``(P,)`` and hits ``(P, n)`` (``False`` in ignored columns; rows of pushes that leave the
            workspace are not checked against boxes and hold ``False``).
        """
        P = len(batch)
        pose_arr = np.asarray(poses, dtype=float)
        ign = np.asarray(ignore, dtype=bool)
        n = len(pose_arr)
        sizes = self.problem.sizes
        okeys = [p.tobytes() + s.tobytes() for p, s in zip(pose_arr, sizes, strict=True)]
        column = {k: j for j, k in enumerate(okeys)}
        every = column.keys()
        if keys is None:
            keys = batch.keys()
        entries: list[_Entry | None] = [self._cache.get(k) for k in keys]
        new = [i for i, e in enumerate(entries) if e is None]
        if new:
            res = self._sweep(batch.take(new), Obstacles.from_poses(pose_arr, sizes))
            for row, i in enumerate(new):
                flags = res.hits[row].tolist()
                entry = _Entry(bool(res.wall[row]), dict(zip(okeys, flags, strict=True)),
                               {k for k, f in zip(okeys, flags, strict=True) if f})  # fmt: skip
                self._cache[keys[i]] = entry
                entries[i] = entry
        # Pushes checked before, against boxes that have moved since (new obstacle poses). Most rows know every
        # obstacle already: a set comparison decides that without a loop over the obstacles.
        missing_rows: list[int] = []
        missing_obs: set[int] = set()
        for i, e in enumerate(entries):
            assert e is not None
            if e.wall or every <= e.hits.keys():
                continue
            gaps = [column[k] for k in every - e.hits.keys()]
            gaps = [j for j in gaps if not ign[i, j]]
            if gaps:
                missing_rows.append(i)
                missing_obs.update(gaps)
        if missing_rows:
            cols = sorted(missing_obs)
            res = self._sweep(batch.take(missing_rows), Obstacles.from_poses(pose_arr[cols], sizes[cols]))
            for row, i in enumerate(missing_rows):
                e = entries[i]
                assert e is not None
                for c, j in enumerate(cols):
                    flag = bool(res.hits[row, c])
                    e.hits[okeys[j]] = flag
                    if flag:
                        e.hit.add(okeys[j])
                self._cache.resize(keys[i])
        wall = np.zeros(P, dtype=bool)
        hits = np.zeros((P, n), dtype=bool)
        for i, e in enumerate(entries):
            assert e is not None
            wall[i] = e.wall
            if not e.wall and e.hit and not e.hit.isdisjoint(every):
                for k in e.hit:
                    col = column.get(k)
                    if col is not None:
                        hits[i, col] = True
        hits &= ~ign
        return SweepResult(wall, hits)

    def hits(self, batch: PushBatch, poses: ArrayLike) -> SweepResult:
        """Uncached full result (walls, per-box hits) of pushes against boxes at ``poses``, e.g. to name blockers."""
        return self._sweep(batch, Obstacles.from_poses(np.asarray(poses, dtype=float), self.problem.sizes))
