import math

import numpy as np
import pytest

from planner.motion import dubins
from planner.motion.dubins import (
    CSC,
    LRL,
    LSL,
    LSR,
    RLR,
    RSL,
    RSR,
    WORDS,
    DubinsPath,
    classify,
    is_long_path,
    poses_at,
    sample_path,
    shortest,
    shortest_length,
    word_lengths,
)
from relopush_env.geometry import Pose, wrap_angle
from relopush_env.robot import simple_car_step

R = 1.43
#: The word of the mirror image (about the x axis) of each word: L and R swapped.
MIRROR = [RSR, LSL, RSL, LSR, LRL, RLR]
#: The word of the reversed path (goal to start, headings turned by pi): segment order reversed, L and R swapped.
REVERSAL = [RSR, LSL, LSR, RSL, LRL, RLR]


def random_poses(rng, n, size=(8.0, 8.0)):
    return np.stack([rng.uniform(0, size[0], n), rng.uniform(0, size[1], n), rng.uniform(-np.pi, np.pi, n)], -1)


def normal_form_pairs(rng, n, d_max):
    """Pairs with normal form (d, alpha, beta) drawn uniformly, placed at random positions and line directions."""
    d = rng.uniform(0.0, d_max, n) * R
    alpha = rng.uniform(0.0, 2 * np.pi, n)
    beta = rng.uniform(0.0, 2 * np.pi, n)
    line = rng.uniform(-np.pi, np.pi, n)
    x0 = rng.uniform(-5, 5, (n, 2))
    q0 = np.column_stack([x0, wrap_angle(line + alpha)])
    q1 = np.column_stack([x0 + d[:, None] * np.column_stack([np.cos(line), np.sin(line)]), wrap_angle(line + beta)])
    return q0, q1


def pose_error(a, b):
    e = np.abs(np.asarray(a, float) - np.asarray(b, float))
    e[..., 2] = np.abs(wrap_angle(np.asarray(a, float)[..., 2] - np.asarray(b, float)[..., 2]))
    return e.max()


@pytest.fixture(scope="module")
def pairs():
    rng = np.random.default_rng(7)
    return random_poses(rng, 10_000), random_poses(rng, 10_000)


@pytest.fixture(scope="module")
def ompl_lengths(pairs):
    ob = pytest.importorskip("ompl.base")
    space = ob.DubinsStateSpace(R)  # default: isSymmetric=False, the distance from the first state to the second
    a, b = space.allocState(), space.allocState()

    def distance(p, q):
        a.setX(p[0])
        a.setY(p[1])
        a.setYaw(p[2])
        b.setX(q[0])
        b.setY(q[1])
        b.setYaw(q[2])
        return space.distance(a, b)

    q0, q1 = pairs
    forward = np.array([distance(p, q) for p, q in zip(q0.tolist(), q1.tolist(), strict=True)])
    backward = np.array([distance(q, p) for p, q in zip(q0.tolist(), q1.tolist(), strict=True)])
    return forward, backward


@pytest.fixture(scope="module")
def long_samples():
    q0, q1 = normal_form_pairs(np.random.default_rng(11), 260_000, d_max=9.0)
    long = is_long_path(q0, q1, R)
    return q0[long], q1[long]


# --- the oracle -------------------------------------------------------------------------------------------------


def test_lengths_equal_ompl_distance(pairs, ompl_lengths):
    forward, backward = ompl_lengths
    ours = shortest_length(*pairs, R)
    rel = np.abs(ours - forward) / forward
    assert rel.max() < 1e-6
    # The comparison is direction-sensitive: OMPL's default space is the asymmetric Dubins distance.
    assert (np.abs(forward - backward) > 1e-3).mean() > 0.5
    assert np.array_equal(shortest(*pairs, R).lengths, ours)


