"""Reeds-Shepp shortest paths for a car that drives forward and backward (DESIGN section 5.3).

A Reeds-Shepp path joins two poses with at most five segments, each a left turn ``L``, a right turn ``R`` (both
at the minimum turning radius ``r``) or a straight ``S``, driven forward (positive length) or in reverse
(negative length). Reeds and Shepp (1990) showed that a shortest path is one of 48 words in 9 families
(``C|C|C``, ``CC|C``, ``C|CC``, ``CSC``, ``CCu|CuC``, ``C|CuCu|C``, ``C|C(pi/2)SC`` and its reverse, and
``C|C(pi/2)SC(pi/2)|C``); every word follows from 8 base formulas (their equations 8.1-8.11) by three symmetries
of the normalised problem:

* time flip ``(x, y, phi) -> (-x, y, -phi)``: the same word with every length negated;
* reflection ``(x, y, phi) -> (x, -y, -phi)``: ``L`` and ``R`` swapped;
* backwards ``(x, y, phi) -> (x cos phi + y sin phi, x sin phi - y cos phi, phi)``: the segments in reverse order
  (used for the families that are not their own reverse: ``C|C|C`` and ``C|CSC``).

This gives 44 candidate formulas (some words appear twice); the shortest valid candidate is the answer. Everything
is vectorised over ``N`` start/goal pairs, because the transit heuristic evaluates many at once.

Units: metres and radians; segment lengths are signed arc lengths in metres (negative: reverse).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relopush_env.geometry import HALF_PI, MAX_SAMPLE_SPACING, BoolArray, FloatArray, wrap_angle

IntArray = NDArray[np.int64]

SegmentKind = Literal["L", "S", "R"]
_KIND: dict[str, SegmentKind] = {"L": "L", "S": "S", "R": "R"}

#: Tolerance (normalised units) of the sign conditions of the formulas: a segment of -1e-10 counts as zero.
_ZERO = 1e-10
#: Largest distance (metres plus radians) between where a path's segments end and its goal.
_END_TOL = 1e-6
#: Segments shorter than this (metres) are dropped from results and samples.
_MIN_SEGMENT = 1e-12


@dataclass(frozen=True)
class Segment:
    """One segment of a Reeds-Shepp path.

    Attributes:
        kind: ``"L"`` (left turn), ``"S"`` (straight) or ``"R"`` (right turn).
        length: Signed arc length, metres: positive forward, negative reverse.
    """

    kind: SegmentKind
    length: float

    @property
    def direction(self) -> int:
        """+1 forward, -1 reverse."""
        return 1 if self.length >= 0.0 else -1


@dataclass(frozen=True)
class ReedsSheppPath:
    """A shortest Reeds-Shepp path between two poses.

    Attributes:
        start: Start pose ``(x, y, yaw)``.
        goal: Goal pose ``(x, y, yaw)``.
        radius: Turning radius of the turns, metres.
        segments: The non-empty segments in driving order.
        length: Total length (sum of absolute segment lengths), metres.
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    radius: float
    segments: tuple[Segment, ...]
    length: float

    @property
    def word(self) -> str:
        """The word with directions, e.g. ``"L+S+R-"``."""
        return "".join(f"{s.kind}{'+' if s.length >= 0.0 else '-'}" for s in self.segments)

    @property
    def n_cusps(self) -> int:
        """Number of direction switches along the path."""
        dirs = [s.direction for s in self.segments]
        return sum(1 for a, b in itertools.pairwise(dirs) if a != b)

    def sample(self, step: float = MAX_SAMPLE_SPACING) -> FloatArray:
        """Poses along the path at most ``step`` apart (arc length), with a direction flag.

        Args:
            step: Largest arc length between consecutive samples, metres (> 0).

        Returns:
            ``(M, 4)`` rows ``[x, y, yaw, dir]``. Row 0 is exactly the start and the last row exactly the goal;
            ``dir`` of row ``i > 0`` is the direction of travel from row ``i - 1`` to row ``i`` (+1 forward,
            -1 reverse) and row 0 repeats the direction of the first motion. Every segment end (cusps included)
            is a sample.
        """
        return sample_segments(self.start, self.goal, self.segments, self.radius, step)


