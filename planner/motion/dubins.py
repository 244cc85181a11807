"""Vectorised Dubins paths: all six words, the shortest word, classification, and exact poses along paths.

DESIGN section 5.1. Every function works on arrays of start/goal poses ``(N, 3)`` at once (a single pose
``(3,)`` broadcasts), because the planner evaluates thousands of pairs per call; there is no Python loop over
pairs. Poses are ``(x, y, yaw)`` in metres and radians, yaw counter-clockwise from +x, wrapped to (-pi, pi] on
output.

A Dubins path is a word of three segments of maximum curvature ``1 / radius`` (``L`` left, ``R`` right) or
straight (``S``); its parameters are the three segment lengths in metres. Internally the pair is put in the
normal form of Shkel and Lumelsky ("Classification of the Dubins set", 2001): ``d`` is the start-goal distance
over the radius, ``alpha`` and ``beta`` the start and goal headings relative to the start-goal line, and the
words' closed forms give the normalised segment lengths ``(t, p, q)``.

For speed (BENCHMARKS.md, "Dubins core") pairs are processed in blocks of a few thousand so that the temporaries
stay in cache, and only the left-turning words are written out: the right-turning words of a pair are the
left-turning words of its mirror image about the start-goal line, computed in the same array operations.
Tolerances: start and goal within ``1e-9 r`` and ``1e-9`` rad are the same pose (length 0), and arcs within
``1e-7`` rad of a full turn count as no turn, as in OMPL.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relopush_env.geometry import HALF_PI, MAX_SAMPLE_SPACING, BoolArray, FloatArray, Pose, wrap_angle

IntArray = NDArray[np.int64]

#: The six Dubins words; a word's index is its code.
WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
#: Codes of the words with a straight middle segment.
CSC = (0, 1, 2, 3)
LSL, RSR, LSR, RSL, RLR, LRL = range(6)

#: Turn direction of each segment of each word: +1 left, -1 right, 0 straight (rows follow ``WORDS``).
SEGMENT_TURNS: NDArray[np.float64] = np.array(
    [[1, 0, 1], [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [-1, 1, -1], [1, -1, 1]], dtype=float
)

_TWO_PI = 2.0 * math.pi
#: Arcs within this many radians of a full turn are no turn: rounding of ``theta - alpha``, amplified by the square
#: root where turning circles touch (straight of length ~sqrt(eps)), must not add a loop (OMPL uses 1e-7 too).
_ARC_SNAP = 1e-7
#: Rounding slack of the squared straight length (LSR, RSL) and of the cosine of the middle arc (CCC).
_ROOT_SLACK = 1e-12
#: Pairs per block: the temporaries of a block stay in cache (about 2x faster than one pass over 10^5 pairs).
_BLOCK = 4096
#: Normalised distance and heading difference below which start and goal are the same pose (length 0).
_COINCIDENT = 1e-9
#: Largest distance in metres (and rad) between a path's computed end and the goal it is snapped to.
_SNAP_TOLERANCE = 1e-6


@dataclass(frozen=True)
class WordTable:
    """Every Dubins word for every pair.

    Attributes:
        lengths: ``(..., 6)`` path lengths in metres, ``inf`` where the word has no solution.
        params: ``(..., 6, 3)`` segment lengths in metres (non-negative; zeros where the word has no solution).
    """

    lengths: FloatArray
    params: FloatArray


@dataclass(frozen=True)
class DubinsBatch:
    """The shortest Dubins word per pair.

    Attributes:
        lengths: ``(...)`` path lengths in metres.
        words: ``(...)`` word codes into :data:`WORDS` (ties go to the lower code).
        params: ``(..., 3)`` segment lengths in metres.
    """

    lengths: FloatArray
    words: IntArray
    params: FloatArray


@dataclass(frozen=True)
class DubinsClass:
    """Shkel-Lumelsky classification of pairs.

    Attributes:
        classes: ``(...)`` class ``10 * i + j`` (11 .. 44) for ``alpha`` in quadrant ``i`` and ``beta`` in
            quadrant ``j`` of [0, 2 pi) (quadrant 1 is [0, pi/2], 2 is (pi/2, pi], 3 is (pi, 3 pi/2], 4 the rest).
        words: ``(...)`` the CSC word the classification table names; it is the shortest word where the pair
            is long-path (:func:`is_long_path`) and carries no guarantee elsewhere.
    """

    classes: IntArray
    words: IntArray


class _NormalForm(NamedTuple):
    """A block of pairs in Shkel-Lumelsky normal form.

    Each array is ``(2, n)``: row 0 holds the pairs, row 1 their mirror images about the start-goal line
    (``alpha``, ``beta`` and the sines negated), whose left-turning words are the right-turning words of the
    pairs. ``alpha`` and ``beta`` are not wrapped (every use is modulo 2 pi), ``d`` is dimensionless,
    ``coincident`` is ``(n,)``.
    """

    d: FloatArray
    alpha: FloatArray
    beta: FloatArray
    sa: FloatArray
    ca: FloatArray
    sb: FloatArray
    cb: FloatArray
    coincident: BoolArray


class _Words(NamedTuple):
    """Normalised segment lengths ``(t, p, q)`` of the six words of a block.

    Each array is ``(6, n)`` with rows in the order of :data:`WORDS`; ``p`` is ``inf`` where a word has no
    solution.
    """

    t: FloatArray
    p: FloatArray
    q: FloatArray

    def lengths(self) -> FloatArray:
        """Normalised lengths ``(6, n)``, ``inf`` where a word has no solution."""
        total = self.t + self.p
        total += self.q
        return total


def _mod2pi(x: FloatArray) -> FloatArray:
    """Angles mapped to [0, 2 pi) in place, with values within ``_ARC_SNAP`` of a full turn snapped to 0."""
    k = x + _ARC_SNAP
    k *= 1.0 / _TWO_PI
    np.floor(k, out=k)
    k *= _TWO_PI
    x -= k
    return np.maximum(x, 0.0, out=x)


def _wrap_2pi(x: FloatArray) -> FloatArray:
    """Angles mapped to [0, 2 pi] in place (2 pi only by rounding), without snapping: headings stay exact."""
    k = x * (1.0 / _TWO_PI)
    np.floor(k, out=k)
    k *= _TWO_PI
    x -= k
    return x


def _sin_cos(angle: FloatArray, sin: FloatArray, cos: FloatArray) -> None:
    """Sine and cosine of ``angle`` into ``sin`` and ``cos``.

    Computed through the tangent of the half angle: numpy's float64 tan is several times faster than its sin
    and cos, and the result is as accurate.
    """
    tau = np.tan(0.5 * angle)
    inv = tau * tau
    np.subtract(1.0, inv, out=cos)
    inv += 1.0
    np.reciprocal(inv, out=inv)
    cos *= inv
    np.multiply(tau, 2.0, out=sin)
    sin *= inv


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"radius must be a positive finite number of metres, got {radius!r}")
    return r


def _as_poses(q: ArrayLike, name: str) -> FloatArray:
    a = np.asarray(q, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name} must be poses of shape (..., 3), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains non-finite values")
    return a


@dataclass(frozen=True)
class _Pairs:
    """Validated start/goal pairs, broadcast, flattened and stored coordinate-major ``(3, n)``.

    They are processed in blocks of ``_BLOCK`` pairs.
    """

    start: FloatArray
    goal: FloatArray
    radius: float
    shape: tuple[int, ...]

    @classmethod
    def of(cls, q0: ArrayLike, q1: ArrayLike, radius: float) -> _Pairs:
        a = _as_poses(q0, "q0")
        b = _as_poses(q1, "q1")
        r = _check_radius(radius)
        shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
        a = np.ascontiguousarray(np.broadcast_to(a, (*shape, 3)).reshape(-1, 3).T)
        b = np.ascontiguousarray(np.broadcast_to(b, (*shape, 3)).reshape(-1, 3).T)
        return cls(a, b, r, shape)

    @property
    def n(self) -> int:
        return int(self.start.shape[1])

    def blocks(self) -> Iterator[tuple[slice, _NormalForm]]:
        """Each block's slice of the flat pairs and its normal form."""
        for lo in range(0, self.n, _BLOCK):
            sl = slice(lo, min(lo + _BLOCK, self.n))
            yield sl, _normal_form(self.start[:, sl], self.goal[:, sl], self.radius)


