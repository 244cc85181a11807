"""The configuration-space lookup is conservative against exact separating-axis checks (relopush_env.geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.motion.cspace import FREE, HIT, UNKNOWN, ConfigurationSpace, collision_depth, grow_rects
from relopush_env.geometry import Bounds, outside_depth, overlap_depth, rect_corners
from relopush_env.robot import load_robot_spec

SPEC = load_robot_spec("mushr")
BOUNDS = Bounds(0.0, 0.0, 4.0, 5.2)
TOL = 1e-6


def random_world(rng: np.random.Generator, n: int = 13) -> tuple[np.ndarray, np.ndarray]:
    poses = np.column_stack([rng.uniform(0.3, 3.7, n), rng.uniform(0.3, 4.9, n), rng.uniform(-np.pi, np.pi, n)])
    sizes = rng.uniform(0.1, 0.4, (n, 2))
    return poses, sizes


def reference_depth(poses: np.ndarray, box_poses: np.ndarray, sizes: np.ndarray, clearance: float) -> np.ndarray:
    """Independent exact check: geometry's separating axes on boxes grown by the clearance (rebuilt from sizes)."""
    boxes = rect_corners(box_poses, sizes[:, 0] + 2 * clearance, sizes[:, 1] + 2 * clearance)
    robot = SPEC.footprint.corners(poses)
    inner = Bounds(
        BOUNDS.x_min + clearance, BOUNDS.y_min + clearance, BOUNDS.x_max - clearance, BOUNDS.y_max - clearance
    )
    out = outside_depth(robot[:, None], inner).reshape(-1)
    return np.asarray(np.maximum(out, overlap_depth(robot[:, None], boxes[None]).max(axis=1)))


def near_contact_poses(rng: np.random.Generator, box_poses: np.ndarray, sizes: np.ndarray, m: int) -> np.ndarray:
    """Robot poses with the bumper within a few centimetres of a box face, slightly turned: the hard cases."""
    i = rng.integers(len(box_poses), size=m)
    side = rng.integers(4, size=m)
    psi = box_poses[i, 2] + side * np.pi / 2
    half = 0.5 * sizes[i, side % 2]
    gap = rng.uniform(-0.03, 0.05, m)
    back = SPEC.front_overhang + half + gap
    lateral = rng.uniform(-0.15, 0.15, m)
    yaw = psi + rng.normal(0.0, 0.1, m)
    x = box_poses[i, 0] - back * np.cos(psi) - lateral * np.sin(psi)
    y = box_poses[i, 1] - back * np.sin(psi) + lateral * np.cos(psi)
    return np.column_stack([x, y, np.arctan2(np.sin(yaw), np.cos(yaw))])


def near_wall_poses(rng: np.random.Generator, m: int) -> np.ndarray:
    """Poses with the footprint near a wall; half of them nearly axis-aligned (the rotation margin is slack there)."""
    yaw = np.where(
        rng.random(m) < 0.5, rng.uniform(-np.pi, np.pi, m), rng.integers(4, size=m) * np.pi / 2 + rng.normal(0, 0.01, m)
    )
    yaw = np.arctan2(np.sin(yaw), np.cos(yaw))
    x = rng.choice([BOUNDS.x_min, BOUNDS.x_max], m) + rng.uniform(-0.45, 0.45, m)
    y = rng.uniform(BOUNDS.y_min, BOUNDS.y_max, m)
    swap = rng.random(m) < 0.5
    x2 = np.where(swap, rng.uniform(BOUNDS.x_min, BOUNDS.x_max, m), x)
    y2 = np.where(swap, rng.choice([BOUNDS.y_min, BOUNDS.y_max], m) + rng.uniform(-0.45, 0.45, m), y)
    return np.column_stack([x2, y2, yaw])


