"""Reeds-Shepp core against closed forms, two independent oracles (OMPL, rsplan) and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.motion.reeds_shepp import (
    CANDIDATE_WORDS,
    N_CANDIDATES,
    reeds_shepp_batch,
    reeds_shepp_lengths,
    sample_batch,
    sample_segments,
    segment_end,
    shortest_path,
)
from relopush_env.geometry import compose, wrap_angle

R = 1.01


def random_pairs(rng: np.random.Generator, n: int, half: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    def poses() -> np.ndarray:
        return np.column_stack(
            [rng.uniform(-half, half, n), rng.uniform(-half, half, n), rng.uniform(-np.pi, np.pi, n)]
        )

    return poses(), poses()


def ompl_distances(space_cls: type, radius: float, s: np.ndarray, g: np.ndarray) -> np.ndarray:
    space = space_cls(radius)
    a, b = space.allocState(), space.allocState()
    out = np.empty(len(s))
    for i in range(len(s)):
        a.setX(s[i, 0])
        a.setY(s[i, 1])
        a.setYaw(s[i, 2])
        b.setX(g[i, 0])
        b.setY(g[i, 1])
        b.setYaw(g[i, 2])
        out[i] = space.distance(a, b)
    return out


@pytest.mark.parametrize("radius", [R, 0.4])
def test_lengths_match_ompl_on_random_pairs(radius: float) -> None:
    ob = pytest.importorskip("ompl.base")
    rng = np.random.default_rng(1)
    s, g = random_pairs(rng, 10_000)
    ref = ompl_distances(ob.ReedsSheppStateSpace, radius, s, g)
    mine = reeds_shepp_lengths(s, g, radius)
    np.testing.assert_allclose(mine, ref, rtol=1e-6, atol=1e-9)


def test_lengths_match_rsplan_on_random_pairs() -> None:
    rsplan = pytest.importorskip("rsplan")
    rng = np.random.default_rng(2)
    s, g = random_pairs(rng, 10_000)
    # length_tolerance 0: rsplan then returns its shortest path (by default it prefers fewer segments).
    ref = np.array(
        [rsplan.planner.path(tuple(a), tuple(b), R, 0.0, 0.5, 0.0).total_length for a, b in zip(s, g, strict=True)]
    )
    np.testing.assert_allclose(reeds_shepp_lengths(s, g, R), ref, rtol=1e-6, atol=1e-9)


def test_never_longer_than_dubins() -> None:
    ob = pytest.importorskip("ompl.base")
    rng = np.random.default_rng(3)
    s, g = random_pairs(rng, 10_000)
    dubins = ompl_distances(ob.DubinsStateSpace, R, s, g)
    rs = reeds_shepp_lengths(s, g, R)
    assert (rs <= dubins * (1.0 + 1e-9) + 1e-12).all()
    assert (rs < dubins - 1e-3).mean() > 0.5  # reversing helps on most random pairs


def test_winning_segments_reach_the_goal() -> None:
    rng = np.random.default_rng(4)
    s, g = random_pairs(rng, 10_000)
    batch = reeds_shepp_batch(s, g, R)
    np.testing.assert_allclose(batch.lengths, reeds_shepp_lengths(s, g, R), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(batch.segment_lengths).sum(axis=1), batch.lengths, rtol=1e-12, atol=1e-12)
    worst = 0.0
    for i in range(len(s)):
        pose = (float(s[i, 0]), float(s[i, 1]), float(s[i, 2]))
        for kind, length in zip(CANDIDATE_WORDS[batch.candidates[i]], batch.segment_lengths[i], strict=False):
            pose = segment_end(pose, kind, float(length), R)
        err = math.hypot(pose[0] - g[i, 0], pose[1] - g[i, 1]) + abs(float(wrap_angle(pose[2] - g[i, 2])))
        worst = max(worst, err)
    assert worst < 1e-9


def test_candidate_table_covers_the_families() -> None:
    assert N_CANDIDATES == len(CANDIDATE_WORDS) == 44
    words = set(CANDIDATE_WORDS)
    # Every base word appears with L and R swapped, and the C|C(pi/2)SC words also reversed.
    for w in ("LSL", "RSR", "LSR", "RSL", "LRL", "RLR", "LRLR", "RLRL", "LRSL", "RLSR", "LSRL", "RSLR", "LRSR",
              "RLSL", "RSRL", "LSLR", "LRSLR", "RLSRL"):  # fmt: skip
        assert w in words


@pytest.mark.parametrize(
    ("goal", "expected"),
    [
        ((2.0, 0.0, 0.0), 2.0),  # straight ahead
        ((-1.5, 0.0, 0.0), 1.5),  # straight behind: reverse
        ((R, R, math.pi / 2), R * math.pi / 2),  # a quarter turn left
        ((R, -R, -math.pi / 2), R * math.pi / 2),  # a quarter turn right
        ((-R, R, -math.pi / 2), R * math.pi / 2),  # a quarter turn left, in reverse
        ((0.0, 0.0, 0.0), 0.0),
    ],
)
def test_closed_forms(goal: tuple[float, float, float], expected: float) -> None:
    path = shortest_path((0.0, 0.0, 0.0), goal, R)
    assert path.length == pytest.approx(expected, abs=1e-12)


def test_reverse_only_path_is_reverse() -> None:
    path = shortest_path((1.0, 2.0, 0.3), (1.0 - 0.8 * math.cos(0.3), 2.0 - 0.8 * math.sin(0.3), 0.3), R)
    assert [s.kind for s in path.segments] == ["S"]
    assert path.segments[0].length == pytest.approx(-0.8, abs=1e-12)
    assert path.n_cusps == 0
    samples = path.sample(0.05)
    assert (samples[:, 3] == -1.0).all()


def test_symmetries() -> None:
    rng = np.random.default_rng(5)
    s, g = random_pairs(rng, 3000)
    base = reeds_shepp_lengths(s, g, R)
    # Swapping start and goal (drive the path backwards in time).
    np.testing.assert_allclose(reeds_shepp_lengths(g, s, R), base, rtol=1e-9, atol=1e-12)
    # Mirror about the x axis.
    mirror = np.array([1.0, -1.0, -1.0])
    np.testing.assert_allclose(reeds_shepp_lengths(s * mirror, g * mirror, R), base, rtol=1e-9, atol=1e-12)
    # A rigid motion of both poses.
    frame = np.array([0.7, -1.3, 2.1])
    moved = reeds_shepp_lengths(compose(frame, s), compose(frame, g), R)
    np.testing.assert_allclose(moved, base, rtol=1e-9, atol=1e-12)
    # Scaling positions with the radius scales lengths.
    np.testing.assert_allclose(
        reeds_shepp_lengths(s * [2, 2, 1], g * [2, 2, 1], 2 * R), 2 * base, rtol=1e-9, atol=1e-12
    )


def test_sampled_paths_are_continuous_kinematic_and_exact_at_the_ends() -> None:
    rng = np.random.default_rng(6)
    s, g = random_pairs(rng, 400)
    batch = reeds_shepp_batch(s, g, R)
    step = 0.05
    for i in range(len(s)):
        path = batch.path(i)
        samples = path.sample(step)
        assert samples.shape[1] == 4
        np.testing.assert_array_equal(samples[0, :3], s[i])
        np.testing.assert_array_equal(samples[-1, :3], g[i])
        d = np.diff(samples[:, :2], axis=0)
        chord = np.hypot(d[:, 0], d[:, 1])
        assert chord.max() <= step + 1e-12
        dyaw = np.abs(wrap_angle(np.diff(samples[:, 2])))
        # Arc length between samples is at least the chord; heading changes at most arc / r.
        arc = np.where(dyaw > 1e-12, 2.0 * R * np.arcsin(np.minimum(chord / (2.0 * R), 1.0)), chord)
        assert (dyaw <= arc / R + 1e-9).all()
        # The direction flag agrees with the motion: the displacement projects onto the heading with its sign.
        mid = samples[:-1, 2] + 0.5 * wrap_angle(np.diff(samples[:, 2]))
        along = d[:, 0] * np.cos(mid) + d[:, 1] * np.sin(mid)
        moving = chord > 1e-9
        assert (np.sign(along[moving]) == samples[1:, 3][moving]).all()
        assert set(np.unique(samples[:, 3])) <= {-1.0, 1.0}
        # The total sampled arc matches the path length (sum of segment lengths).
        assert arc.sum() == pytest.approx(path.length, rel=1e-6, abs=1e-9)
        assert path.n_cusps == int((np.diff(samples[:, 3]) != 0).sum())


def test_batch_sampling_equals_path_sampling() -> None:
    rng = np.random.default_rng(7)
    s, g = random_pairs(rng, 60)
    s[0] = g[0]  # an empty path is one row
    batch = reeds_shepp_batch(s, g, R)
    idx = np.array([5, 0, 17, 3, 3, 59])
    rows, starts = sample_batch(batch, idx, 0.04)
    assert starts[0] == 0
    assert starts[-1] == len(rows)
    for j, i in enumerate(idx):
        np.testing.assert_allclose(rows[starts[j] : starts[j + 1]], batch.path(int(i)).sample(0.04), atol=1e-12)
    assert starts[2] - starts[1] == 1


def test_word_and_segments() -> None:
    path = shortest_path((0.0, 0.0, 0.0), (0.0, 0.5, 0.0), R)  # a sideways shift needs cusps
    assert path.n_cusps >= 1
    assert path.word.replace("+", "").replace("-", "") == "".join(seg.kind for seg in path.segments)
    assert path.length == pytest.approx(sum(abs(seg.length) for seg in path.segments), abs=1e-12)


def test_sampling_refuses_segments_that_miss_the_goal() -> None:
    path = shortest_path((0.0, 0.0, 0.0), (1.0, 0.5, 0.3), R)
    with pytest.raises(ValueError, match="away from its goal"):
        sample_segments(path.start, (1.0, 0.6, 0.3), path.segments, R, 0.05)


def test_bad_radius_is_rejected() -> None:
    with pytest.raises(ValueError, match="radius"):
        reeds_shepp_lengths((0, 0, 0), (1, 0, 0), 0.0)
    with pytest.raises(ValueError, match="step"):
        shortest_path((0, 0, 0), (1, 0, 0), R).sample(0.0)