def _normal_form(a: FloatArray, b: FloatArray, r: float) -> _NormalForm:
    """Normal form of start poses ``a`` and goal poses ``b``, both coordinate-major ``(3, n)``."""
    n = a.shape[1]
    dx = b[0] - a[0]
    dy = b[1] - a[1]
    line = np.arctan2(dy, dx)
    dx *= dx
    dy *= dy
    dx += dy
    d = np.empty((2, n))
    np.sqrt(dx, out=d[0])
    d[0] *= 1.0 / r
    d[1] = d[0]
    alpha = np.empty((2, n))
    beta = np.empty((2, n))
    sa = np.empty((2, n))
    ca = np.empty((2, n))
    sb = np.empty((2, n))
    cb = np.empty((2, n))
    for pose, angle, sin, cos in ((a, alpha, sa, ca), (b, beta, sb, cb)):
        np.subtract(pose[2], line, out=angle[0])
        _sin_cos(angle[0], sin[0], cos[0])
        np.negative(angle[0], out=angle[1])
        np.negative(sin[0], out=sin[1])
        cos[1] = cos[0]
    coincident = d[0] < _COINCIDENT
    if coincident.any():
        # Same position and the same heading (sine and cosine of the heading difference near 0 and 1).
        sin_diff = sa[0] * cb[0] - ca[0] * sb[0]
        coincident &= (np.abs(sin_diff) < _COINCIDENT) & (ca[0] * cb[0] + sa[0] * sb[0] > 0.0)
    return _NormalForm(d, alpha, beta, sa, ca, sb, cb, coincident)


