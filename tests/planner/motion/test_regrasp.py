import math

import numpy as np
import pytest

from planner.motion.collision import Obstacles
from planner.motion.regrasp import RegraspConfig, build_library, find_regrasp, library_for
from relopush_env.config import ConfigError
from relopush_env.geometry import Bounds, Rect, angle_diff, compose, outside_depth, overlap_depth
from relopush_env.robot import load_robot_spec

SPEC = load_robot_spec("mushr")
BOUNDS = Bounds(0.0, 0.0, 4.0, 5.2)


@pytest.fixture(scope="module")
def library():
    return library_for(SPEC, (0.15, 0.15), 0.45, 0.46, RegraspConfig())


def _check_kinematics(path, radius):
    d = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)
    assert d.max() <= 0.05 + 1e-9
    turn = np.abs(angle_diff(path[1:, 2], path[:-1, 2]))
    # A chord d of an arc of radius r turns the heading by 2 asin(d / 2r): the most a radius-r path can.
    assert np.all(turn <= 2.0 * np.arcsin(np.minimum(1.0, d / (2.0 * radius))) * (1 + 1e-6) + 1e-9)
    assert set(np.unique(path[:, 3])) <= {-1.0, 1.0}


@pytest.mark.parametrize("m", [1, 2, 3])
def test_library_manoeuvres_go_from_contact_to_the_other_face(library, m):
    paths, counts = library.paths[m], library.counts[m]
    assert len(paths) >= 10
    box = Rect(0.15, 0.15).corners(np.zeros(3))
    goal = np.array([-0.46 * math.cos(m * math.pi / 2), -0.46 * math.sin(m * math.pi / 2), m * math.pi / 2])
    for path, n, length in zip(paths, counts, library.lengths[m], strict=True):
        p = path[:n]
        assert np.allclose(p[0, :3], [-0.45, 0.0, 0.0], atol=1e-9)
        assert np.allclose(p[-1, :2], goal[:2], atol=1e-9)
        assert abs(angle_diff(p[-1, 2], goal[2])) < 1e-9
        _check_kinematics(p, SPEC.r_free)
        assert np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).sum() == pytest.approx(length, rel=2e-3)
        # Off the box everywhere (touching allowed at the contact end).
        assert np.all(overlap_depth(SPEC.footprint.corners(p[:, :3]), box) <= 1e-6)
    assert np.all(np.diff(library.lengths[m]) >= 0.0)


def test_find_regrasp_in_open_space_is_the_shortest(library):
    frame = np.array([2.0, 2.6, 0.3])
    path = find_regrasp(library, frame, 2, Obstacles.empty(), BOUNDS, SPEC, 0.01)
    assert path is not None
    n = library.counts[2][0]
    assert np.allclose(path[:, :3], compose(frame, library.paths[2][0, :n, :3]))
    assert np.allclose(path[0, :2], frame[:2] - 0.45 * np.array([math.cos(0.3), math.sin(0.3)]))


def test_find_regrasp_avoids_obstacles_or_gives_up(library):
    frame = np.array([2.0, 2.6, 0.0])
    first = find_regrasp(library, frame, 2, Obstacles.empty(), BOUNDS, SPEC, 0.01)
    assert first is not None
    # Put a box on the shortest manoeuvre: another one is returned, and it is free.
    mid = first[len(first) // 2, :2]
    blocker = Obstacles.from_poses([[mid[0], mid[1], 0.0]], [0.15, 0.15])
    other = find_regrasp(library, frame, 2, blocker, BOUNDS, SPEC, 0.01)
    assert other is not None
    assert not np.array_equal(other, first)
    assert np.all(overlap_depth(SPEC.footprint.corners(other[:, :3]), blocker.corners[0]) <= -0.01 + 1e-9)
    assert np.all(outside_depth(SPEC.footprint.corners(other[:, :3]), BOUNDS) <= -0.01 + 1e-9)
    # A ring of boxes around the box leaves no room at all.
    ring = [
        [2.0 + 0.9 * math.cos(a), 2.6 + 0.9 * math.sin(a), a] for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)
    ]
    walls = Obstacles.from_poses(ring, [0.3, 0.15])
    assert find_regrasp(library, frame, 2, walls, BOUNDS, SPEC, 0.01) is None


def test_library_is_built_once():
    a = library_for(SPEC, (0.15, 0.15), 0.45, 0.46, RegraspConfig())
    b = library_for(SPEC, (0.15, 0.15), 0.45, 0.46, RegraspConfig())
    assert a is b
    small = build_library(SPEC, (0.15, 0.15), 0.45, 0.46, RegraspConfig(n_shortest=2, n_compact=0))
    assert all(len(small.paths[m]) == 2 for m in (1, 2, 3))
    with pytest.raises(ConfigError, match="radii"):
        RegraspConfig(radii=())


def test_find_regrasp_is_the_first_wholly_free_manoeuvre(library):
    """The coarse-then-fine query equals checking every sample of every manoeuvre in library order."""
    rng = np.random.default_rng(3)
    for _ in range(6):
        frame = np.array([rng.uniform(1.0, 3.0), rng.uniform(1.0, 4.2), rng.uniform(-math.pi, math.pi)])
        poses = np.column_stack([frame[:2] + rng.uniform(-1.2, 1.2, (6, 2)), rng.uniform(-math.pi, math.pi, 6)])
        far = np.hypot(*(poses[:, :2] - frame[:2]).T) > 0.3
        obstacles = Obstacles.from_poses(poses[far], [0.15, 0.15])
        m = int(rng.integers(1, 4))
        expected = None
        for path, n in zip(library.paths[m], library.counts[m], strict=True):
            world = compose(frame, path[:n, :3])
            depth = outside_depth(SPEC.footprint.corners(world), BOUNDS)
            if len(obstacles):
                depth = np.maximum(
                    depth, overlap_depth(SPEC.footprint.corners(world)[:, None], obstacles.corners).max(1)
                )
            if np.all(depth <= -0.01 + 1e-12):
                expected = world
                break
        found = find_regrasp(library, frame, m, obstacles, BOUNDS, SPEC, 0.01)
        if expected is None:
            assert found is None
        else:
            assert found is not None
            assert np.allclose(found[:, :3], expected)


def test_a_face_without_manoeuvres_gives_none():
    # The 1.6 x 0.1 m walls of tests/data/nonmonotone.json pushed along their long side: no manoeuvre of the
    # library gets round to the opposite face without hitting the box (it used to fail reshaping an empty array).
    contact = SPEC.contact_offset(0.8)
    thin = library_for(SPEC, (1.6, 0.1), contact, contact + SPEC.prepush_gap, RegraspConfig())
    assert len(thin.paths[2]) == 0
    frame = np.array([2.0, 2.6, 0.0])
    assert find_regrasp(thin, frame, 2, Obstacles.empty(), BOUNDS, SPEC, 0.01) is None
    for m in (1, 3):
        path = find_regrasp(thin, frame, m, Obstacles.empty(), BOUNDS, SPEC, 0.01)
        assert path is not None
        _check_kinematics(path, SPEC.r_free)
