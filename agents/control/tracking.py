"""Path tracking for the car-like pusher: gear segments of plan paths and a rear-axle feedback tracker.

A plan path (DESIGN section 3) is a polyline of rear-axle poses sampled at most 0.05 m apart. A transit path
changes gear at cusps (where the ``dir`` flag changes); :func:`split_at_cusps` cuts it into :class:`Segment`
pieces of one gear each, which the robot drives one after the other, stopping at every cusp. A push path is one
forward segment (:func:`push_segment`).

:class:`PathTracker` drives one segment with simple-car commands held for a control period ``dt``:

* **Steering**: the rear-wheel feedback law of Samson (also in Paden et al. 2016, "A survey of motion planning and
  control techniques for self-driving urban vehicles", section V.B), written per metre driven. With ``e`` the
  lateral offset from the path (left positive), ``theta_e`` the heading error and ``kappa`` the path curvature,
  the commanded curvature is ``kappa cos(theta_e) / (1 - kappa e) - k_heading g theta_e - k_lateral e
  sin(theta_e) / theta_e`` for gear ``g`` (+1 forward, -1 reverse). The Lyapunov function ``k_lateral e^2 / 2 +
  theta_e^2 / 2`` then decreases at ``-k_heading |v| theta_e^2`` in either gear. Because a command is held for
  ``dt``, ``kappa`` is the mean curvature of the path over the distance the next command drives (its heading change
  over that distance), so the heading lands where the path's does even when the path switches from an arc to a
  line inside the period. The steering angle is clipped to the segment's limit (``steer_limit_push`` while pushing:
  the planner assumes radius >= ``r_push``; DESIGN section 2).
* **Speed**: the nominal speed of the segment, ramped up at ``accel`` from rest and down at ``decel`` towards the
  end (:meth:`PathTracker.braking_speed`, about ``sqrt(2 decel d)`` with ``d`` the distance left), and never more
  than ``d / dt``: the last command of a segment covers exactly the distance left, so the robot stops on the final
  pose instead of overshooting it.
  Braking gently matters while pushing: a box riding on the bumper keeps sliding after the car stops, by
  ``v^2 / (2 mu g)`` (1 cm from 0.28 m/s with ``mu`` = 0.4).

Progress along the segment is the projection of the rear axle onto the polyline, searched forward from the last
projection only (paths may pass near themselves), so progress never jumps ahead to a later part of the path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.config import check_fields, check_range
from relopush_env.geometry import FloatArray, wrap_angle

#: Samples of the path searched ahead of the last projection (0.05 m apart: 1 m ahead).
_SEARCH_AHEAD = 20


@dataclass(frozen=True)
class TrackerConfig:
    """Gains and limits of :class:`PathTracker` (the ``tracking`` part of ``configs/agents/expert.yaml``).

    Attributes:
        k_heading: Heading-error gain, 1/m (curvature per radian of heading error).
        k_lateral: Lateral-error gain, 1/m^2 (curvature per metre of offset); ``k_heading^2 / 4`` is critically
            damped in distance driven.
        accel: Speed ramp-up from rest, m/s^2.
        decel: Braking towards the end of a segment, m/s^2.
        arrive_tol: Distance left along the segment below which it is driven, metres.
        max_steps_factor: Bound on the commands of a segment: this times the segment's nominal driving time
            (plus a fixed allowance for braking), in control periods.
    """

    k_heading: float = 3.0
    k_lateral: float = 2.25
    accel: float = 0.5
    decel: float = 0.5
    arrive_tol: float = 5e-4
    max_steps_factor: float = 3.0

    def __post_init__(self) -> None:
        check_fields(self, "expert tracking", ("k_heading", "k_lateral", "accel", "decel", "arrive_tol"), 0.0,
                     open_low=True)  # fmt: skip
        check_range("expert tracking", "max_steps_factor", self.max_steps_factor, 1.0)


@dataclass(frozen=True, eq=False)
class Segment:
    """A piece of path driven in one gear.

    Attributes:
        poses: Read-only rear-axle poses ``(M, 3)``, ``M >= 2``, metres and radians.
        gear: +1 forward, -1 reverse.
        s: Read-only arc length at each pose from the first, metres ``(M,)``.
    """

    poses: FloatArray
    gear: int
    s: FloatArray

    @classmethod
    def from_poses(cls, poses: ArrayLike, gear: int) -> Segment:
        """A segment through ``poses`` ``(M, >=3)``; arc length between samples is the joining circular arc."""
        p = np.array(np.asarray(poses, dtype=float)[:, :3])
        if p.ndim != 2 or len(p) < 2:
            raise ValueError(f"a segment needs at least two poses, got shape {p.shape}")
        if gear not in (1, -1):
            raise ValueError(f"gear must be +1 or -1, got {gear!r}")
        chord = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
        half = 0.5 * np.abs(wrap_angle(np.diff(p[:, 2])))
        factor = np.where(half > 1e-8, half / np.sin(np.maximum(half, 1e-8)), 1.0)
        s = np.concatenate([[0.0], np.cumsum(chord * factor)])
        p.setflags(write=False)
        s.setflags(write=False)
        return cls(p, int(gear), s)

    @property
    def length(self) -> float:
        """Arc length, metres."""
        return float(self.s[-1])

    @property
    def end(self) -> FloatArray:
        """The final pose ``(3,)``."""
        return np.asarray(self.poses[-1])

    def pose_at(self, s: float) -> FloatArray:
        """The pose at arc length ``s`` (clamped to the segment), interpolated between samples."""
        s = min(max(s, 0.0), self.length)
        i = int(np.searchsorted(self.s, s, side="right")) - 1
        i = min(max(i, 0), len(self.s) - 2)
        span = self.s[i + 1] - self.s[i]
        t = (s - self.s[i]) / span if span > 0.0 else 0.0
        a, b = self.poses[i], self.poses[i + 1]
        yaw = a[2] + t * float(wrap_angle(b[2] - a[2]))
        return np.array([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), float(wrap_angle(yaw))])

    def heading_change(self, s0: float, s1: float) -> float:
        """Heading change of the path from arc length ``s0`` to ``s1``, radians (unwrapped over the samples)."""
        lo, hi = (s0, s1) if s0 <= s1 else (s1, s0)
        lo, hi = max(lo, 0.0), min(hi, self.length)
        if hi <= lo:
            return 0.0
        inner = np.flatnonzero((self.s > lo) & (self.s < hi))
        knots = [self.pose_at(lo)[2], *(float(self.poses[k, 2]) for k in inner), self.pose_at(hi)[2]]
        total = float(np.sum(wrap_angle(np.diff(np.asarray(knots)))))
        return total if s0 <= s1 else -total

    def project(self, xy: ArrayLike, start: int = 0) -> tuple[float, int]:
        """Arc length of the point of the segment nearest to ``xy``, searched from sample ``start`` onwards.

        The first and last pieces are extended as lines beyond the ends, so a point behind the start projects
        to a negative arc length and one past the end beyond ``length``.

        Returns:
            The arc length (metres) and the index of the piece it lies on (the next search start).
        """
        q = np.asarray(xy, dtype=float)[:2]
        n_pieces = len(self.s) - 1
        lo = min(max(start, 0), n_pieces - 1)
        hi = min(lo + _SEARCH_AHEAD, n_pieces)
        a = self.poses[lo:hi, :2]
        b = self.poses[lo + 1 : hi + 1, :2]
        d = b - a
        dd = np.einsum("ij,ij->i", d, d)
        t = np.einsum("ij,ij->i", q - a, d) / np.where(dd > 0.0, dd, 1.0)
        first, last = lo == 0, hi == n_pieces
        t_lo = np.zeros_like(t)
        t_hi = np.ones_like(t)
        if first:
            t_lo[0] = -np.inf
        if last:
            t_hi[-1] = np.inf
        t = np.clip(t, t_lo, t_hi)
        dist = np.hypot(*(a + t[:, None] * d - q).T)
        k = int(np.argmin(dist))
        span = self.s[lo + k + 1] - self.s[lo + k]
        return float(self.s[lo + k] + t[k] * span), lo + k

    def tail(self, s_end: float, distance: float) -> Segment | None:
        """The piece of the segment from ``s_end - distance`` to ``s_end``, or ``None`` when it is too short."""
        s_end = min(max(s_end, 0.0), self.length)
        s_start = max(s_end - distance, 0.0)
        if s_end - s_start < 1e-3:
            return None
        inner = self.poses[(self.s > s_start) & (self.s < s_end)]
        poses = np.vstack([self.pose_at(s_start), inner, self.pose_at(s_end)])
        return Segment.from_poses(poses, self.gear)

    def reversed(self) -> Segment:
        """The same poses driven the other way in the other gear."""
        return Segment.from_poses(self.poses[::-1], -self.gear)


def split_at_cusps(path: ArrayLike) -> tuple[Segment, ...]:
    """Cut a transit path ``(M, 4)`` of rows ``[x, y, yaw, dir]`` into gear segments (DESIGN section 3).

    Row ``i`` carries the gear that reaches it from row ``i - 1`` (row 0 the gear of the first motion), so a
    segment ends at the last row of its gear and the next starts there. Pieces shorter than 0.1 mm are dropped.
    """
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        return ()
    gears = p[1:, 3]
    out: list[Segment] = []
    start = 0
    for i in range(1, len(p)):
        if i == len(p) - 1 or gears[i] != gears[i - 1]:
            seg = Segment.from_poses(p[start : i + 1], int(gears[i - 1]))
            if seg.length > 1e-4:
                out.append(seg)
            start = i
    return tuple(out)


def push_segment(path: ArrayLike) -> Segment | None:
    """A push path ``(M, 3)`` as one forward segment (``None`` when it has a single pose)."""
    p = np.asarray(path, dtype=float)
    return Segment.from_poses(p, 1) if len(p) >= 2 else None


@dataclass(frozen=True)
class TrackingCommand:
    """One command of the tracker and the errors it was computed from.

    Attributes:
        speed: Signed speed, m/s (0 when the segment is driven).
        steer: Steering angle, rad, positive left.
        remaining: Distance left along the segment, metres (negative past its end).
        lateral_error: Offset of the rear axle from the path, metres, left positive.
        heading_error: Robot heading minus path heading, rad.
        done: Whether the segment is driven (the distance left is within ``arrive_tol``).
    """

    speed: float
    steer: float
    remaining: float
    lateral_error: float
    heading_error: float
    done: bool


class PathTracker:
    """Drives one :class:`Segment` with simple-car commands (module docstring).

    Args:
        segment: The path to follow.
        config: Gains and limits.
        wheelbase: ``L``, metres.
        speed: Nominal speed of the segment, m/s (positive; the gear sets the sign).
        steer_limit: Largest steering angle on this segment, rad.
        dt: Control period (how long each command is held), seconds.
    """

    def __init__(
        self, segment: Segment, config: TrackerConfig, wheelbase: float, speed: float, steer_limit: float, dt: float
    ) -> None:
        self.segment = segment
        self.config = config
        self.wheelbase = wheelbase
        self.speed = speed
        self.steer_limit = steer_limit
        self.dt = dt
        self._piece = 0
        self._last_speed = 0.0
        braking = 2.0 * speed / config.decel + 2.0 * speed / config.accel
        self.max_steps = math.ceil(config.max_steps_factor * (segment.length / speed + braking) / dt) + 10

    def errors(self, pose: ArrayLike) -> tuple[float, float, float]:
        """Arc length of the projection (metres), lateral error (m, left positive), heading error (rad)."""
        p = np.asarray(pose, dtype=float)
        s, self._piece = self.segment.project(p[:2], self._piece)
        ref = self.segment.pose_at(s)
        if s > self.segment.length:
            # Past the end: the reference runs on along the final heading.
            extra = s - self.segment.length
            ref = ref + np.array([extra * math.cos(ref[2]), extra * math.sin(ref[2]), 0.0])
        elif s < 0.0:
            ref = ref + np.array([s * math.cos(ref[2]), s * math.sin(ref[2]), 0.0])
        c, si = math.cos(ref[2]), math.sin(ref[2])
        lateral = -si * (p[0] - ref[0]) + c * (p[1] - ref[1])
        heading = float(wrap_angle(p[2] - ref[2]))
        return s, lateral, heading

    def braking_speed(self, remaining: float) -> float:
        """Largest speed (m/s) from which commands slowing by ``decel * dt`` each stop within ``remaining`` metres.

        Speeds ``v, v - a dt, v - 2 a dt, ...`` held for ``dt`` each cover ``dt^2 a n (n + 1) / 2`` with
        ``n = v / (a dt)``; solving for ``v`` gives ``a dt (sqrt(1/4 + 2 d / (a dt^2)) - 1/2)``, the discrete
        counterpart of ``sqrt(2 a d)``, so the last commands of a segment slow down evenly to rest.
        """
        a_dt = self.config.decel * self.dt
        return a_dt * (math.sqrt(0.25 + 2.0 * remaining / (a_dt * self.dt)) - 0.5)

    def command(self, pose: ArrayLike) -> TrackingCommand:
        """The next command from the current rear-axle pose ``(3,)``."""
        cfg = self.config
        seg = self.segment
        s, e, th = self.errors(pose)
        remaining = seg.length - s
        if remaining <= cfg.arrive_tol:
            self._last_speed = 0.0
            return TrackingCommand(0.0, 0.0, remaining, e, th, True)
        v = min(
            self.speed,
            self._last_speed + cfg.accel * self.dt,
            self.braking_speed(remaining),
            remaining / self.dt,
        )
        ds = v * self.dt
        kappa = seg.gear * seg.heading_change(s, s + ds) / ds
        sinc = math.sin(th) / th if abs(th) > 1e-9 else 1.0
        ff = kappa * math.cos(th) / max(1.0 - kappa * e, 0.5)
        curvature = ff - cfg.k_heading * seg.gear * th - cfg.k_lateral * e * sinc
        steer = math.atan(self.wheelbase * curvature)
        steer = min(max(steer, -self.steer_limit), self.steer_limit)
        self._last_speed = v
        return TrackingCommand(seg.gear * v, steer, remaining, e, th, False)