@dataclass(frozen=True)
class ReedsSheppBatch:
    """Shortest Reeds-Shepp paths of ``N`` start/goal pairs.

    Attributes:
        starts: Start poses ``(N, 3)``.
        goals: Goal poses ``(N, 3)``.
        radius: Turning radius, metres.
        lengths: Shortest lengths ``(N,)``, metres.
        candidates: Index of the winning candidate formula per pair ``(N,)`` (see :data:`CANDIDATE_WORDS`).
        segment_lengths: Signed segment lengths ``(N, 5)``, metres, zero-padded after the word's segments.
    """

    starts: FloatArray
    goals: FloatArray
    radius: float
    lengths: FloatArray
    candidates: IntArray
    segment_lengths: FloatArray

    def __len__(self) -> int:
        return len(self.lengths)

    def path(self, i: int) -> ReedsSheppPath:
        """The ``i``-th pair's path as a :class:`ReedsSheppPath`."""
        kinds = CANDIDATE_WORDS[int(self.candidates[i])]
        segs = tuple(
            Segment(_KIND[k], float(s))
            for k, s in zip(kinds, self.segment_lengths[i, : len(kinds)], strict=True)
            if abs(s) > _MIN_SEGMENT
        )
        start = (float(self.starts[i, 0]), float(self.starts[i, 1]), float(self.starts[i, 2]))
        goal = (float(self.goals[i, 0]), float(self.goals[i, 1]), float(self.goals[i, 2]))
        return ReedsSheppPath(start, goal, self.radius, segs, float(self.lengths[i]))


# --------------------------------------------------------------------------------------------------- base formulas
# The base formulas take normalised goal coordinates (x, y, phi) in the start frame (radius 1) and give the segment
# parameters (angles for turns, lengths for straights, in units of the radius) and a validity mask. Their words are
# the "+" forms of the paper; the symmetries above give the others. All formulas are evaluated together on the
# stacked symmetric images ``(8, N)`` of the goals, sharing the two circle-centre offsets they are built on, so that
# one call costs a fixed, small number of numpy operations whatever N is.

_PI = math.pi
_TWO_PI = 2.0 * math.pi

# (base word, whether the backwards symmetry adds new words), in evaluation order.
_FORMULAS = (
    ("LSL", False),  # 8.1
    ("LSR", False),  # 8.2
    ("LRL", True),  # 8.3: C|C|C and C|CC (the last turn in either direction)
    ("LRLR", False),  # 8.7: C Cu|Cu C, parameters t, u, -u, v
    ("LRLR", False),  # 8.8: C|Cu Cu|C, parameters t, u, u, v
    ("LRSL", True),  # 8.9: C|C(pi/2) S C, parameters t, -pi/2, u, v
    ("LRSR", True),  # 8.10: same shape, parameters t, -pi/2, u, v
    ("LRSLR", False),  # 8.11: C|C(pi/2) S C(pi/2)|C, parameters t, -pi/2, u, -pi/2, v
)


def _wrap(a: FloatArray) -> FloatArray:
    # Inline of geometry.wrap_angle (to (-pi, pi]) without its array conversion: this is the hot loop.
    return _PI - np.mod(_PI - a, _TWO_PI)