def test_every_word_reaches_the_goal(pairs):
    q0, q1 = pairs
    table = word_lengths(q0, q1, R)
    assert table.lengths.shape == (len(q0), 6)
    assert table.params.shape == (len(q0), 6, 3)
    assert not np.isnan(table.lengths).any()
    assert np.isfinite(table.params).all()
    assert (table.params >= 0).all()
    assert np.isfinite(table.lengths[:, [LSL, RSR]]).all()
    for w in range(6):
        ok = np.isfinite(table.lengths[:, w])
        assert ok.mean() > 0.3, WORDS[w]
        assert np.allclose(table.params[ok, w].sum(-1), table.lengths[ok, w], rtol=1e-12, atol=1e-12)
        assert (table.params[~ok, w] == 0).all()
        end = poses_at(q0[ok], w, table.params[ok, w], R, table.lengths[ok, w, None])[:, 0]
        assert pose_error(end, q1[ok]) < 1e-9, WORDS[w]
        if w >= RLR:
            assert (table.params[ok, w, 1] >= np.pi * R - 1e-9).all()  # the middle arc longer than pi


def test_shortest_is_the_table_minimum(pairs):
    q0, q1 = pairs
    table = word_lengths(q0, q1, R)
    best = shortest(q0, q1, R)
    assert best.words.dtype == np.int64
    assert best.lengths.dtype == np.float64
    assert np.array_equal(best.lengths, table.lengths.min(-1))
    assert np.array_equal(best.words, table.lengths.argmin(-1))
    assert np.array_equal(best.params, table.params[np.arange(len(q0)), best.words])
    assert set(np.unique(best.words)) == set(range(6))


# --- classification ----------------------------------------------------------------------------------------------


def table_lengths(q0, q1, words):
    return np.take_along_axis(word_lengths(q0, q1, R).lengths, np.asarray(words)[:, None], -1)[:, 0]


def test_classification_table_equals_exhaustive_minimum(long_samples):
    q0, q1 = long_samples
    assert len(q0) >= 100_000
    cls = classify(q0, q1, R)
    assert set(np.unique(cls.classes)) == {10 * i + j for i in range(1, 5) for j in range(1, 5)}
    assert set(np.unique(cls.words)) <= set(CSC)
    best = shortest_length(q0, q1, R)
    named = table_lengths(q0, q1, cls.words)
    mismatches = named > best * (1 + 1e-9)
    assert mismatches.sum() == 0


def test_classification_at_quadrant_boundaries():
    rng = np.random.default_rng(3)
    edges = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2])
    eps = np.array([0.0, 1e-12, -1e-12, 1e-7, -1e-7])
    alpha = (edges[:, None] + eps).ravel()
    a, b = np.meshgrid(alpha, alpha)
    a, b = a.ravel(), b.ravel()
    d = rng.uniform(4.5, 9.0, a.size) * R
    q0 = np.column_stack([np.zeros(a.size), np.zeros(a.size), a])
    q1 = np.column_stack([d, np.zeros(a.size), b])
    long = is_long_path(q0, q1, R)
    assert long.all()
    cls = classify(q0, q1, R)
    assert not (table_lengths(q0, q1, cls.words) > shortest_length(q0, q1, R) * (1 + 1e-9)).any()


def _a12_words(q0, q1, s12):
    """The a12 rows of the table with a given switching function (s13 guard as in the table)."""
    table = word_lengths(q0, q1, R)
    t, p, q = (table.params[..., k] / R for k in range(3))
    lsr_or_rsl = np.where(table.lengths[:, LSR] <= table.lengths[:, RSL], LSR, RSL)
    return np.where(t[:, RSR] - np.pi < 0, np.where(s12(t, p, q) < 0, RSR, RSL), lsr_or_rsl)


