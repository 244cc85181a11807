import math

import numpy as np
import pytest

from planner.motion.collision import (
    Attached,
    CollisionConfig,
    Obstacles,
    PathBatch,
    footprints_free,
    push_attachments,
    sample_flat,
    sweep,
    sweep_paths,
)
from planner.motion.dubins import sample_path, shortest
from relopush_env.config import ConfigError
from relopush_env.geometry import Bounds, Rect, outside_depth, overlap_depth, rect_corners
from relopush_env.robot import load_robot_spec

BOUNDS = Bounds(0.0, 0.0, 4.0, 5.2)


def _random_paths(rng, n, radius=1.43):
    a = np.column_stack([rng.uniform(0.5, 3.5, (n, 2)), rng.uniform(-3, 3, n)])
    b = np.column_stack([rng.uniform(0.5, 3.5, (n, 2)), rng.uniform(-3, 3, n)])
    best = shortest(a, b, radius)
    return a, b, PathBatch(a, best.words, best.params, best.lengths, radius)


def test_sample_flat_matches_single_path_sampling():
    rng = np.random.default_rng(1)
    a, b, paths = _random_paths(rng, 20)
    poses, pid = sample_flat(paths, 0.05)
    for i in range(20):
        mine = poses[pid == i]
        ref = sample_path(a[i], int(paths.words[i]), paths.params[i], paths.radius, 0.05)
        assert np.allclose(mine[0, :2], a[i][:2])
        assert np.allclose(mine[-1, :2], b[i, :2], atol=1e-6)
        steps = np.linalg.norm(np.diff(mine[:, :2], axis=0), axis=1)
        assert steps.max() <= 0.05 + 1e-9
        assert len(mine) >= len(ref) - 1


def _brute_force(poses, pid, n_paths, rects, clearances, obstacles_corners, bounds):
    # One sample and one obstacle at a time: no broad phase, no batching.
    wall = np.zeros(n_paths, dtype=bool)
    hits = np.zeros((n_paths, len(obstacles_corners)), dtype=bool)
    for rect, clr in zip(rects, clearances, strict=True):
        corners = rect.corners(poses)
        for s, p in enumerate(pid):
            if outside_depth(corners[s], bounds) > 0.0:
                wall[p] = True
            for j, oc in enumerate(obstacles_corners):
                d = float(overlap_depth(corners[s], oc))
                if (clr > 0 and d > -clr) or (clr == 0 and d > 1e-9):
                    hits[p, j] = True
    return wall, hits


@pytest.mark.parametrize("clearance", [0.0, 0.03])
def test_sweep_equals_brute_force(clearance):
    rng = np.random.default_rng(2)
    spec = load_robot_spec("mushr")
    _, _, paths = _random_paths(rng, 12)
    obs_poses = np.column_stack([rng.uniform(0.3, 3.7, (10, 2)), rng.uniform(-3, 3, 10)])
    obstacles = Obstacles.from_poses(obs_poses, [0.15, 0.15])
    cfg = CollisionConfig(robot_clearance=clearance, box_clearance=clearance)
    body, box = push_attachments(spec, [0.15, 0.15], np.zeros(12, dtype=int), cfg)
    poses, pid = sample_flat(paths, 0.05)
    res = sweep(poses, pid, 12, (body, box), obstacles, BOUNDS)
    rects = [spec.footprint, Rect(0.15, 0.15, spec.front_overhang + 0.075)]
    wall, hits = _brute_force(poses, pid, 12, rects, [clearance, clearance], obstacles.corners, BOUNDS)
    assert np.array_equal(res.wall, wall)
    assert np.array_equal(res.hits, hits)
    assert hits.any()
    assert (~hits).any()
    chunked = sweep_paths(
        paths,
        (body, box),
        obstacles,
        BOUNDS,
        CollisionConfig(chunk=7, robot_clearance=clearance, box_clearance=clearance),
    )
    assert np.array_equal(chunked.wall, wall)
    assert np.array_equal(chunked.hits, hits)


def test_touching_is_not_a_hit_but_clearance_is():
    rect = Rect(1.0, 1.0)
    obstacles = Obstacles.from_poses([[2.0, 2.0, 0.0]], [1.0, 1.0])
    touching = np.array([[1.0, 2.0, 0.0]])
    assert footprints_free(touching, rect, obstacles, BOUNDS)
    assert not footprints_free(touching, rect, obstacles, BOUNDS, clearance=0.01)
    assert not footprints_free(np.array([[1.01, 2.0, 0.0]]), rect, obstacles, BOUNDS)
    assert footprints_free(np.array([[0.5, 2.0, 0.0]]), rect, obstacles, BOUNDS)
    assert not footprints_free(np.array([[0.49, 3.5, 0.0]]), rect, obstacles, BOUNDS)
    assert not footprints_free(np.array([[1.0, 3.5, 0.0]]), rect, obstacles, BOUNDS, wall_clearance=0.6)


def test_free_with_ignore_mask():
    attached = (Attached.uniform(Rect(0.2, 0.2), 0.0, 2),)
    obstacles = Obstacles.from_poses([[1.0, 1.0, 0.0], [3.0, 3.0, 0.0]], [0.2, 0.2])
    poses = np.array([[1.0, 1.0, 0.0], [3.0, 3.0, 0.0]])
    res = sweep(poses, [0, 1], 2, attached, obstacles, BOUNDS)
    assert res.hits.tolist() == [[True, False], [False, True]]
    assert res.free().tolist() == [False, False]
    assert res.free(np.eye(2, dtype=bool)).tolist() == [True, True]


def test_collision_config_rejects_bad_values():
    with pytest.raises(ConfigError, match="sample_step"):
        CollisionConfig(sample_step=0.1)
    with pytest.raises(ConfigError, match="box_clearance"):
        CollisionConfig(box_clearance=-1.0)


def test_push_attachment_geometry():
    spec = load_robot_spec("mushr")
    body, box = push_attachments(spec, [[0.2, 0.1]], [1], CollisionConfig())
    # Pushed from an odd side, the box's second dimension lies along the heading.
    assert box.length[0] == pytest.approx(0.1)
    assert box.width[0] == pytest.approx(0.2)
    assert box.offset[0] == pytest.approx(spec.front_overhang + 0.05)
    assert body.length[0] == pytest.approx(spec.length)
    corners = rect_corners(np.array([0.0, 0.0, math.pi / 2]), box.length, box.width, box.offset)
    assert corners[..., 1].min() == pytest.approx(spec.front_overhang)