def _tau_omega(
    u: FloatArray, v: FloatArray, xi: FloatArray, eta: FloatArray, phi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The first and last turn angles of the four-turn words (paper, section 8.7)."""
    delta = _wrap(u - v)
    a = np.sin(u) - np.sin(delta)
    b = np.cos(u) - np.cos(delta) - 1.0
    t1 = np.arctan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (np.cos(delta) - np.cos(v) - np.cos(u)) + 3.0
    tau = _wrap(np.where(t2 < 0.0, t1 + _PI, t1))
    omega = _wrap(tau - u + v - phi)
    return tau, omega


def _invalid(ok: BoolArray, n_segments: int) -> tuple[list[FloatArray], BoolArray, FloatArray]:
    """The entry of a skipped formula: zero parameters, nowhere valid."""
    zero = np.zeros(ok.shape)
    return [zero] * n_segments, np.zeros(ok.shape, dtype=bool), zero


def _formulas(xs: FloatArray, ys: FloatArray, ps: FloatArray) -> list[tuple[list[FloatArray], BoolArray, FloatArray]]:
    """Parameters, validity and lengths of the 8 base formulas on the symmetric images ``(8, N)``.

    Formulas without a backwards symmetry use the first 4 images only; each entry is ``(params, valid, length)``
    with params a list of ``(k, N)`` arrays (k = 4 or 8) in the base word's segment order and the normalised
    length ``(k, N)``. Where a formula is valid the signs of its parameters are known, so the length is a signed
    sum (the sign conditions hold to ``_ZERO``) rather than a sum of absolute values.
    """
    sp, cp = np.sin(ps), np.cos(ps)
    # Offsets of the goal's left-turn circle centre (a) and right-turn circle centre (b) from the start's left one.
    xa, ya = xs - sp, ys - 1.0 + cp
    ra, ta = np.hypot(xa, ya), np.arctan2(ya, xa)
    xb, yb = xs + sp, ys - 1.0 - cp
    rb2 = xb * xb + yb * yb
    rb, tb = np.sqrt(rb2), np.arctan2(yb, xb)
    x4b, y4b, rb4, rb24, tb4, p4 = xb[:4], yb[:4], rb[:4], rb2[:4], tb[:4], ps[:4]
    out: list[tuple[list[FloatArray], BoolArray, FloatArray]] = []

    # 8.1 L+S+L+
    t, u = ta[:4], ra[:4]
    v = _wrap(p4 - t)
    out.append(([t, u, v], (t >= -_ZERO) & (v >= -_ZERO), t + u + v))

    # 8.2 L+S+R+
    ok = rb24 >= 4.0
    u = np.sqrt(np.maximum(rb24 - 4.0, 0.0))
    t = _wrap(tb4 + np.arctan2(2.0, u))
    v = _wrap(t - p4)
    out.append(([t, u, v], ok & (t >= -_ZERO) & (v >= -_ZERO), t + u + v))

    # The turn-only families exist for near goals only; when no pair of the batch qualifies they are skipped (their
    # entry is then all invalid), which saves most of the work for far goals.

    # 8.3 L+R-L
    ok = ra <= 4.0
    if ok.any():
        u = -2.0 * np.arcsin(np.minimum(ra, 4.0) * 0.25)
        t = _wrap(ta + 0.5 * u + _PI)
        v = _wrap(ps - t + u)
        out.append(([t, u, v], ok & (t >= -_ZERO) & (u <= _ZERO), t - u + np.abs(v)))
    else:
        out.append(_invalid(ok, 3))

    # 8.7 L+R+L-R-
    rho = 0.25 * (2.0 + rb4)
    ok = rho <= 1.0
    if ok.any():
        u = np.arccos(np.minimum(rho, 1.0))
        t, v = _tau_omega(u, -u, x4b, y4b, p4)
        out.append(([t, u, -u, v], ok & (t >= -_ZERO) & (v <= _ZERO), t + 2.0 * u - v))
    else:
        out.append(_invalid(ok, 4))

    # 8.8 L+R-L-R+
    rho = (20.0 - rb24) * (1.0 / 16.0)
    ok = (rho >= 0.0) & (rho <= 1.0)
    if ok.any():
        u = -np.arccos(np.clip(rho, 0.0, 1.0))
        ok &= u >= -HALF_PI
        t, v = _tau_omega(u, u, x4b, y4b, p4)
        out.append(([t, u, u, v], ok & (t >= -_ZERO) & (v >= -_ZERO), t - 2.0 * u + v))
    else:
        out.append(_invalid(ok, 4))

    quarter = np.full_like(ps, -HALF_PI)

    # 8.9 L+R-S-L-
    ok = ra >= 2.0
    r = np.sqrt(np.maximum(ra * ra - 4.0, 0.0))
    u = 2.0 - r
    t = _wrap(ta + np.arctan2(r, -2.0))
    v = _wrap(ps - HALF_PI - t)
    out.append(([t, quarter, u, v], ok & (t >= -_ZERO) & (u <= _ZERO) & (v <= _ZERO), t + HALF_PI - u - v))

    # 8.10 L+R-S-R-: polar coordinates of (-yb, xb), i.e. the b offset turned by +pi/2.
    ok = rb >= 2.0
    t = _wrap(tb + HALF_PI)
    u = 2.0 - rb
    v = _wrap(t + HALF_PI - ps)
    out.append(([t, quarter, u, v], ok & (t >= -_ZERO) & (u <= _ZERO) & (v <= _ZERO), t + HALF_PI - u - v))

    # 8.11 L+R-S-L-R+
    u = 4.0 - np.sqrt(np.maximum(rb24 - 4.0, 0.0))
    ok = (rb24 >= 4.0) & (u <= _ZERO)
    t = _wrap(np.arctan2((4.0 - u) * x4b - 2.0 * y4b, -2.0 * x4b + (u - 4.0) * y4b))
    v = _wrap(t - p4)
    q4 = quarter[:4]
    out.append(([t, q4, u, q4, v], ok & (t >= -_ZERO) & (v >= -_ZERO), t + _PI - u + v))
    return out


_SWAP = str.maketrans("LR", "RL")


def _candidate_words() -> tuple[str, ...]:
    """The word of every candidate, formula-major, then transform index ``4 backwards + 2 reflect + flip``."""
    out = []
    for word, has_back in _FORMULAS:
        for transform in range(8 if has_back else 4):
            w = word.translate(_SWAP) if transform & 2 else word
            out.append(w[::-1] if transform & 4 else w)
    return tuple(out)


#: The word (segment kinds in driving order) of every candidate formula, indexed like ``ReedsSheppBatch.candidates``.
CANDIDATE_WORDS: tuple[str, ...] = _candidate_words()
N_CANDIDATES = len(CANDIDATE_WORDS)
_FORMULA_OFFSETS = tuple(int(v) for v in np.cumsum([0] + [8 if b else 4 for _, b in _FORMULAS])[:-1])


# Signs of x, y and phi in the images of index 2 reflect + flip (flip negates x and phi, reflect y and phi).
_SIGN_X = np.array([1.0, -1.0, 1.0, -1.0])[None, :, None]
_SIGN_Y = np.array([1.0, 1.0, -1.0, -1.0])[None, :, None]
_SIGN_P = np.array([1.0, -1.0, -1.0, 1.0])[None, :, None]


def _transformed_inputs(x: FloatArray, y: FloatArray, phi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The 8 symmetric images ``(8, N)`` of normalised goals, indexed ``4 backwards + 2 reflect + flip``."""
    n = len(x)
    c, s = np.cos(phi), np.sin(phi)
    # (2, 4, N): [base, backwards] x the four sign patterns; reshaped, row 4 backwards + 2 reflect + flip.
    xs = np.concatenate([x, x * c + y * s]).reshape(2, 1, n) * _SIGN_X
    ys = np.concatenate([y, x * s - y * c]).reshape(2, 1, n) * _SIGN_Y
    ps = np.concatenate([phi, phi]).reshape(2, 1, n) * _SIGN_P
    return xs.reshape(8, n), ys.reshape(8, n), ps.reshape(8, n)


def _candidate_lengths(
    x: FloatArray, y: FloatArray, phi: FloatArray
) -> tuple[FloatArray, list[tuple[list[FloatArray], BoolArray, FloatArray]]]:
    """Normalised lengths ``(C, N)`` of every candidate (inf where invalid) and the raw formula outputs."""
    outputs = _formulas(*_transformed_inputs(x, y, phi))
    # A candidate's length does not depend on the symmetry that produced it: it is the length of its image.
    lengths = np.concatenate([np.where(ok, length, np.inf) for _, ok, length in outputs])
    return lengths, outputs


def _normalised_goals(starts: ArrayLike, goals: ArrayLike, radius: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    s = np.atleast_2d(np.asarray(starts, dtype=float))
    g = np.atleast_2d(np.asarray(goals, dtype=float))
    s, g = np.broadcast_arrays(s, g)
    dx, dy = g[:, 0] - s[:, 0], g[:, 1] - s[:, 1]
    c, sn = np.cos(s[:, 2]), np.sin(s[:, 2])
    x = (c * dx + sn * dy) / radius
    y = (-sn * dx + c * dy) / radius
    phi = wrap_angle(g[:, 2] - s[:, 2])
    return x, y, phi


def _check_radius(radius: float) -> None:
    if not (math.isfinite(radius) and radius > 0.0):
        raise ValueError(f"radius must be a finite number > 0, got {radius!r}")


def reeds_shepp_lengths(starts: ArrayLike, goals: ArrayLike, radius: float) -> FloatArray:
    """Shortest Reeds-Shepp path lengths of start/goal pairs (obstacle-free), vectorised.

    Args:
        starts: Start poses ``(N, 3)`` or ``(3,)``.
        goals: Goal poses ``(N, 3)`` or ``(3,)``, broadcast against ``starts``.
        radius: Minimum turning radius, metres.

    Returns:
        Lengths ``(N,)``, metres.
    """
    _check_radius(radius)
    lengths, _ = _candidate_lengths(*_normalised_goals(starts, goals, radius))
    return np.asarray(lengths.min(axis=0) * radius)


def reeds_shepp_batch(starts: ArrayLike, goals: ArrayLike, radius: float) -> ReedsSheppBatch:
    """Shortest Reeds-Shepp paths of start/goal pairs, vectorised.

    Ties between candidate formulas go to the first in :data:`CANDIDATE_WORDS` order (deterministic).

    Args:
        starts: Start poses ``(N, 3)`` or ``(3,)``.
        goals: Goal poses ``(N, 3)`` or ``(3,)``, broadcast against ``starts``.
        radius: Minimum turning radius, metres.
    """
    _check_radius(radius)
    s = np.atleast_2d(np.asarray(starts, dtype=float))
    g = np.atleast_2d(np.asarray(goals, dtype=float))
    s, g = np.broadcast_arrays(s, g)
    lengths, outputs = _candidate_lengths(*_normalised_goals(s, g, radius))
    best = np.argmin(lengths, axis=0)
    n = len(best)
    idx = np.arange(n)
    segs = np.zeros((n, 5))
    formula = np.searchsorted(_FORMULA_OFFSETS, best, side="right") - 1
    for i in range(n):
        f = int(formula[i])
        transform = int(best[i]) - _FORMULA_OFFSETS[f]
        p = [float(q[transform, i]) for q in outputs[f][0]]  # the image's parameters
        if transform & 1:  # time flip: every length negated
            p = [-v for v in p]
        if transform & 4:  # backwards: segments in reverse order
            p.reverse()
        segs[i, : len(p)] = p
    return ReedsSheppBatch(
        starts=np.array(s),
        goals=np.array(g),
        radius=float(radius),
        lengths=lengths[best, idx] * radius,
        candidates=best.astype(np.int64),
        segment_lengths=segs * radius,
    )


def shortest_path(start: ArrayLike, goal: ArrayLike, radius: float) -> ReedsSheppPath:
    """The shortest Reeds-Shepp path from ``start`` to ``goal`` (poses ``(3,)``) at turning radius ``radius`` (m)."""
    return reeds_shepp_batch(start, goal, radius).path(0)


# --------------------------------------------------------------------------------------------------- sampling


def segment_end(
    pose: tuple[float, float, float], kind: str, length: float, radius: float
) -> tuple[float, float, float]:
    """The pose reached by driving one segment (signed ``length`` metres) from ``pose``, in closed form."""
    x, y, yaw = pose
    if kind == "S":
        return (x + length * math.cos(yaw), y + length * math.sin(yaw), yaw)
    kappa = (1.0 if kind == "L" else -1.0) / radius
    yaw1 = yaw + kappa * length
    return (
        x + (math.sin(yaw1) - math.sin(yaw)) / kappa,
        y + (math.cos(yaw) - math.cos(yaw1)) / kappa,
        float(wrap_angle(yaw1)),
    )


def sample_segments(
    start: ArrayLike, goal: ArrayLike, segments: tuple[Segment, ...], radius: float, step: float
) -> FloatArray:
    """Sample a sequence of L/S/R segments from ``start`` at most ``step`` metres apart.

    Args:
        start: Start pose ``(3,)``.
        goal: The pose the segments end at ``(3,)``; the last row is set to it exactly (it differs from the
            integrated end by rounding only).
        segments: Segments in driving order.
        radius: Turning radius of the turns, metres.
        step: Largest arc length between samples, metres.

    Returns:
        ``(M, 4)`` rows ``[x, y, yaw, dir]`` (see :meth:`ReedsSheppPath.sample`).
    """
    kinds = "".join(seg.kind for seg in segments)
    lengths = np.array([[seg.length for seg in segments]]).reshape(1, len(segments))
    rows, _ = _sample_many(np.asarray(start, dtype=float)[None, :3], np.asarray(goal, dtype=float)[None, :3],
                           [kinds], lengths, radius, step)  # fmt: skip
    return rows


def sample_batch(batch: ReedsSheppBatch, indices: ArrayLike, step: float) -> tuple[FloatArray, IntArray]:
    """Sample several paths of a batch at once (see :meth:`ReedsSheppPath.sample`).

    Args:
        batch: The paths.
        indices: Which pairs of the batch, ``(n,)``.
        step: Largest arc length between samples, metres.

    Returns:
        The rows of all the paths one after the other ``(M, 4)`` and where each path starts, ``(n + 1,)``
        (path ``i`` is ``rows[starts[i]:starts[i + 1]]``).
    """
    idx = np.asarray(indices, dtype=np.intp).reshape(-1)
    words = [CANDIDATE_WORDS[int(c)] for c in batch.candidates[idx]]
    return _sample_many(batch.starts[idx], batch.goals[idx], words, batch.segment_lengths[idx], batch.radius, step)


def _sample_many(
    starts: FloatArray, goals: FloatArray, words: list[str], lengths: FloatArray, radius: float, step: float
) -> tuple[FloatArray, IntArray]:
    """Samples of ``n`` paths given as words and signed segment lengths ``(n, k)`` (zero-padded), vectorised."""
    if not step > 0.0:
        raise ValueError(f"step must be > 0, got {step!r}")
    if lengths.shape[1] == 0:  # no segments at all: one zero-length straight keeps the shapes regular
        lengths, words = np.zeros((len(lengths), 1)), ["S"] * len(lengths)
    n, k = lengths.shape
    seg = np.where(np.abs(lengths) > _MIN_SEGMENT, lengths, 0.0)
    sign = {"L": 1.0, "R": -1.0, "S": 0.0}
    kappa = np.array([[sign[w[j]] if j < len(w) else 0.0 for j in range(k)] for w in words]).reshape(n, k) / radius
    # Start pose of every segment, in closed form, segment by segment for all paths at once.
    heads = np.empty((n, k, 3))
    pose = starts.copy()
    for j in range(k):
        heads[:, j] = pose
        pose = _advance(pose, kappa[:, j], seg[:, j])
    # The segments must end at the goal (then the last row can be set to it exactly): a guard against bad input.
    miss = np.hypot(pose[:, 0] - goals[:, 0], pose[:, 1] - goals[:, 1]) + np.abs(wrap_angle(pose[:, 2] - goals[:, 2]))
    if n and float(miss.max()) > _END_TOL:
        i = int(np.argmax(miss))
        raise ValueError(f"the segments of path {i} end {float(miss[i]):.3g} (m + rad) away from its goal")
    counts = np.where(seg != 0.0, np.maximum(1, np.ceil(np.abs(seg) / step - 1e-9)), 0).astype(np.intp)
    per_path = counts.sum(axis=1)
    offsets = np.concatenate([[0], np.cumsum(per_path + 1)]).astype(np.intp)
    rows = np.empty((int(offsets[-1]), 4))
    first = offsets[:-1]
    rows[first, :3] = starts
    flat_counts = counts.reshape(-1)
    m = int(flat_counts.sum())
    if m:
        owner = np.repeat(np.arange(n * k), flat_counts)  # the segment of every sample
        within = np.arange(m) - np.repeat(np.cumsum(flat_counts) - flat_counts, flat_counts) + 1  # 1..count
        sv = within * (seg.reshape(-1) / np.maximum(flat_counts, 1))[owner]
        at = _advance(heads.reshape(-1, 3)[owner], kappa.reshape(-1)[owner], sv)
        # Sample rows: every row that is not a path's first row, in order.
        slots = np.ones(len(rows), dtype=bool)
        slots[first] = False
        rows[slots, :3] = at
        rows[slots, 3] = np.sign(seg.reshape(-1))[owner]
    # Row 0 of each path: the direction of its first motion (forward for an empty path).
    lead = np.where(seg != 0.0, np.sign(seg), 0.0)
    first_dir = lead[np.arange(n), np.argmax(lead != 0.0, axis=1)]
    rows[first, 3] = np.where(first_dir != 0.0, first_dir, 1.0)
    rows[offsets[1:] - 1, :3] = goals
    return rows, offsets


def _advance(pose: FloatArray, kappa: FloatArray, s: FloatArray) -> FloatArray:
    """Poses ``(m, 3)`` after driving signed arc lengths ``s`` at curvatures ``kappa`` (0: straight), closed form."""
    yaw0 = pose[:, 2]
    yaw = yaw0 + kappa * s
    straight = kappa == 0.0
    inv = 1.0 / np.where(straight, 1.0, kappa)
    out = np.empty_like(pose)
    out[:, 0] = pose[:, 0] + np.where(straight, s * np.cos(yaw0), (np.sin(yaw) - np.sin(yaw0)) * inv)
    out[:, 1] = pose[:, 1] + np.where(straight, s * np.sin(yaw0), (np.cos(yaw0) - np.cos(yaw)) * inv)
    out[:, 2] = wrap_angle(yaw)
    return out