def _words(f: _NormalForm) -> _Words:
    """All six words of a block, as ``(6, n)`` arrays in the order of :data:`WORDS`.

    Only the left-turning closed forms (LSL, LSR, LRL) are written out: on the mirror row of the normal form they
    give RSR, RSL and RLR. LRL reuses the outer-tangent heading of LSL; of its two solutions only the one with a
    middle arc longer than pi can be a shortest path (Dubins 1957), so that is the one computed.
    """
    d, alpha, beta, sa, ca, sb, cb = f.d, f.alpha, f.beta, f.sa, f.ca, f.sb, f.cb
    n = d.shape[1]
    t = np.empty((6, n))
    p = np.empty((6, n))
    q = np.empty((6, n))
    d2 = d * d
    two_d = d + d
    omc = ca * cb
    omc += sa * sb
    np.subtract(1.0, omc, out=omc)  # 1 - cos(alpha - beta)

    # LSL (row 0) and, mirrored, RSR (row 1): outer tangent of the two left circles.
    v = sa - sb
    x = d + v
    theta_outer = np.arctan2(cb - ca, x)
    p2 = x
    p2 *= two_d
    p2 -= d2
    p2 += omc
    p2 += omc
    np.sqrt(np.maximum(p2, 0.0, out=p2), out=p[0:2])
    _mod2pi(np.subtract(theta_outer, alpha, out=t[0:2]))
    _mod2pi(np.subtract(beta, theta_outer, out=q[0:2]))

    # LSR (row 2) and, mirrored, RSL (row 3): inner tangent; it exists when the circles are disjoint.
    x = sa + sb
    x += d
    y = ca + cb
    np.negative(y, out=y)
    p2 = x * two_d
    p2 -= d2
    p2 -= omc
    p2 -= omc
    apart = p2 >= -_ROOT_SLACK
    p_inner = p[2:4]
    np.sqrt(np.maximum(p2, 0.0, out=p2), out=p_inner)
    # theta = atan2(y, x) + atan2(2, p), as the angle of the product (x + i y) (p + 2 i): one arctan2.
    re = x * p_inner
    re -= 2.0 * y
    y *= p_inner
    x *= 2.0
    y += x
    theta = np.arctan2(y, re)
    _mod2pi(np.subtract(theta, alpha, out=t[2:4]))
    _mod2pi(np.subtract(theta, beta, out=q[2:4]))
    np.copyto(p_inner, np.inf, where=~apart)

    # LRL (row 5) and, mirrored, RLR (row 4), written through reversed row views.
    t_ccc, p_ccc, q_ccc = t[5:3:-1], p[5:3:-1], q[5:3:-1]
    c = d * v
    c *= -0.25
    c -= 0.125 * d2
    c -= 0.25 * omc
    c += 1.0  # cosine of the middle arc
    far = np.abs(c) > 1.0 + _ROOT_SLACK
    np.minimum(c, 1.0, out=c)
    np.maximum(c, -1.0, out=c)
    np.subtract(_TWO_PI, np.arccos(c, out=c), out=p_ccc)
    np.subtract(theta_outer, alpha, out=t_ccc)
    t_ccc += 0.5 * p_ccc
    _mod2pi(t_ccc)
    np.subtract(beta, alpha, out=q_ccc)
    q_ccc += p_ccc
    q_ccc -= t_ccc
    _mod2pi(q_ccc)
    np.copyto(p_ccc, np.inf, where=far)
    return _Words(t, p, q)