def test_a12_switching_function_is_the_corrected_one(long_samples):
    q0, q1 = long_samples
    a12 = classify(q0, q1, R).classes == 12
    q0, q1 = q0[a12], q1[a12]
    assert len(q0) > 5_000
    best = shortest_length(q0, q1, R)

    def mismatches(words):
        return int((table_lengths(q0, q1, words) > best * (1 + 1e-9)).sum())

    # s12 = p_RSR - p_RSL - 2 (q_RSL - pi) (DESIGN 5.1): what the library uses, and no mismatch.
    corrected = _a12_words(q0, q1, lambda t, p, q: p[:, RSR] - p[:, RSL] - 2 * (q[:, RSL] - np.pi))
    assert mismatches(corrected) == 0
    assert np.array_equal(corrected, classify(q0, q1, R).words)
    # One term off, the table picks longer words: t_RSL in place of q_RSL (the form of s21) ...
    with_t = _a12_words(q0, q1, lambda t, p, q: p[:, RSR] - p[:, RSL] - 2 * (t[:, RSL] - np.pi))
    assert mismatches(with_t) > 100
    # ... or the bare rule "s12 < 0: RSR, else RSL" without the s13 guard.
    table = word_lengths(q0, q1, R)
    p, qq = table.params[..., 1] / R, table.params[..., 2] / R
    bare = np.where(p[:, RSR] - p[:, RSL] - 2 * (qq[:, RSL] - np.pi) < 0, RSR, RSL)
    assert mismatches(bare) > 10


def test_long_path_test_closed_forms():
    # Straight ahead: alpha = beta = 0, the bound is 0.
    assert is_long_path([0, 0, 0], [1e-3, 0, 0], R)
    # alpha = beta = pi/2: bound |1| + |1| + sqrt(4 - 0) = 4.
    assert not is_long_path([0, 0, np.pi / 2], [3.99 * R, 0, np.pi / 2], R)
    assert is_long_path([0, 0, np.pi / 2], [4.01 * R, 0, np.pi / 2], R)
    assert not is_long_path([0, 0, 0], [0, 0, 0], R)
    cls = classify(
        [[0, 0, 0.3], [0, 0, 2.0], [0, 0, 4.0], [0, 0, 5.0]], [[9, 0, 2.0], [9, 0, 0.3], [9, 0, 5.0], [9, 0, 4.0]], R
    )
    assert cls.classes.tolist() == [12, 21, 34, 43]
    assert cls.classes.dtype == np.int64
    assert cls.words.dtype == np.int64


# --- closed forms and symmetry -----------------------------------------------------------------------------------


def test_straight_line():
    q0 = np.array([1.0, 2.0, 0.3])
    q1 = np.array([1.0 + 3 * math.cos(0.3), 2.0 + 3 * math.sin(0.3), 0.3])
    best = shortest(q0, q1, R)
    assert best.lengths == pytest.approx(3.0, abs=1e-12)
    assert int(best.words) in (LSL, RSR)
    assert best.params == pytest.approx([0.0, 3.0, 0.0], abs=1e-9)
    assert shortest([0, 0, 0], [5, 0, 0], R).words == LSL  # exact tie of LSL and RSR: the lower code


def test_half_circle():
    best = shortest([0, 0, 0], [0, 2 * R, np.pi], R)  # U-turn to the left
    assert best.lengths == pytest.approx(np.pi * R, rel=1e-12)
    assert best.params[1] == pytest.approx(0.0, abs=1e-9)
    assert WORDS[int(best.words)][0] == "L"
    right = shortest([0, 0, 0], [0, -2 * R, np.pi], R)
    assert right.lengths == pytest.approx(np.pi * R, rel=1e-12)
    assert WORDS[int(right.words)][0] == "R"


def test_coincident_poses():
    for pose in ([0.0, 0.0, 0.0], [1.5, -2.0, np.pi], [3.0, 4.0, -np.pi], [1.0, 1.0, 7.0]):
        best = shortest(pose, pose, R)
        assert best.lengths == 0.0
        assert best.words == LSL
        assert (best.params == 0).all()
        assert shortest_length(pose, pose, R) == 0.0
    # pi and -pi are the same heading.
    assert shortest_length([1, 1, np.pi], [1, 1, -np.pi], R) == 0.0
    table = word_lengths([1, 1, 0.5], [1, 1, 0.5], R)
    assert table.lengths[LSL] == 0
    assert np.isinf(table.lengths[1:]).all()
    assert (table.params == 0).all()