@pytest.mark.parametrize(
    ("resolution", "bins", "clearance"),
    [
        (0.02, 72, 0.0),
        (0.02, 72, 0.01),  # the transit planner's default
        pytest.param(0.05, 36, 0.02, marks=pytest.mark.slow),
        pytest.param(0.013, 100, 0.005, marks=pytest.mark.slow),
    ],
)
def test_lookup_is_conservative(resolution: float, bins: int, clearance: float) -> None:
    rng = np.random.default_rng(7)
    box_poses, sizes = random_world(rng)
    obstacles = rect_corners(box_poses, sizes[:, 0], sizes[:, 1])
    cs = ConfigurationSpace(
        BOUNDS, obstacles, SPEC.footprint, resolution=resolution, heading_bins=bins, clearance=clearance
    )
    n = 12_000
    uniform = np.column_stack([rng.uniform(-0.3, 4.3, n), rng.uniform(-0.3, 5.5, n), rng.uniform(-np.pi, np.pi, n)])
    poses = np.concatenate([uniform, near_contact_poses(rng, box_poses, sizes, n), near_wall_poses(rng, n // 2)])
    # Near contacts, headings exactly on bin edges and positions exactly on cell edges: the extremes of a cell.
    edges = near_contact_poses(rng, box_poses, sizes, n)
    edges[:, 2] = -math.pi + np.round((edges[:, 2] + math.pi) / (2 * math.pi / bins)) * (2 * math.pi / bins)
    edges[:, :2] = np.round(edges[:, :2] / resolution) * resolution - rng.integers(2, size=(n, 2)) * 1e-12
    poses = np.concatenate([poses, edges])
    cls = cs.classify(poses)
    with_clearance = reference_depth(poses, box_poses, sizes, clearance)
    touching = reference_depth(poses, box_poses, sizes, 0.0)
    false_free = (cls == FREE) & (with_clearance > TOL)
    false_hit = (cls == HIT) & (touching <= TOL)
    assert not false_free.any(), f"{int(false_free.sum())} poses looked up FREE are in collision"
    assert not false_hit.any(), f"{int(false_hit.sum())} poses looked up HIT are free"
    # ... and it is informative: clearly free or clearly colliding poses are decided without the exact check.
    margin = 2.0 * resolution + 2.0 * SPEC.footprint.circumradius * 2.0 * math.pi / bins
    on_grid = (poses[:, 0] >= 0.0) & (poses[:, 0] < 4.0) & (poses[:, 1] >= 0.0) & (poses[:, 1] < 5.2)
    assert (cls[with_clearance < -margin] == FREE).all()
    assert (cls[on_grid & (touching > margin)] == HIT).all()
    band = (cls[:n] == UNKNOWN)[on_grid[:n]].mean()  # uniform poses on the grid: a thin band around obstacles
    assert 0.0 < band < 0.3


def test_fast_exact_check_equals_the_reference() -> None:
    rng = np.random.default_rng(8)
    box_poses, sizes = random_world(rng)
    obstacles = rect_corners(box_poses, sizes[:, 0], sizes[:, 1])
    cs = ConfigurationSpace(BOUNDS, obstacles, SPEC.footprint, clearance=0.015)
    poses = np.concatenate(
        [
            near_contact_poses(rng, box_poses, sizes, 5000),
            near_wall_poses(rng, 2000),
            np.column_stack([rng.uniform(0, 4, 3000), rng.uniform(0, 5.2, 3000), rng.uniform(-4, 4, 3000)]),
        ]
    )
    relaxed = rng.random(len(poses)) < 0.5
    fast = cs.exact_depth(poses, relaxed)
    ref = np.where(
        relaxed, reference_depth(poses, box_poses, sizes, 0.0), reference_depth(poses, box_poses, sizes, 0.015)
    )
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(cs.exact_free(poses, relaxed), ref <= cs.penetration_tol)
    # The combined query answers exactly what the exact check answers.
    np.testing.assert_array_equal(cs.is_free(poses, relaxed), cs.exact_free(poses, relaxed))


def test_touching_is_not_a_collision() -> None:
    box = np.array([[2.0, 2.5, 0.3]])
    size = np.array([[0.15, 0.15]])
    obstacles = rect_corners(box, size[:, 0], size[:, 1])
    cs = ConfigurationSpace(BOUNDS, obstacles, SPEC.footprint)
    off = SPEC.contact_offset(0.075)
    psi = 0.3
    contact = np.array([[2.0 - off * math.cos(psi), 2.5 - off * math.sin(psi), psi]])
    assert cs.exact_free(contact).all()
    assert cs.classify(contact)[0] == UNKNOWN
    deeper = contact + np.array([[1e-4 * math.cos(psi), 1e-4 * math.sin(psi), 0.0]])
    assert not cs.exact_free(deeper).any()
    # Touching the wall is free too, crossing it is not.
    at_wall = np.array([[SPEC.rear_overhang, 1.0, 0.0]])
    assert cs.exact_free(at_wall).all()
    assert not cs.exact_free(at_wall - [[1e-4, 0.0, 0.0]]).any()


def test_empty_world_and_walls() -> None:
    cs = ConfigurationSpace(BOUNDS, np.zeros((0, 4, 2)), SPEC.footprint, clearance=0.01)
    assert cs.status.shape == cs.shape == (72, 260, 200)
    centre = np.array([[2.0, 2.6, 0.4], [0.0, 0.0, 0.0], [10.0, 2.0, 0.0]])
    np.testing.assert_array_equal(cs.classify(centre), [FREE, HIT, UNKNOWN])  # off the grid: UNKNOWN
    np.testing.assert_array_equal(cs.exact_free(centre), [True, False, False])


def test_grow_rects_matches_larger_rectangles() -> None:
    rng = np.random.default_rng(9)
    poses, sizes = random_world(rng, 20)
    corners = rect_corners(poses, sizes[:, 0], sizes[:, 1])
    grown = grow_rects(corners, 0.03)
    np.testing.assert_allclose(grown, rect_corners(poses, sizes[:, 0] + 0.06, sizes[:, 1] + 0.06), atol=1e-12)
    np.testing.assert_allclose(grow_rects(corners[:, ::-1], 0.03), grown[:, ::-1], atol=1e-12)  # either orientation


def test_collision_depth_reference() -> None:
    box = rect_corners(np.array([[1.0, 1.0, 0.0]]), 0.2, 0.2)
    # Footprint at the origin heading +x reaches 0.375 ahead: 0.125 m into a box whose face is at x = 0.9 ...
    pose = np.array([[0.65, 1.0, 0.0]])
    assert collision_depth(pose, SPEC.footprint, box, BOUNDS)[0] == pytest.approx(0.125, abs=1e-12)
    # ... and the rear sticks 0.07 m out of the workspace when the rear axle is 0.05 m from the wall.
    assert collision_depth(np.array([[0.05, 3.0, 0.0]]), SPEC.footprint, box, BOUNDS)[0] == pytest.approx(0.07)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"resolution": 0.0}, "resolution"), ({"heading_bins": 0}, "heading_bins"), ({"clearance": -0.1}, "clearance")],
)
def test_bad_settings_are_rejected(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ConfigurationSpace(BOUNDS, np.zeros((0, 4, 2)), SPEC.footprint, **kwargs)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------------- size


def test_a_region_tabulates_the_cells_of_the_whole_workspace_it_covers() -> None:
    rng = np.random.default_rng(9)
    box_poses, sizes = random_world(rng)
    obstacles = rect_corners(box_poses, sizes[:, 0], sizes[:, 1])
    whole = ConfigurationSpace(BOUNDS, obstacles, SPEC.footprint, clearance=0.01)
    region = Bounds(1.0, 2.0, 3.0, 4.4)  # 100 x 120 cells from cell (50, 100) of the whole table
    part = ConfigurationSpace(BOUNDS, obstacles, SPEC.footprint, clearance=0.01, region=region)
    assert part.shape == (72, 120, 100)
    np.testing.assert_array_equal(part.status, whole.status[:, 100:220, 50:150])
    # Lookups agree inside the region; outside it every pose is UNKNOWN (the exact check decides), and the exact
    # check still sees every wall and box.
    poses = np.column_stack(
        [rng.uniform(-0.3, 4.3, 20_000), rng.uniform(-0.3, 5.5, 20_000), rng.uniform(-4, 4, 20_000)]
    )
    inside = (poses[:, 0] >= 1.0) & (poses[:, 0] < 3.0) & (poses[:, 1] >= 2.0) & (poses[:, 1] < 4.4)
    np.testing.assert_array_equal(part.classify(poses[inside]), whole.classify(poses[inside]))
    assert (part.classify(poses[~inside]) == UNKNOWN).all()
    np.testing.assert_array_equal(part.exact_depth(poses), whole.exact_depth(poses))
    assert (part.is_free(poses) == whole.is_free(poses)).all()


def test_the_cell_count_is_bounded_and_a_deadline_stops_the_tabulation() -> None:
    with pytest.raises(ValueError, match=r"has 3744000 cells, more than max_cells=1000000"):
        ConfigurationSpace(BOUNDS, np.zeros((0, 4, 2)), SPEC.footprint, max_cells=1_000_000)
    rng = np.random.default_rng(10)
    box_poses, sizes = random_world(rng, n=5)
    obstacles = rect_corners(box_poses, sizes[:, 0], sizes[:, 1])
    calls: list[int] = []

    def count() -> None:
        calls.append(1)

    ConfigurationSpace(BOUNDS, obstacles, SPEC.footprint, deadline=count)
    assert len(calls) == 72 // 8 + 5  # once per chunk of heading bins, once per box

    class StopError(Exception):
        pass

    def stop() -> None:
        raise StopError

    with pytest.raises(StopError):
        ConfigurationSpace(BOUNDS, obstacles, SPEC.footprint, deadline=stop)