def _word_table_block(f: _NormalForm, r: float) -> tuple[FloatArray, FloatArray]:
    """Lengths ``(6, n)`` and segment lengths ``(6, 3, n)`` in metres, word axis first."""
    w = _words(f)
    lengths = w.lengths()
    params = np.stack([w.t, w.p, w.q], axis=1)
    lengths *= r
    params *= r
    if f.coincident.any():
        lengths[:, f.coincident] = np.inf
        lengths[LSL, f.coincident] = 0.0
    np.copyto(params, 0.0, where=np.isinf(lengths)[:, None] | f.coincident)
    return lengths, params


def word_lengths(q0: ArrayLike, q1: ArrayLike, radius: float) -> WordTable:
    """Every Dubins word from ``q0`` to ``q1``.

    Args:
        q0: Start poses ``(..., 3)``.
        q1: Goal poses ``(..., 3)``, broadcast against ``q0``.
        radius: Minimum turning radius, metres.

    Returns:
        Lengths ``(..., 6)`` and segment lengths ``(..., 6, 3)`` in metres, in the order of :data:`WORDS`.
        A word without a solution has length ``inf`` and zero segments; coincident poses give LSL with
        zero segments and ``inf`` for the other words.
    """
    pairs = _Pairs.of(q0, q1, radius)
    lengths = np.empty((pairs.n, 6))
    params = np.empty((pairs.n, 6, 3))
    for sl, f in pairs.blocks():
        block_lengths, block_params = _word_table_block(f, pairs.radius)
        lengths[sl] = block_lengths.T
        params[sl] = np.moveaxis(block_params, -1, 0)
    return WordTable(lengths.reshape(*pairs.shape, 6), params.reshape(*pairs.shape, 6, 3))


def shortest(q0: ArrayLike, q1: ArrayLike, radius: float) -> DubinsBatch:
    """The shortest Dubins path per pair (exhaustive minimum over the six words).

    Args:
        q0: Start poses ``(..., 3)``.
        q1: Goal poses ``(..., 3)``, broadcast against ``q0``.
        radius: Minimum turning radius, metres.

    Returns:
        Lengths ``(...)`` and segment lengths ``(..., 3)`` in metres, and word codes ``(...)`` (ties go to the
        lower code, so a straight line is LSL).
    """
    pairs = _Pairs.of(q0, q1, radius)
    lengths = np.empty(pairs.n)
    codes = np.empty(pairs.n, dtype=np.int64)
    params = np.empty((3, pairs.n))  # segment-major while filling, transposed at the end
    for sl, f in pairs.blocks():
        w = _words(f)
        all_lengths = w.lengths()
        best = np.min(all_lengths, axis=0, out=lengths[sl])
        # The first word reaching the minimum (ties keep the lower code); a cascade of wheres beats argmin here.
        code = np.full(best.shape, LRL, dtype=np.int64)
        for k in range(LRL - 1, -1, -1):
            code = np.where(all_lengths[k] == best, k, code)
        codes[sl] = code
        code *= len(best)
        code += np.arange(len(best))
        for i, part in enumerate((w.t, w.p, w.q)):
            part.take(code, out=params[i, sl])
        if f.coincident.any():
            block = np.flatnonzero(f.coincident) + sl.start
            lengths[block] = 0.0
            codes[block] = LSL
            params[:, block] = 0.0
    lengths *= pairs.radius
    params *= pairs.radius
    return DubinsBatch(
        lengths.reshape(pairs.shape),
        codes.reshape(pairs.shape),
        np.ascontiguousarray(params.T).reshape(*pairs.shape, 3),
    )


def shortest_length(q0: ArrayLike, q1: ArrayLike, radius: float) -> FloatArray:
    """Length in metres ``(...)`` of the shortest Dubins path per pair; the fastest call when only lengths matter.

    Args:
        q0: Start poses ``(..., 3)``.
        q1: Goal poses ``(..., 3)``, broadcast against ``q0``.
        radius: Minimum turning radius, metres.
    """
    pairs = _Pairs.of(q0, q1, radius)
    out = np.empty(pairs.n)
    for sl, f in pairs.blocks():
        best = _words(f).lengths().min(axis=0)
        np.copyto(best, 0.0, where=f.coincident)
        out[sl] = best
    out *= pairs.radius
    return out.reshape(pairs.shape)


def _long_path(f: _NormalForm) -> BoolArray:
    sa, ca, sb, cb = f.sa[0], f.ca[0], f.sb[0], f.cb[0]
    bound = np.abs(sa) + np.abs(sb) + np.sqrt(np.maximum(4.0 - (ca + cb) ** 2, 0.0))
    return np.asarray(f.d[0] > bound)