def test_known_ccc_case():
    # Back to the same point with the heading reversed: L pi/3, R 5 pi/3, L pi/3 (or its mirror), 7 pi r / 3.
    best = shortest([0, 0, 0], [0, 0, np.pi], R)
    assert int(best.words) in (RLR, LRL)
    assert best.lengths == pytest.approx(7 * np.pi * R / 3, rel=1e-12)
    assert best.params == pytest.approx(np.array([1, 5, 1]) * np.pi * R / 3, rel=1e-12)
    table = word_lengths([0, 0, 0], [0, 0, np.pi], R)
    assert np.isinf(table.lengths[[LSR, RSL]]).all()
    assert table.lengths[LSL] == pytest.approx((3 * np.pi + 2) * R, rel=1e-12)


def test_mirror_symmetry(pairs):
    q0, q1 = pairs
    flip = np.array([1.0, -1.0, -1.0])
    table = word_lengths(q0, q1, R).lengths
    mirrored = word_lengths(q0 * flip, q1 * flip, R).lengths
    finite = np.isfinite(table)
    assert np.array_equal(finite, np.isfinite(mirrored[:, MIRROR]))
    assert np.allclose(mirrored[:, MIRROR][finite], table[finite], rtol=1e-9, atol=1e-12)


def test_reversal_symmetry(pairs):
    q0, q1 = pairs
    turn = np.array([0.0, 0.0, np.pi])
    table = word_lengths(q0, q1, R).lengths
    reversed_table = word_lengths(q1 + turn, q0 + turn, R).lengths
    assert np.allclose(shortest_length(q1 + turn, q0 + turn, R), table.min(-1), rtol=1e-9, atol=1e-12)
    finite = np.isfinite(table)
    assert np.array_equal(finite, np.isfinite(reversed_table[:, REVERSAL]))
    assert np.allclose(reversed_table[:, REVERSAL][finite], table[finite], rtol=1e-9, atol=1e-12)


def test_radius_scaling():
    rng = np.random.default_rng(5)
    q0, q1 = random_poses(rng, 500), random_poses(rng, 500)
    scaled = shortest_length(q0 * [2, 2, 1], q1 * [2, 2, 1], 2 * R)
    assert np.allclose(scaled, 2 * shortest_length(q0, q1, R), rtol=1e-12)


# --- sampling and poses along paths --------------------------------------------------------------------------------


def some_paths(n=60, seed=2):
    rng = np.random.default_rng(seed)
    q0, q1 = random_poses(rng, n, (4.0, 5.2)), random_poses(rng, n, (4.0, 5.2))
    return [DubinsPath.shortest(a, b, R) for a, b in zip(q0, q1, strict=True)], q1


def test_sampled_paths_are_consistent():
    paths, goals = some_paths()
    step = 0.05
    words = set()
    for path, goal in zip(paths, goals, strict=True):
        words.add(path.word)
        poses = path.sample(step)
        assert np.array_equal(poses[0], np.array([*path.start[:2], wrap_angle(path.start[2])]))
        assert np.array_equal(poses[-1], np.array([*goal[:2], wrap_angle(goal[2])]))
        assert (np.abs(poses[:, 2]) <= np.pi).all()
        n = len(poses) - 1
        ds = path.length / n
        assert ds <= step * (1 + 1e-12)
        chord = np.diff(poses[:, :2], axis=0)
        assert (np.hypot(*chord.T) <= ds + 1e-9).all()
        dyaw = wrap_angle(np.diff(poses[:, 2]))
        assert (np.abs(dyaw) <= ds / R + 1e-9).all()
        # The chord between samples points along the mean heading: exactly so within one segment, and within the
        # heading variation over the interval (at most ds / r) where it straddles a junction.
        off = np.abs(wrap_angle(np.arctan2(chord[:, 1], chord[:, 0]) - (poses[:-1, 2] + 0.5 * dyaw)))
        assert (off <= ds / R + 1e-9).all()
        s = np.linspace(0.0, path.length, n + 1)
        ends = np.cumsum(path.params)
        same = np.searchsorted(ends, s[:-1], side="right") == np.searchsorted(ends, s[1:], side="left")
        assert (off[same] < 1e-9).all()
    assert len(words) >= 4


