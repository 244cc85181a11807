import math

import numpy as np
import pytest

from relopush_env.envs.goals import SLOT, encode_goals, failure_flags, goal_errors, slots_at_goal
from relopush_env.geometry import angle_diff_mod

SQUARE = 0.5 * math.pi
RECT = math.pi


def test_encoding_is_invariant_under_the_box_symmetry():
    poses = np.array([[1.0, 2.0, 0.3]])
    square = encode_goals(poses, SQUARE, 1)
    for k in range(1, 4):
        turned = encode_goals(poses + np.array([0.0, 0.0, k * SQUARE]), SQUARE, 1)
        assert np.allclose(turned, square, atol=1e-12)
    rect = encode_goals(poses, RECT, 1)
    assert np.allclose(encode_goals(poses + np.array([0.0, 0.0, math.pi]), RECT, 1), rect, atol=1e-12)
    assert not np.allclose(encode_goals(poses + np.array([0.0, 0.0, SQUARE]), RECT, 1), rect, atol=1e-3)
    assert square[4] == 4.0
    assert rect[4] == 2.0


def test_padding_is_zero_and_too_many_boxes_raise():
    enc = encode_goals(np.array([[1.0, 2.0, 0.3], [3.0, 1.0, -1.0]]), [SQUARE, RECT], 4)
    assert enc.shape == (4 * SLOT,)
    assert not enc[2 * SLOT :].any()
    with pytest.raises(ValueError, match="max_boxes"):
        encode_goals(np.zeros((3, 3)), SQUARE, 2)


def test_goal_errors_match_the_pose_differences():
    rng = np.random.default_rng(0)
    a = rng.uniform([-2, -2, -4], [2, 2, 4], size=(50, 3))
    b = rng.uniform([-2, -2, -4], [2, 2, 4], size=(50, 3))
    sym = np.where(rng.random(50) < 0.5, SQUARE, RECT)
    ea = np.stack([encode_goals(p, s, 1) for p, s in zip(a, sym, strict=True)])
    eb = np.stack([encode_goals(p, s, 1) for p, s in zip(b, sym, strict=True)])
    dxy, dyaw, real = goal_errors(ea, eb)
    assert dxy.shape == (50, 1)
    assert np.allclose(dxy[:, 0], np.hypot(*(a[:, :2] - b[:, :2]).T))
    assert np.allclose(dyaw[:, 0], angle_diff_mod(a[:, 2], b[:, 2], sym), atol=1e-9)
    assert (real == 1.0).all()


def test_slots_at_goal_respects_both_tolerances_and_padding():
    goal = encode_goals(np.array([[1.0, 1.0, 0.0]]), SQUARE, 2)
    near = encode_goals(np.array([[1.02, 1.0, 0.05 + SQUARE]]), SQUARE, 2)
    far_yaw = encode_goals(np.array([[1.0, 1.0, 0.2]]), SQUARE, 2)
    assert slots_at_goal(near, goal, 0.03, 0.1).tolist() == [1.0, 1.0]
    assert slots_at_goal(far_yaw, goal, 0.03, 0.1).tolist() == [0.0, 1.0]
    assert slots_at_goal(far_yaw, goal, 0.03, None).tolist() == [1.0, 1.0]
    assert slots_at_goal(near, goal, 0.01, None).tolist() == [0.0, 1.0]


def test_failure_flags_accept_every_info_form():
    assert failure_flags({}, (3,)).tolist() == [0.0, 0.0, 0.0]
    assert failure_flags({"failure": True}, ()).item() == 1.0
    assert failure_flags({"failure": np.array([True, False])}, (2,)).tolist() == [1.0, 0.0]
    batch = np.array([{"failure": False}, {"failure": True}, {}], dtype=object)
    assert failure_flags(batch, (3,)).tolist() == [0.0, 1.0, 0.0]
    assert failure_flags([{"failure": True}], (1,)).tolist() == [1.0]


def test_required_failure_flags_refuse_infos_without_them():
    from relopush_env.errors import EnvArgumentError

    assert failure_flags({"failure": np.array([True, False])}, (2,), required=True).tolist() == [1.0, 0.0]
    for info in ({}, [{"failure": True}, {}], np.array([{}], dtype=object), None):
        with pytest.raises(EnvArgumentError, match=r"info\['failure'\]"):
            failure_flags(info, (2,) if isinstance(info, list) else (1,), required=True)
    with pytest.raises(EnvArgumentError, match="3 infos for rewards of shape"):
        failure_flags([{"failure": True}] * 3, (2,))