def is_long_path(q0: ArrayLike, q1: ArrayLike, radius: float) -> BoolArray:
    """Whether each pair is long-path: ``d > |sin alpha| + |sin beta| + sqrt(4 - (cos alpha + cos beta)^2)``.

    For long-path pairs the shortest path is a CSC word (no CCC loop is optimal) and :func:`classify` names it
    (DESIGN section 5.1).

    Args:
        q0: Start poses ``(..., 3)``.
        q1: Goal poses ``(..., 3)``, broadcast against ``q0``.
        radius: Minimum turning radius, metres.

    Returns:
        Booleans ``(...)``.
    """
    pairs = _Pairs.of(q0, q1, radius)
    out = np.empty(pairs.n, dtype=bool)
    for sl, f in pairs.blocks():
        out[sl] = _long_path(f)
    return out.reshape(pairs.shape)


def _quadrant(angle: FloatArray) -> IntArray:
    """Quadrant 1..4 of angles in [0, 2 pi]: [0, pi/2], (pi/2, pi], (pi, 3 pi/2], (3 pi/2, 2 pi]."""
    return np.clip(np.ceil(angle / HALF_PI), 1, 4).astype(np.int64)


def _table_words(f: _NormalForm, w: _Words) -> tuple[IntArray, IntArray]:
    """The Shkel-Lumelsky classes and the words their table names, with the switching functions.

    The table and switching functions follow Shkel and Lumelsky (2001) with the revisions of Lim et al.
    ("Circling back: Dubins set classification revisited", 2023), where a sub-case compares LSR with RSL
    directly. In class a12 the switching function between RSR and RSL is ``p_RSR - p_RSL - 2 (q_RSL - pi)``
    (DESIGN section 5.1; OMPL 2.0.1's DubinsStateSpace uses the same function). The tests check the whole table
    against the exhaustive minimum and show that a12 variants one term off pick longer words.
    """
    pi = math.pi
    alpha, beta = _wrap_2pi(f.alpha[0].copy()), _wrap_2pi(f.beta[0].copy())
    row = _quadrant(alpha)
    col = _quadrant(beta)
    classes = 10 * row + col

    def pick(cond: BoolArray, yes: ArrayLike, no: ArrayLike) -> IntArray:
        return np.where(cond, yes, no).astype(np.int64)

    t, p, q = w.t, w.p, w.q
    lengths = w.lengths()
    lsr_or_rsl = pick(lengths[LSR] <= lengths[RSL], LSR, RSL)
    s12 = p[RSR] - p[RSL] - 2.0 * (q[RSL] - pi)  # also s22 (alpha <= beta)
    s21 = p[LSL] - p[RSL] - 2.0 * (t[RSL] - pi)  # also s22 (alpha > beta)
    s13 = t[RSR] - pi  # also s14 (first test)
    s24 = q[RSR] - pi
    s31 = q[LSL] - pi  # also s41 (second test)
    s33r = p[RSR] - p[LSR] - 2.0 * (t[LSR] - pi)  # also s34
    s33l = p[LSL] - p[LSR] - 2.0 * (q[LSR] - pi)  # also s43
    s41 = t[LSL] - pi  # also s42
    choice = {
        11: np.full(alpha.shape, RSL, dtype=np.int64),
        12: pick(s13 < 0.0, pick(s12 < 0.0, RSR, RSL), lsr_or_rsl),
        13: pick(s13 < 0.0, RSR, LSR),
        14: pick(s13 > 0.0, LSR, pick(s24 > 0.0, RSL, RSR)),
        21: pick(s31 < 0.0, pick(s21 < 0.0, LSL, RSL), lsr_or_rsl),
        22: pick(alpha > beta, pick(s21 < 0.0, LSL, RSL), pick(s12 < 0.0, RSR, RSL)),
        23: np.full(alpha.shape, RSR, dtype=np.int64),
        24: pick(s24 < 0.0, RSR, RSL),
        31: pick(s31 < 0.0, LSL, LSR),
        32: np.full(alpha.shape, LSL, dtype=np.int64),
        33: pick(alpha < beta, pick(s33r < 0.0, RSR, LSR), pick(s33l < 0.0, LSL, LSR)),
        34: pick(s24 < 0.0, pick(s33r < 0.0, RSR, LSR), lsr_or_rsl),
        41: pick(s41 > 0.0, RSL, pick(s31 > 0.0, LSR, LSL)),
        42: pick(s41 < 0.0, LSL, RSL),
        43: pick(s41 < 0.0, pick(s33l < 0.0, LSL, LSR), lsr_or_rsl),
        44: np.full(alpha.shape, LSR, dtype=np.int64),
    }
    words = np.select([classes == c for c in choice], list(choice.values())).astype(np.int64)
    return classes, words