def test_poses_at_agrees_with_sample_path():
    paths, _ = some_paths(20)
    for path in paths:
        samples = sample_path(path.start, path.word, path.params, R, 0.1)
        s = np.linspace(0.0, path.length, len(samples))
        assert pose_error(poses_at(path.start, path.word, path.params, R, s), samples) < 1e-9
        assert pose_error(samples[-1], path.end) < 1e-9
        assert path.pose_at(0.0) == pytest.approx(path.start)
        assert pose_error(path.pose_at(path.length + 5.0), path.end) == 0.0  # clipped
        assert pose_error(path.pose_at(-1.0), path.start) < 1e-15


def test_poses_at_agrees_with_the_simple_car():
    """Integrate the simple car segment by segment (steering atan(L / r)) and compare every intermediate pose."""
    paths, _ = some_paths(200, seed=9)
    q0 = np.array([p.start for p in paths])
    words = np.array([p.word for p in paths])
    params = np.array([p.params for p in paths])
    wheelbase = 0.29
    steer = math.atan(wheelbase / R)
    turns = dubins.SEGMENT_TURNS[words]
    sub = 7
    pose = q0.copy()
    travelled = np.zeros(len(paths))
    checked = []
    for k in range(3):
        for _ in range(sub):
            pose = simple_car_step(pose, params[:, k] / sub, turns[:, k] * steer, wheelbase, 1.0)
            travelled = travelled + params[:, k] / sub
            checked.append((travelled.copy(), pose.copy()))
    s = np.stack([c[0] for c in checked], axis=-1)
    expected = np.stack([c[1] for c in checked], axis=1)
    got = poses_at(q0, words, params, R, s)
    assert got.shape == (len(paths), 3 * sub, 3)
    assert pose_error(got, expected) < 1e-9


# --- shapes, dtypes, numerical edge cases -----------------------------------------------------------------------


def test_broadcasting_shapes():
    rng = np.random.default_rng(1)
    many = random_poses(rng, 7)
    one = np.array([1.0, 2.0, 0.5])
    for a, b in ((one, many), (many, one)):
        assert shortest_length(a, b, R).shape == (7,)
        assert word_lengths(a, b, R).params.shape == (7, 6, 3)
        best = shortest(a, b, R)
        assert best.lengths.shape == (7,)
        assert best.words.shape == (7,)
        assert best.params.shape == (7, 3)
        assert classify(a, b, R).classes.shape == (7,)
        assert is_long_path(a, b, R).shape == (7,)
        full = shortest(np.broadcast_to(a, (7, 3)), np.broadcast_to(b, (7, 3)), R)
        assert np.array_equal(best.lengths, full.lengths)
        assert np.array_equal(best.words, full.words)
    assert shortest_length(one, many[0], R).shape == ()
    assert word_lengths(one, many[0], R).lengths.shape == (6,)
    grid = many[:6].reshape(2, 3, 3)
    assert shortest(grid, one, R).params.shape == (2, 3, 3)
    assert np.array_equal(shortest_length(grid, one, R).ravel(), shortest_length(many[:6], one, R))
    assert shortest_length(np.empty((0, 3)), one, R).shape == (0,)
    # More pairs than one block: blocks are stitched in order.
    big_a, big_b = random_poses(rng, 3 * dubins._BLOCK + 17), random_poses(rng, 3 * dubins._BLOCK + 17)
    lengths = shortest_length(big_a, big_b, R)
    assert np.array_equal(lengths[-40:], shortest_length(big_a[-40:], big_b[-40:], R))


