import math

import numpy as np
import pytest

from planner.motion.push_pose import arrival_headings, box_from_robot, contact_pose, push_heading, robot_behind
from relopush_env.geometry import angle_diff, angle_diff_mod


def test_contact_pose_is_behind_the_face():
    box = np.array([1.0, 2.0, 0.3])
    for k in range(4):
        c = contact_pose(box, k, 0.45)
        psi = 0.3 + k * math.pi / 2
        assert angle_diff(c[2], psi) == pytest.approx(0.0, abs=1e-12)
        assert np.hypot(*(box[:2] - c[:2])) == pytest.approx(0.45)
        # The box centre lies straight ahead of the rear axle.
        ahead = (box[:2] - c[:2]) / 0.45
        assert ahead == pytest.approx([math.cos(psi), math.sin(psi)])


def test_box_from_robot_inverts_contact_pose():
    rng = np.random.default_rng(0)
    boxes = np.column_stack([rng.uniform(0, 4, (50, 2)), rng.uniform(-3, 3, 50)])
    sides = rng.integers(0, 4, 50)
    robots = contact_pose(boxes, sides, 0.45)
    back = box_from_robot(robots, sides, 0.45)
    assert np.allclose(back[:, :2], boxes[:, :2])
    assert np.allclose(angle_diff(back[:, 2], boxes[:, 2]), 0.0, atol=1e-12)


def test_arrival_headings_leave_box_at_target_modulo_symmetry():
    for sym in (math.pi / 2, math.pi):
        for k in range(4):
            heads = arrival_headings(0.7, k, sym)
            assert heads.shape == (round(2 * math.pi / sym),)
            box_yaw = heads - k * math.pi / 2
            assert np.allclose(angle_diff_mod(box_yaw, 0.7, sym), 0.0, atol=1e-12)
            assert len(np.unique(np.round(np.mod(heads, 2 * math.pi), 9))) == len(heads)


def test_robot_behind_broadcasts():
    out = robot_behind(np.zeros((3, 3)), np.array([0.0, math.pi / 2, math.pi]), 1.0)
    assert np.allclose(out, [[-1, 0, 0], [0, -1, math.pi / 2], [1, 0, math.pi]], atol=1e-12)
    assert push_heading(3.0, 2) == pytest.approx(3.0 + math.pi - 2 * math.pi)