def classify(q0: ArrayLike, q1: ArrayLike, radius: float) -> DubinsClass:
    """Shkel-Lumelsky class of each pair and the CSC word the classification table names for it.

    Args:
        q0: Start poses ``(..., 3)``.
        q1: Goal poses ``(..., 3)``, broadcast against ``q0``.
        radius: Minimum turning radius, metres.

    Returns:
        Classes 11..44 and word codes, both ``(...)``; the word is the shortest path where
        :func:`is_long_path` holds.
    """
    pairs = _Pairs.of(q0, q1, radius)
    classes = np.empty(pairs.n, dtype=np.int64)
    words = np.empty(pairs.n, dtype=np.int64)
    for sl, f in pairs.blocks():
        classes[sl], words[sl] = _table_words(f, _words(f))
    return DubinsClass(classes.reshape(pairs.shape), words.reshape(pairs.shape))


def _advance(pose: FloatArray, turn: FloatArray, u: FloatArray, radius: float) -> FloatArray:
    """Poses ``(..., 3)`` after driving ``u >= 0`` metres on an arc of curvature ``turn / radius`` (exact)."""
    dyaw = turn * u / radius
    # The chord of an arc of angle dyaw is u * sinc(dyaw / 2) long and points along the mean heading.
    chord = u * np.sinc(dyaw / _TWO_PI)
    mid = pose[..., 2] + 0.5 * dyaw
    return np.stack(
        [pose[..., 0] + chord * np.cos(mid), pose[..., 1] + chord * np.sin(mid), pose[..., 2] + dyaw], axis=-1
    )


def poses_at(q0: ArrayLike, words: ArrayLike, params: ArrayLike, radius: float, s: ArrayLike) -> FloatArray:
    """Exact poses at arc lengths ``s`` along many Dubins paths at once.

    The path arrays broadcast to a batch shape ``B`` (``q0`` ``B + (3,)``, ``words`` ``B``, ``params``
    ``B + (3,)``); ``s`` broadcasts against ``B + (M,)`` (e.g. ``(N, M)``, or ``(M,)`` for the same arc
    lengths on every path), or is a scalar for one pose per path.

    Args:
        q0: Start poses.
        words: Word codes into :data:`WORDS`.
        params: Segment lengths, metres (non-negative).
        radius: Turning radius the paths were built with, metres.
        s: Arc lengths from each start, metres; clipped to ``[0, path length]``.

    Returns:
        Poses ``broadcast(B + (1,), s.shape) + (3,)`` (``B + (3,)`` for a scalar ``s``), yaw wrapped.
    """
    r = _check_radius(radius)
    start = _as_poses(q0, "q0")
    code = np.asarray(words)
    if code.size and (not np.issubdtype(code.dtype, np.integer) or code.min() < 0 or code.max() >= len(WORDS)):
        raise ValueError(f"words must be integer codes in 0..{len(WORDS) - 1}")
    seg = np.asarray(params, dtype=float)
    if seg.ndim == 0 or seg.shape[-1] != 3:
        raise ValueError(f"params must have shape (..., 3), got shape {seg.shape}")
    if not np.isfinite(seg).all() or (seg < 0.0).any():
        raise ValueError("params must be finite non-negative segment lengths")
    arc = np.asarray(s, dtype=float)
    if np.isnan(arc).any():
        raise ValueError("s contains NaN")
    batch = np.broadcast_shapes(start.shape[:-1], code.shape, seg.shape[:-1])
    scalar = arc.ndim == 0
    out_shape = np.broadcast_shapes((*batch, 1), arc.shape)
    paths = out_shape[:-1]
    start = np.broadcast_to(start, (*paths, 3))
    seg = np.broadcast_to(seg, (*paths, 3))
    turns = SEGMENT_TURNS[np.broadcast_to(code, paths)]  # paths + (3,)
    # Pose and arc length at the start of each segment, per path (cheap: no sample axis yet).
    heads = [start]
    for k in range(2):
        heads.append(_advance(heads[-1], turns[..., k], seg[..., k], r))
    seg_start = np.stack([np.zeros(paths), seg[..., 0], seg[..., 0] + seg[..., 1]], axis=-1)
    total = seg_start[..., 2] + seg[..., 2]
    head_x = np.stack([h[..., 0] for h in heads], axis=-1)
    head_y = np.stack([h[..., 1] for h in heads], axis=-1)
    head_yaw = np.stack([h[..., 2] for h in heads], axis=-1)
    # Each sample needs one partial segment: the one it falls in (samples on a junction end the earlier one).
    arc = np.clip(np.broadcast_to(arc, out_shape), 0.0, total[..., None])
    j = (arc > seg_start[..., 1, None]).astype(np.intp)
    j += arc > seg_start[..., 2, None]

    def at(values: FloatArray) -> FloatArray:
        return np.take_along_axis(values, j, axis=-1)

    u = arc - at(seg_start)
    turn = at(turns)
    yaw0 = at(head_yaw)
    dyaw = turn * u / r
    yaw1 = yaw0 + dyaw
    s0, c0, s1, c1 = (np.empty(yaw0.shape) for _ in range(4))
    _sin_cos(yaw0, s0, c0)
    _sin_cos(yaw1, s1, c1)
    # Arcs: x1 - x0 = r turn (sin yaw1 - sin yaw0) and y1 - y0 = -r turn (cos yaw1 - cos yaw0), turn = +-1;
    # straights (turn = 0): u (cos yaw0, sin yaw0).
    straight = u * (1.0 - np.abs(turn))
    rt = r * turn
    x = at(head_x) + rt * (s1 - s0) + straight * c0
    y = at(head_y) - rt * (c1 - c0) + straight * s0
    out = np.stack([x, y, wrap_angle(yaw1)], axis=-1)
    return out[..., 0, :] if scalar else out