def test_poses_at_shapes():
    paths, _ = some_paths(5)
    q0 = np.array([p.start for p in paths])
    words = np.array([p.word for p in paths])
    params = np.array([p.params for p in paths])
    s = np.linspace(0, 3, 11)
    assert poses_at(q0, words, params, R, np.broadcast_to(s, (5, 11))).shape == (5, 11, 3)
    assert np.array_equal(poses_at(q0, words, params, R, s), poses_at(q0, words, params, R, np.tile(s, (5, 1))))
    assert poses_at(q0, words, params, R, 1.0).shape == (5, 3)
    assert poses_at(q0[0], int(words[0]), params[0], R, s).shape == (11, 3)
    assert poses_at(q0[0], int(words[0]), params[0], R, 0.5).shape == (3,)


def test_adversarial_inputs_give_finite_correct_results():
    rng = np.random.default_rng(4)
    cases = []
    # Goal straight ahead, behind, to either side (alpha and beta on quadrant boundaries), at many distances.
    for d in (1e-12, 1e-9, 1e-6, 1e-3, 0.5, 2 * R, 4 * R, 9.0):
        for a in (0.0, np.pi / 2, np.pi, -np.pi / 2, -np.pi):
            for b in (0.0, np.pi / 2, np.pi, -np.pi / 2):
                cases.append(([0.0, 0.0, a], [d, 0.0, b]))
    # Tangent circles: LSR with a zero-length straight; CCC with |cos| at 1 (d = 4 r, alpha = beta = 0).
    cases += [([0.0, 0.0, 0.0], [2 * R, 2 * R, 0.0]), ([0.0, 0.0, 0.0], [4 * R, 0.0, 0.0])]
    # Unwrapped headings and far-away coordinates.
    cases += [([1e4, -1e4, 1e3], [1e4 + 1.0, -1e4 + 2.0, -7e2]), ([0.0, 0.0, 40 * np.pi], [0.0, 0.0, -40 * np.pi])]
    q0 = np.array([c[0] for c in cases] + random_poses(rng, 50).tolist())
    q1 = np.array([c[1] for c in cases] + random_poses(rng, 50).tolist())
    table = word_lengths(q0, q1, R)
    best = shortest(q0, q1, R)
    assert np.isfinite(best.lengths).all()
    assert np.isfinite(best.params).all()
    assert np.isfinite(table.params).all()
    assert not np.isnan(table.lengths).any()
    assert set(np.unique(classify(q0, q1, R).words)) <= set(CSC)
    ends = poses_at(q0, best.words, best.params, R, best.lengths[:, None])[:, 0]
    assert pose_error(ends, q1) < 1e-7
    for w in range(6):
        ok = np.isfinite(table.lengths[:, w])
        assert pose_error(poses_at(q0[ok], w, table.params[ok, w], R, table.lengths[ok, w, None])[:, 0], q1[ok]) < 1e-6
    # Straight ahead at any distance is the straight line.
    ahead = (q0[:, 2] == 0.0) & (q1[:, 2] == 0.0) & (q1[:, 1] == 0.0) & (q0[:, 0] == 0.0)
    assert np.allclose(best.lengths[ahead], q1[ahead, 0], rtol=1e-12, atol=1e-8)  # 0 below the coincidence limit
    tangent = word_lengths([0.0, 0.0, 0.0], [2 * R, 2 * R, 0.0], R)
    assert tangent.lengths[LSR] == pytest.approx(np.pi * R, rel=1e-9)
    assert tangent.params[LSR, 1] < 1e-6
    loop = word_lengths([0.0, 0.0, 0.0], [4 * R, 0.0, 0.0], R)
    assert np.isfinite(loop.lengths[[RLR, LRL]]).all()
    assert loop.params[[RLR, LRL], 1] == pytest.approx([np.pi * R, np.pi * R], rel=1e-6)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="shape"):
        shortest([0, 0], [1, 1, 0], R)
    with pytest.raises(ValueError, match="non-finite"):
        shortest_length([0, 0, np.nan], [1, 1, 0], R)
    with pytest.raises(ValueError, match="radius"):
        word_lengths([0, 0, 0], [1, 1, 0], 0.0)
    with pytest.raises(ValueError, match="broadcast"):
        shortest(np.zeros((2, 3)), np.zeros((3, 3)), R)
    with pytest.raises(ValueError, match="codes"):
        poses_at([0, 0, 0], 6, [1, 1, 1], R, 0.5)
    with pytest.raises(ValueError, match="non-negative"):
        poses_at([0, 0, 0], LSL, [1, -1, 1], R, 0.5)
    with pytest.raises(ValueError, match="step"):
        sample_path([0, 0, 0], LSL, [1, 1, 1], R, 0.0)
    with pytest.raises(ValueError, match="goal"):
        sample_path([0, 0, 0], LSL, [0, 1, 0], R, 0.1, goal=[2.0, 0.0, 0.0])


