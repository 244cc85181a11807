import math

import numpy as np
import pytest

from agents.control.tracking import PathTracker, Segment, TrackerConfig, push_segment, split_at_cusps
from relopush_env.errors import ConfigError
from relopush_env.geometry import wrap_angle
from relopush_env.robot import load_robot_spec, simple_car_step

SPEC = load_robot_spec("mushr")
DT = 0.1


def drive(segment, start, speed, steer_limit, config=None):
    """Track a segment with the exact simple-car kinematics the sim uses; return the final pose and the commands."""
    tracker = PathTracker(segment, config or TrackerConfig(), SPEC.wheelbase, speed, steer_limit, DT)
    pose = np.asarray(start, dtype=float)
    commands = []
    for _ in range(tracker.max_steps):
        cmd = tracker.command(pose)
        commands.append(cmd)
        if cmd.done:
            return pose, commands
        pose = simple_car_step(pose, cmd.speed, cmd.steer, SPEC.wheelbase, DT)
    raise AssertionError("the tracker did not finish the segment")


def pose_error(pose, target):
    return float(np.hypot(*(pose[:2] - target[:2]))), abs(float(wrap_angle(pose[2] - target[2])))


def arc(radius, angle, start=(0.0, 0.0, 0.0), step=0.04):
    """Samples of a left arc (negative angle: right) of a radius from a start pose, exact closed form."""
    n = math.ceil(radius * abs(angle) / step) + 1
    t = np.linspace(0.0, angle, n + 1)
    x0, y0, h0 = start
    sign = 1.0 if angle >= 0 else -1.0
    # Centre to the left (right) of the start heading.
    cx, cy = x0 - sign * radius * math.sin(h0), y0 + sign * radius * math.cos(h0)
    heading = h0 + t
    return np.c_[cx + sign * radius * np.sin(heading), cy - sign * radius * np.cos(heading), heading]


def straight(length, start=(0.0, 0.0, 0.0), step=0.05):
    s = np.linspace(0.0, length, math.ceil(length / step) + 1)
    x0, y0, h = start
    return np.c_[x0 + s * math.cos(h), y0 + s * math.sin(h), np.full_like(s, h)]


def test_segment_length_and_poses_match_the_closed_form_of_an_arc():
    seg = Segment.from_poses(arc(SPEC.r_push, 1.2), 1)
    assert seg.length == pytest.approx(SPEC.r_push * 1.2, rel=1e-12)
    # Half way along the arc, interpolation between samples stays within the sagitta of one sample gap.
    mid = seg.pose_at(0.5 * seg.length)
    exact = arc(SPEC.r_push, 0.6)[-1]
    assert np.hypot(*(mid[:2] - exact[:2])) < 0.04**2 / (8 * SPEC.r_push) + 1e-9
    assert mid[2] == pytest.approx(0.6, abs=1e-9)
    assert seg.heading_change(0.0, seg.length) == pytest.approx(1.2, abs=1e-12)
    assert seg.heading_change(seg.length, 0.0) == pytest.approx(-1.2, abs=1e-12)


def test_projection_extends_beyond_the_ends():
    seg = Segment.from_poses(straight(1.0), 1)
    assert seg.project([-0.2, 0.1])[0] == pytest.approx(-0.2)
    s, _ = seg.project([1.3, -0.1], start=15)
    assert s == pytest.approx(1.3)


def test_straight_line_from_rest_stops_on_the_end_pose_without_overshoot():
    seg = Segment.from_poses(straight(2.0), 1)
    pose, commands = drive(seg, seg.poses[0], SPEC.speed_forward, SPEC.steer_limit_free)
    assert pose_error(pose, seg.end)[0] < 1e-3
    assert all(c.remaining > -1e-9 for c in commands)
    speeds = np.array([c.speed for c in commands[:-1]])
    assert speeds.max() == pytest.approx(SPEC.speed_forward)
    cfg = TrackerConfig()
    # Ramp up and down by at most accel * dt and decel * dt per command (the last one may only be smaller).
    assert np.all(np.diff(speeds[:-1]) <= cfg.accel * DT + 1e-9)
    assert np.all(np.diff(speeds[:-1]) >= -cfg.decel * DT - 1e-9)