def _end_pose(q0: FloatArray, word: int, params: FloatArray, radius: float) -> FloatArray:
    return poses_at(q0, word, params, radius, float(np.sum(params)))


def sample_path(
    q0: ArrayLike, word: int, params: ArrayLike, radius: float, step: float, goal: ArrayLike | None = None
) -> FloatArray:
    """One Dubins path sampled at equal arc-length spacing of at most ``step``.

    Args:
        q0: Start pose ``(3,)``.
        word: Word code into :data:`WORDS`.
        params: Segment lengths ``(3,)``, metres.
        radius: Turning radius, metres.
        step: Largest spacing along the path, metres (> 0).
        goal: The goal pose the path was built for; when given the last sample is exactly this pose (after
            checking that the path ends there to within 1e-6 m and rad).

    Returns:
        Poses ``(M, 3)``: the first row is ``q0`` (yaw wrapped), the last the end of the path; ``M = 1`` for
        a zero-length path.

    Raises:
        ValueError: For a non-positive step, or a goal the path does not reach.
    """
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be a positive number of metres, got {step!r}")
    start = _as_poses(q0, "q0")
    seg = np.asarray(params, dtype=float)
    if start.shape != (3,) or seg.shape != (3,):
        raise ValueError(f"sample_path takes one path: q0 and params of shape (3,), got {start.shape}, {seg.shape}")
    length = float(seg.sum())
    n = max(1, math.ceil(length / step - 1e-12)) + 1 if length > 0.0 else 1
    s = np.linspace(0.0, length, n)
    out = poses_at(start, word, seg, radius, s)
    out[0] = start
    out[0, 2] = wrap_angle(start[2])
    if goal is not None:
        g = _as_poses(goal, "goal")
        err = out[-1] - g
        err[2] = wrap_angle(err[2])
        if np.abs(err).max() > _SNAP_TOLERANCE:
            raise ValueError(f"the path ends at {out[-1].tolist()}, not at the goal {g.tolist()}")
        out[-1] = g
        out[-1, 2] = wrap_angle(g[2])
    return out