# --- the convenience object ---------------------------------------------------------------------------------------


def test_dubins_path_object():
    path = DubinsPath.shortest([0.5, 0.4, 0.0], [2.0, 3.0, 2.5], R)
    assert path.length == pytest.approx(float(shortest_length([0.5, 0.4, 0.0], [2.0, 3.0, 2.5], R)), rel=1e-12)
    assert path.word_name == WORDS[path.word]
    assert isinstance(path.start, Pose)
    assert isinstance(path.end, Pose)
    assert pose_error(path.end, [2.0, 3.0, 2.5]) < 1e-9
    assert path.goal == Pose(2.0, 3.0, 2.5)
    samples = path.sample()
    assert np.array_equal(samples[-1], [2.0, 3.0, 2.5])
    assert samples.shape[1] == 3
    built = DubinsPath(path.start, path.word, path.params, path.radius)  # no goal: ends at the computed end
    assert pose_error(built.sample(0.2)[-1], path.end) == 0.0
    still = DubinsPath.shortest([1.0, 1.0, 0.3], [1.0, 1.0, 0.3], R)
    assert still.length == 0.0
    assert still.sample().shape == (1, 3)


# --- the benchmark library ----------------------------------------------------------------------------------------


def test_bench_dubins_small_run():
    pytest.importorskip("ompl.base")
    from scripts.benchmarks.dubins import bench_dubins

    res = bench_dubins(pairs=300, radius=R, seed=1, repeat=1)
    assert res.pairs == 300
    assert res.max_rel_diff < 1e-6
    assert min(res.shortest_length_s, res.shortest_s, res.ompl_loop_s, res.ompl_calls_s) > 0
    assert res.rate(res.shortest_s) == pytest.approx(300 / res.shortest_s)


def test_bench_dubins_names_the_extra_without_ompl(monkeypatch):
    import sys

    from relopush_env.errors import RelopushError
    from scripts.benchmarks.dubins import bench_dubins

    monkeypatch.setitem(sys.modules, "ompl.base", None)
    with pytest.raises(RelopushError, match=r"pip install 'relopush\[test\]'"):
        bench_dubins(pairs=10, repeat=1)


def test_scalar_csc_length_and_long_path_match_the_vectorised_core():
    from planner.motion.dubins import csc_length, long_path

    rng = np.random.default_rng(11)
    n = 3000
    a = np.column_stack([rng.uniform(0, 4, n), rng.uniform(0, 5.2, n), rng.uniform(-4, 4, n)])
    b = np.column_stack([rng.uniform(0, 4, n), rng.uniform(0, 5.2, n), rng.uniform(-4, 4, n)])
    ref = word_lengths(a, b, 1.43).lengths[:, :4].min(axis=1)
    mine = np.array([csc_length(x, y, 1.43) for x, y in zip(a.tolist(), b.tolist(), strict=True)])
    assert np.allclose(mine, ref, rtol=1e-12, atol=1e-12)
    flags = np.array([long_path(x, y, 1.43) for x, y in zip(a.tolist(), b.tolist(), strict=True)])
    assert np.array_equal(flags, is_long_path(a, b, 1.43))
    assert flags.any()
    assert (~flags).any()
    # On long-path pairs the best CSC word is the Dubins distance.
    assert np.allclose(mine[flags], shortest_length(a[flags], b[flags], 1.43), rtol=1e-12)