def test_straight_line_from_an_offset_converges():
    seg = Segment.from_poses(straight(3.0), 1)
    _pose, commands = drive(seg, [0.0, 0.03, 0.1], SPEC.speed_forward, SPEC.steer_limit_free)
    e0, th0 = commands[0].lateral_error, commands[0].heading_error
    e1, th1 = commands[-1].lateral_error, commands[-1].heading_error
    cfg = TrackerConfig()
    lyapunov = [cfg.k_lateral * c.lateral_error**2 + c.heading_error**2 for c in commands]
    # The Lyapunov function of the continuous law decreases (to discretisation noise) and ends small.
    assert np.all(np.diff(lyapunov) < 1e-6)
    assert lyapunov[-1] < 0.02 * lyapunov[0]
    assert abs(e1) < 0.2 * abs(e0)
    assert abs(th1) < 0.1 * abs(th0)


@pytest.mark.parametrize("angle", [math.pi / 2, -math.pi / 2])
def test_arc_at_the_pushing_radius_within_the_pushing_steering_limit(angle):
    seg = push_segment(arc(SPEC.r_push, angle))
    assert seg is not None
    assert seg.gear == 1
    pose, commands = drive(seg, seg.poses[0], SPEC.speed_push, SPEC.steer_limit_push)
    xy, yaw = pose_error(pose, seg.end)
    assert xy < 1e-3
    assert yaw < 1e-3
    assert max(abs(c.steer) for c in commands) <= SPEC.steer_limit_push
    assert max(abs(c.speed) for c in commands) <= SPEC.speed_push
    assert max(abs(c.lateral_error) for c in commands) < 1e-3


def test_split_at_cusps_follows_the_plan_gear_convention():
    # Row i carries the gear reaching it from row i - 1; the cusp row (2) still carries the old gear.
    rows = np.array([[0.0, 0, 0, 1], [0.05, 0, 0, 1], [0.10, 0, 0, 1], [0.05, 0, 0, -1], [0.0, 0, 0, -1]])
    segs = split_at_cusps(rows)
    assert [s.gear for s in segs] == [1, -1]
    assert np.array_equal(segs[0].poses[-1], segs[1].poses[0])
    assert [len(s.poses) for s in segs] == [3, 3]
    assert split_at_cusps(rows[:1]) == ()


def test_reverse_segment_after_a_cusp_ends_on_the_final_pose():
    # Forward 0.6 m, cusp, then 1.2 m in reverse on an arc of radius about r_free generated by the kinematics.
    fwd = straight(0.6)
    rev = [fwd[-1]]
    for _ in range(30):
        rev.append(simple_car_step(rev[-1], -0.04, -0.25, SPEC.wheelbase, 1.0))
    path = np.vstack([np.c_[fwd, np.ones(len(fwd))], np.c_[np.array(rev[1:]), -np.ones(len(rev) - 1)]])
    segs = split_at_cusps(path)
    assert [s.gear for s in segs] == [1, -1]
    assert segs[1].length == pytest.approx(1.2, rel=1e-9)
    pose = np.asarray(path[0, :3])
    for seg in segs:
        speed = SPEC.speed_forward if seg.gear > 0 else SPEC.speed_reverse
        pose, commands = drive(seg, pose, speed, SPEC.steer_limit_free)
        assert all(np.sign(c.speed) in (0.0, seg.gear) for c in commands)
        assert max(abs(c.lateral_error) for c in commands) < 1e-3
    xy, yaw = pose_error(pose, path[-1])
    assert xy < 1e-3
    assert yaw < 1e-3


def test_tail_and_reversed():
    seg = Segment.from_poses(straight(1.0), 1)
    tail = seg.tail(0.8, 0.3)
    assert tail is not None
    assert tail.length == pytest.approx(0.3)
    assert tail.poses[0, 0] == pytest.approx(0.5)
    assert tail.poses[-1, 0] == pytest.approx(0.8)
    back = tail.reversed()
    assert back.gear == -1
    assert back.poses[-1, 0] == pytest.approx(0.5)
    assert seg.tail(0.0005, 0.3) is None


def test_config_rejects_bad_gains():
    with pytest.raises(ConfigError, match=r"^expert tracking: k_heading must be a number > 0, got 0.0$"):
        TrackerConfig(k_heading=0.0)
    with pytest.raises(ConfigError, match=r"^expert tracking: max_steps_factor must be a number >= 1, got 0.5$"):
        TrackerConfig(max_steps_factor=0.5)
    TrackerConfig(max_steps_factor=1.0)