@dataclass(frozen=True)
class DubinsPath:
    """One Dubins path (a convenience object over the batch functions).

    Attributes:
        start: Start pose.
        word: Word code into :data:`WORDS`.
        params: Segment lengths, metres.
        radius: Turning radius, metres.
        goal: The goal pose the path was built for, if any (:meth:`sample` ends exactly there).
    """

    start: Pose
    word: int
    params: tuple[float, float, float]
    radius: float
    goal: Pose | None = None

    @classmethod
    def shortest(cls, q0: ArrayLike, q1: ArrayLike, radius: float) -> DubinsPath:
        """The shortest Dubins path from pose ``q0`` to pose ``q1`` (both ``(3,)``) at ``radius`` metres."""
        a = _as_poses(q0, "q0")
        b = _as_poses(q1, "q1")
        if a.shape != (3,) or b.shape != (3,):
            raise ValueError(f"DubinsPath.shortest takes single poses of shape (3,), got {a.shape}, {b.shape}")
        best = shortest(a, b, radius)
        t, p, q = (float(v) for v in best.params)
        return cls(
            Pose(*(float(v) for v in a)), int(best.words), (t, p, q), float(radius), Pose(*(float(v) for v in b))
        )

    @property
    def length(self) -> float:
        """Path length, metres."""
        return float(sum(self.params))

    @property
    def word_name(self) -> str:
        """The word as letters, e.g. ``"LSR"``."""
        return WORDS[self.word]

    @property
    def end(self) -> Pose:
        """The pose the path ends at (closed form, yaw wrapped)."""
        e = _end_pose(np.asarray(self.start, dtype=float), self.word, np.asarray(self.params), self.radius)
        return Pose(float(e[0]), float(e[1]), float(e[2]))

    def pose_at(self, s: float) -> Pose:
        """The pose ``s`` metres along the path (clipped to ``[0, length]``)."""
        e = poses_at(np.asarray(self.start, dtype=float), self.word, np.asarray(self.params), self.radius, float(s))
        return Pose(float(e[0]), float(e[1]), float(e[2]))

    def sample(self, step: float = MAX_SAMPLE_SPACING) -> FloatArray:
        """Poses ``(M, 3)`` at spacing at most ``step`` metres, first the start, last the end (or the goal)."""
        return sample_path(self.start, self.word, self.params, self.radius, step, self.goal)


# --------------------------------------------------------------------------------------------------- scalars


def _scalar_normal_form(q0: Sequence[float], q1: Sequence[float], radius: float) -> tuple[float, float, float]:
    dx, dy = q1[0] - q0[0], q1[1] - q0[1]
    line = math.atan2(dy, dx)
    return math.hypot(dx, dy) / radius, (q0[2] - line) % _TWO_PI, (q1[2] - line) % _TWO_PI


def csc_path(q0: Sequence[float], q1: Sequence[float], radius: float) -> tuple[float, float, float]:
    """The shortest CSC word (LSL, RSR, LSR, RSL) between two poses, in plain Python.

    For objective functions that optimisers call one point at a time, where numpy's per-call overhead would
    dominate. On long-path pairs (:func:`long_path`) it is the Dubins optimum; elsewhere a CCC word may be
    shorter. Same closed forms as the vectorised words.

    Args:
        q0: Start pose ``(x, y, yaw)``.
        q1: Goal pose.
        radius: Turning radius, metres.

    Returns:
        ``(length, first arc, last arc)`` in metres (LSL and RSR always exist, so never ``inf``).
    """
    d, a, b = _scalar_normal_form(q0, q1, radius)
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    cab = math.cos(a - b)
    best = (math.inf, 0.0, 0.0)
    # LSL and RSR.
    for sign in (1.0, -1.0):
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * sign * (sa - sb)
        if p2 >= 0.0:
            tmp = math.atan2(sign * (cb - ca), d + sign * (sa - sb))
            t = (sign * (tmp - a)) % _TWO_PI
            q = (sign * (b - tmp)) % _TWO_PI
            best = min(best, (t + math.sqrt(p2) + q, t, q))
    # LSR and RSL.
    for sign in (1.0, -1.0):
        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * sign * (sa + sb)
        if p2 >= 0.0:
            p = math.sqrt(p2)
            tmp = math.atan2(-sign * (ca + cb), d + sign * (sa + sb)) - math.atan2(-sign * 2.0, p)
            t = (sign * (tmp - a)) % _TWO_PI
            q = (sign * (tmp - b)) % _TWO_PI
            best = min(best, (t + p + q, t, q))
    return best[0] * radius, best[1] * radius, best[2] * radius


def csc_length(q0: Sequence[float], q1: Sequence[float], radius: float) -> float:
    """Length of the shortest CSC word between two poses, metres (see :func:`csc_path`)."""
    return csc_path(q0, q1, radius)[0]


def long_path(q0: Sequence[float], q1: Sequence[float], radius: float) -> bool:
    """The long-path test of DESIGN 5.1 for one pair, in plain Python (see :func:`is_long_path`)."""
    d, a, b = _scalar_normal_form(q0, q1, radius)
    ca, cb = math.cos(a), math.cos(b)
    return d > abs(math.sin(a)) + abs(math.sin(b)) + math.sqrt(max(0.0, 4.0 - (ca + cb) ** 2))
