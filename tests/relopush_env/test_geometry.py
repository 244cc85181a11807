import math

import numpy as np
import pytest

from relopush_env.geometry import (
    Pose,
    Rect,
    angle_diff,
    angle_diff_mod,
    arc_length,
    compose,
    inverse,
    outside_depth,
    overlap_depth,
    rect_corners,
    rects_inside,
    rects_overlap,
    relative,
    transform_points,
    wrap_angle,
)


def test_wrap_angle_range_and_pi():
    a = np.linspace(-20, 20, 10001)
    w = wrap_angle(a)
    assert np.all(w > -math.pi)
    assert np.all(w <= math.pi)
    assert np.allclose(np.cos(w), np.cos(a))
    assert np.allclose(np.sin(w), np.sin(a))
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    inside = np.linspace(-3.14, 3.14, 1001)
    assert np.array_equal(wrap_angle(inside), inside)


def test_angle_diff_and_modulo_symmetry():
    assert angle_diff(math.pi - 0.1, -math.pi + 0.1) == pytest.approx(-0.2)
    assert angle_diff_mod(0.0, math.pi / 2 + 0.05, math.pi / 2) == pytest.approx(0.05)
    assert angle_diff_mod(0.0, math.pi / 4, math.pi / 2) == pytest.approx(math.pi / 4)
    assert angle_diff_mod(0.1, math.pi + 0.1, math.pi) == pytest.approx(0.0, abs=1e-12)


def test_compose_inverse_relative_identities():
    rng = np.random.default_rng(0)
    a = np.column_stack([rng.uniform(-5, 5, (100, 2)), rng.uniform(-4, 4, 100)])
    b = np.column_stack([rng.uniform(-5, 5, (100, 2)), rng.uniform(-4, 4, 100)])
    ident = compose(a, inverse(a))
    assert np.allclose(ident, 0.0, atol=1e-12)
    assert np.allclose(compose(a, relative(a, b)), np.column_stack([b[:, :2], wrap_angle(b[:, 2])]))
    c = compose(a, b)
    # Composition is associative.
    d = np.column_stack([rng.uniform(-5, 5, (100, 2)), rng.uniform(-4, 4, 100)])
    assert np.allclose(compose(compose(a, b), d), compose(a, compose(b, d)))
    assert c.shape == (100, 3)


def test_compose_closed_form():
    out = compose([1.0, 2.0, math.pi / 2], [1.0, 0.0, 0.0])
    assert np.allclose(out, [1.0, 3.0, math.pi / 2])


def test_transform_points_rotation():
    pts = transform_points([0.0, 0.0, math.pi / 2], [[1.0, 0.0], [0.0, 1.0]])
    assert np.allclose(pts, [[0.0, 1.0], [-1.0, 0.0]])


def test_rect_corners_area_and_offset():
    r = Rect(0.495, 0.285, 0.1275)
    c = r.corners(Pose(1.0, 1.0, 0.3))
    # Shoelace area equals length * width, counter-clockwise.
    x, y = c[:, 0], c[:, 1]
    area = 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert area == pytest.approx(0.495 * 0.285)
    assert np.allclose(c.mean(axis=0), r.centers(np.array([1.0, 1.0, 0.3])))
    assert np.allclose(rect_corners(np.array([1.0, 1.0, 0.3]), 0.495, 0.285, 0.1275), c)


def test_overlap_closed_forms():
    box = Rect(1.0, 1.0)
    a = box.corners([0.0, 0.0, 0.0])
    assert overlap_depth(a, box.corners([0.9, 0.0, 0.0])) == pytest.approx(0.1)
    assert overlap_depth(a, box.corners([1.2, 0.0, 0.0])) == pytest.approx(-0.2)
    assert not rects_overlap(a, box.corners([1.0, 0.0, 0.0]))  # touching is not overlapping
    assert rects_overlap(a, box.corners([1.05, 0.0, 0.0]), clearance=0.1)
    # A rotated square whose corner pokes in: corner at 0.5 + ... along x.
    rot = box.corners([0.5 + math.sqrt(0.5) - 0.05, 0.0, math.pi / 4])
    assert overlap_depth(a, rot) == pytest.approx(0.05)


def test_overlap_matches_shapely_on_random_pairs():
    from shapely.geometry import Polygon

    rng = np.random.default_rng(1)
    n = 2000
    pa = np.column_stack([rng.uniform(0, 1, (n, 2)), rng.uniform(-3, 3, n)])
    pb = np.column_stack([rng.uniform(0, 1, (n, 2)), rng.uniform(-3, 3, n)])
    ca = rect_corners(pa, rng.uniform(0.1, 0.6, n), rng.uniform(0.1, 0.6, n))
    cb = rect_corners(pb, rng.uniform(0.1, 0.6, n), rng.uniform(0.1, 0.6, n))
    ours = rects_overlap(ca, cb)
    theirs = np.array([Polygon(x).intersection(Polygon(y)).area > 1e-12 for x, y in zip(ca, cb, strict=True)])
    assert np.array_equal(ours, theirs)


def test_overlap_broadcasts_all_pairs():
    box = Rect(0.2, 0.2)
    a = box.corners(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    b = box.corners(np.array([[0.1, 0.0, 0.0], [5.0, 5.0, 0.0], [1.1, 0.1, 0.5]]))
    m = rects_overlap(a[:, None], b[None, :])
    assert m.shape == (2, 3)
    assert m.tolist() == [[True, False, False], [False, False, True]]


def test_inside_and_outside_depth():
    box = Rect(0.2, 0.2)
    bounds = (0.0, 0.0, 4.0, 5.2)
    assert rects_inside(box.corners([0.1, 0.1, 0.0]), bounds)
    assert not rects_inside(box.corners([0.05, 1.0, 0.0]), bounds)
    assert outside_depth(box.corners([0.05, 1.0, 0.0]), bounds) == pytest.approx(0.05)
    assert outside_depth(box.corners([2.0, 2.0, 0.0]), bounds) == pytest.approx(-1.9)
    assert not rects_inside(box.corners([0.15, 1.0, 0.0]), bounds, margin=0.1)


def test_arc_length_polyline():
    assert arc_length([[0, 0], [3, 4], [3, 5]]) == pytest.approx(6.0)
    assert arc_length([[1, 1]]) == 0.0


def _projection_depth(a, b):
    """Independent separating-axis depth: project all corners on the four edge normals."""
    best = np.inf
    for rect in (a, b):
        for e in (rect[1] - rect[0], rect[3] - rect[0]):
            u = e / np.linalg.norm(e)
            pa, pb = a @ u, b @ u
            best = min(best, min(pa.max() - pb.min(), pb.max() - pa.min()))
    return best


def test_overlap_depth_equals_corner_projections():
    rng = np.random.default_rng(5)
    n = 500
    pa = np.column_stack([rng.uniform(0, 1, (n, 2)), rng.uniform(-4, 4, n)])
    pb = np.column_stack([rng.uniform(0, 1, (n, 2)), rng.uniform(-4, 4, n)])
    ca = rect_corners(pa, rng.uniform(0.05, 0.8, n), rng.uniform(0.05, 0.8, n), rng.uniform(-0.2, 0.2, n))
    cb = rect_corners(pb, rng.uniform(0.05, 0.8, n), rng.uniform(0.05, 0.8, n))
    ours = overlap_depth(ca, cb)
    ref = np.array([_projection_depth(x, y) for x, y in zip(ca, cb, strict=True)])
    assert np.allclose(ours, ref, atol=1e-12)
    # Symmetric in its arguments.
    assert np.allclose(overlap_depth(cb, ca), ours, atol=1e-12)
