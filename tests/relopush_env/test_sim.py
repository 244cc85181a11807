import dataclasses
import math

import numpy as np
import pytest

from relopush_env.errors import ConfigError
from relopush_env.geometry import Pose, angle_diff, angle_diff_mod, outside_depth
from relopush_env.robot import load_robot_spec, simple_car_step
from relopush_env.scenario import Box, Goal, RobotStart, Scenario, Workspace
from relopush_env.sim import PushWorld, SimConfig, SimState, load_sim_config, mean_distance_from_centre

SPEC = load_robot_spec("mushr")
CONTROL_DT = 0.1


def scenario_with(robot, boxes, ws=(0.0, 0.0, 10.0, 10.0)):
    """A scenario of boxes ``[(x, y, yaw[, size])]``; goals are irrelevant to the physics."""
    objs, goals = [], []
    for i, b in enumerate(boxes):
        size = b[3] if len(b) > 3 else (0.15, 0.15)
        objs.append(Box(f"b{i}", Pose(*b[:3]), size))
        goals.append(Goal(f"b{i}", Pose(ws[0] + 0.2 + 0.3 * i, ws[1] + 0.2, 0.0)))
    return Scenario("t", Workspace(*ws), RobotStart(Pose(*robot)), tuple(objs), tuple(goals))


def box_on_bumper(robot, size=(0.15, 0.15), gap=0.0):
    x, y, yaw = robot
    d = SPEC.contact_offset(0.5 * size[0]) + gap
    return (x + d * math.cos(yaw), y + d * math.sin(yaw), yaw, size)


def far_box():
    return (9.5, 9.5, 0.0)


# ------------------------------------------------------------------------------------------------ configuration


def test_shipped_sim_config_equals_the_dataclass_defaults():
    assert load_sim_config() == SimConfig()


@pytest.mark.parametrize(
    ("key", "value"),
    [("physics_hz", 50.0), ("bumper_friction", -0.1), ("box_mass", 0.0), ("iterations", 0), ("collision_bias", 1.5)],
)
def test_bad_sim_values_name_the_key(key, value):
    with pytest.raises(ConfigError, match=key):
        SimConfig(**{key: value})


def test_unknown_sim_key_is_rejected():
    with pytest.raises(ConfigError, match="frction"):
        load_sim_config(floor_frction=0.3)


def test_penetration_bound_must_exceed_the_impact_depth():
    # At 100 Hz a box hit at 0.35 m/s overlaps 3.5 mm in one substep: a 3 mm jam bound would fire on every push.
    with pytest.raises(ConfigError, match="max_penetration"):
        PushWorld(scenario_with((1, 1, 0), [far_box()]), SimConfig(physics_hz=100.0))


# ------------------------------------------------------------------------------------------------ floor model


@pytest.mark.parametrize(("a", "b"), [(0.15, 0.15), (0.3, 0.1), (1.0, 2.0)])
def test_mean_distance_matches_numerical_integration(a, b):
    n = 801
    x = (np.arange(n) + 0.5) / n * a - 0.5 * a
    y = (np.arange(n) + 0.5) / n * b - 0.5 * b
    numeric = np.hypot(x[:, None], y[None, :]).mean()
    assert mean_distance_from_centre(a, b) == pytest.approx(numeric, rel=1e-5)


def test_square_torque_arm_is_0_383_s():
    assert mean_distance_from_centre(0.15, 0.15) / 0.15 == pytest.approx(0.38260, abs=1e-5)


def restored(scenario, box_velocity, config=None):
    n = len(scenario.objects)
    vel = np.zeros((n, 3))
    vel[0] = box_velocity
    state = SimState(0.0, np.asarray(scenario.robot.pose), np.zeros(2), scenario.box_poses(), vel)
    return PushWorld.from_state(scenario, state, config)


@pytest.mark.parametrize(("v", "heading"), [(0.3, 0.0), (0.5, 2.0), (0.2, -1.0)])
def test_sliding_box_stops_after_the_coulomb_distance(v, heading):
    sc = scenario_with((1.0, 1.0, 0.0), [(5.0, 5.0, 0.4)])
    cfg = SimConfig()
    world = restored(sc, (v * math.cos(heading), v * math.sin(heading), 0.0), cfg)
    world.drive(0.0, 0.0, 1.0)
    end = world.box_poses()[0]
    moved = end[:2] - np.array([5.0, 5.0])
    # Pymunk moves a body with its velocity before the substep's friction impulse, which adds v dt / 2.
    expected = v**2 / (2 * cfg.floor_friction * cfg.gravity) + 0.5 * v * cfg.dt
    assert np.hypot(*moved) == pytest.approx(expected, rel=0.01)
    assert math.atan2(moved[1], moved[0]) == pytest.approx(heading, abs=1e-6)
    assert end[2] == pytest.approx(0.4, abs=1e-9)
    assert np.abs(world.box_velocities()).max() < 1e-9


def test_spinning_box_stops_after_the_floor_torque_angle():
    sc = scenario_with((1.0, 1.0, 0.0), [(5.0, 5.0, 0.0)])
    cfg = SimConfig()
    w0 = 3.0
    world = restored(sc, (0.0, 0.0, w0), cfg)
    world.drive(0.0, 0.0, 1.0)
    s = 0.15
    inertia = cfg.box_mass * (s * s + s * s) / 12.0
    tau = cfg.floor_friction * cfg.box_mass * cfg.gravity * mean_distance_from_centre(s, s)
    assert world.box_poses()[0, 2] == pytest.approx(w0**2 * inertia / (2 * tau) + 0.5 * w0 * cfg.dt, rel=0.01)
    assert np.allclose(world.box_poses()[0, :2], [5.0, 5.0], atol=1e-9)


# ------------------------------------------------------------------------------------------------ driving


def test_rear_axle_follows_the_simple_car_arc():
    start = (2.0, 3.0, 0.7)
    world = PushWorld(scenario_with(start, [far_box()]))
    commands = [(0.35, 0.28, 1.0), (0.2, -0.1, 0.5), (-0.3, 0.2, 0.8), (0.0, 0.2, 0.3), (0.3, 0.0, 1.2)]
    expected = np.array(start)
    for speed, steer, duration in commands:
        report = world.drive(speed, steer, duration)
        assert report.stop is None
        expected = simple_car_step(expected, speed, steer, SPEC.wheelbase, duration)
        assert np.allclose(world.robot_pose, expected, atol=1e-9)
        assert report.distance == pytest.approx(speed * duration, abs=1e-12)
        assert world.robot_twist == pytest.approx((speed, speed * math.tan(steer) / SPEC.wheelbase))
    assert world.time == pytest.approx(sum(c[2] for c in commands))


def test_commands_are_clipped_to_the_robot_limits():
    world = PushWorld(scenario_with((2.0, 3.0, 0.0), [far_box()]))
    report = world.drive(5.0, 1.0, CONTROL_DT)
    assert (report.speed, report.steer) == (SPEC.speed_forward, SPEC.steer_limit_free)
    report = world.drive(-5.0, -1.0, CONTROL_DT)
    assert (report.speed, report.steer) == (-SPEC.speed_reverse, -SPEC.steer_limit_free)


def test_duration_must_be_whole_substeps():
    world = PushWorld(scenario_with((2.0, 3.0, 0.0), [far_box()]))
    with pytest.raises(ConfigError, match="substeps"):
        world.drive(0.1, 0.0, 0.0123)


def test_robot_stops_at_the_wall_and_reports_it():
    ws = (0.0, 0.0, 3.0, 3.0)
    world = PushWorld(scenario_with((1.0, 1.5, 0.0), [(2.5, 0.4, 0.0)], ws))
    stops = []
    for _ in range(60):
        report = world.drive(0.35, 0.0, CONTROL_DT)
        stops.append(report.stop)
        depth = float(outside_depth(SPEC.footprint.corners(world.robot_pose), ws[:2] + ws[2:]))
        assert depth <= 0.0
    assert "robot_wall" in stops
    assert report.contacts.robot_wall
    # It stopped within one substep of the wall: the bumper is at x = 3 - at most 0.35 / 200 m.
    assert world.robot_pose[0] + SPEC.front_overhang == pytest.approx(3.0, abs=0.35 / 200 + 1e-9)
    # Reversing away is allowed.
    assert world.drive(-0.3, 0.0, CONTROL_DT).stop is None


# ------------------------------------------------------------------------------------------------ pushing


def push_errors(world, segments, speed):
    """Worst deviation of the box from rigid attachment over a sequence of (radius or 0, signed angle/length)."""
    size = world.scenario.objects[0].size
    d = SPEC.contact_offset(0.5 * size[0])
    yaw_offset = world.scenario.objects[0].pose.yaw - world.scenario.robot.pose.yaw
    worst_xy = worst_yaw = 0.0
    bumper = set()
    for radius, amount in segments:
        steer = 0.0 if radius == 0 else math.copysign(math.atan(SPEC.wheelbase / radius), amount)
        length = abs(amount) if radius == 0 else radius * abs(amount)
        whole = int(length / speed / CONTROL_DT)
        rest = round((length / speed - whole * CONTROL_DT) * world.config.physics_hz) / world.config.physics_hz
        for duration in [CONTROL_DT] * whole + [rest]:
            report = world.drive(speed, steer, duration)
            assert report.stop is None
            bumper.update(report.contacts.bumper_box)
            assert not report.contacts.body_box
            p = world.robot_pose
            b = world.box_poses()[0]
            rigid = p[:2] + d * np.array([math.cos(p[2]), math.sin(p[2])])
            worst_xy = max(worst_xy, float(np.hypot(*(b[:2] - rigid))))
            worst_yaw = max(worst_yaw, float(angle_diff_mod(b[2], p[2] + yaw_offset, 0.5 * math.pi)))
    return worst_xy, worst_yaw, bumper


@pytest.mark.parametrize("turn", [0.5 * math.pi, -0.5 * math.pi])
def test_quarter_circle_at_r_push_keeps_the_box_on_the_bumper(turn):
    robot = (5.0, 5.0, 0.3)
    world = PushWorld(scenario_with(robot, [box_on_bumper(robot)]))
    xy, yaw, bumper = push_errors(world, [(SPEC.r_push, turn)], SPEC.speed_push)
    assert xy < 0.01
    assert yaw < 0.02
    assert bumper == {0}
    assert abs(world.robot_pose[2] - (0.3 + turn)) < 1e-3


def test_straight_push_moves_the_box_along_the_push_direction():
    robot = (2.0, 3.0, 0.6)
    world = PushWorld(scenario_with(robot, [box_on_bumper(robot)]))
    start = world.box_poses()[0]
    xy, yaw, _ = push_errors(world, [(0, 1.5)], SPEC.speed_push)
    assert xy < 0.01
    assert yaw < 0.02
    end = world.box_poses()[0]
    u = np.array([math.cos(0.6), math.sin(0.6)])
    moved = end[:2] - start[:2]
    assert moved @ u == pytest.approx(1.5, abs=0.003)
    assert abs(moved @ np.array([-u[1], u[0]])) < 0.002
    assert abs(end[2] - start[2]) < 0.005


@pytest.mark.parametrize(("bumper_friction", "stays"), [(0.27, False), (0.37, True)])
def test_bumper_friction_threshold_is_d_over_r(bumper_friction, stays):
    # The box holds on an arc of radius R when the bumper friction exceeds d / R (module docstring):
    # d / r_push = 0.45 / 1.43 = 0.315.
    assert 0.27 < SPEC.contact_offset(0.075) / SPEC.r_push < 0.37
    robot = (5.0, 5.0, 0.0)
    world = PushWorld(scenario_with(robot, [box_on_bumper(robot)]), SimConfig(bumper_friction=bumper_friction))
    xy, _, _ = push_errors(world, [(SPEC.r_push, 0.5 * math.pi)], SPEC.speed_push)
    assert (xy < 0.01) is stays


def test_decoupled_floor_friction_spins_the_box_off_at_r_push():
    # Why the default couples force and torque (module docstring): constant limits resist the slow turn of the box
    # with the full torque, and the box slides off the bumper.
    robot = (5.0, 5.0, 0.0)
    world = PushWorld(scenario_with(robot, [box_on_bumper(robot)]), SimConfig(floor_model="decoupled"))
    xy, _, _ = push_errors(world, [(SPEC.r_push, 0.5 * math.pi)], SPEC.speed_push)
    assert xy > 0.05


def test_side_contact_is_a_body_contact_and_box_pairs_are_reported():
    robot = (3.0, 3.0, 0.0)
    # A box just left of the car's middle, and a second box right in front of the first one's path.
    side = (3.0 + 0.1275, 3.0 + 0.5 * SPEC.width + 0.075 + 0.002, 0.0)
    world = PushWorld(scenario_with(robot, [side, box_on_bumper(robot), (3.0 + 0.45 + 0.16, 3.0, 0.0)]))
    contacts = [world.drive(0.2, 0.28, CONTROL_DT).contacts for _ in range(5)]
    assert any(0 in c.body_box for c in contacts)
    assert any(1 in c.bumper_box for c in contacts)
    assert any((1, 2) in c.box_box for c in contacts)
    assert all(0 not in c.bumper_box for c in contacts)


@pytest.mark.parametrize(("yaw", "steer"), [(0.0, 0.0), (0.3, 0.2), (0.8, -0.28)])
def test_box_driven_into_a_wall_stays_inside_and_the_jam_is_reported(yaw, steer):
    ws = (0.0, 0.0, 2.0, 3.0)
    robot = (1.0, 1.5, yaw)
    world = PushWorld(scenario_with(robot, [box_on_bumper(robot)], ws))
    cfg = world.config
    bounds = ws[:2] + ws[2:]
    box = world.scenario.objects[0]
    stops = []
    for _ in range(60):  # 6 s at full speed, far more than the distance to the wall
        report = world.drive(SPEC.speed_forward, steer, CONTROL_DT)
        stops.append(report.stop)
        assert float(outside_depth(box.corners(world.box_poses()[0]), bounds)) < 0.005
    assert "jam" in stops
    assert 0 in report.contacts.box_wall
    world.drive(0.0, 0.0, 0.5)
    assert float(outside_depth(box.corners(world.box_poses()[0]), bounds)) <= cfg.collision_slop + 1e-4


# ------------------------------------------------------------------------------------------------ state


def test_snapshot_converts_to_a_scenario_and_restores():
    robot = (2.0, 3.0, 0.0)
    sc = scenario_with(robot, [box_on_bumper(robot), (4.0, 4.0, 0.3)])
    world = PushWorld(sc)
    for _ in range(10):
        world.drive(0.3, 0.1, CONTROL_DT)
    world.drive(0.0, 0.0, 0.005)  # the pushed box now slides on its own
    snap = world.snapshot()
    assert not snap.box_poses.flags.writeable
    assert snap.time == pytest.approx(1.005)
    assert np.abs(snap.box_velocities[0, :2]).max() > 0.01
    as_scenario = world.to_scenario()
    assert np.allclose(as_scenario.box_poses(), snap.box_poses)
    assert np.allclose(as_scenario.robot.pose, snap.robot_pose)
    copy = PushWorld.from_state(sc, snap)
    again = copy.snapshot()
    for field in dataclasses.fields(SimState):
        assert np.array_equal(getattr(again, field.name), getattr(snap, field.name)), field.name
    # The continuation matches closely (not bit for bit: solver caches start cold).
    world.drive(0.0, 0.0, 0.3)
    copy.drive(0.0, 0.0, 0.3)
    assert np.allclose(copy.box_poses(), world.box_poses(), atol=1e-4)


def test_restore_rejects_a_snapshot_of_another_scenario():
    one = PushWorld(scenario_with((2.0, 3.0, 0.0), [far_box()])).snapshot()
    two = scenario_with((2.0, 3.0, 0.0), [far_box(), (5.0, 5.0, 0.0)])
    with pytest.raises(ConfigError, match="boxes"):
        PushWorld.from_state(two, one)


def test_same_commands_give_the_same_trajectory_bit_for_bit():
    robot = (2.0, 3.0, 0.2)
    sc = scenario_with(robot, [box_on_bumper(robot), (3.2, 3.3, 0.5), (2.5, 3.6, 0.1)])
    rng = np.random.default_rng(3)
    commands = rng.uniform([-0.3, -0.28], [0.35, 0.28], size=(40, 2))
    runs = []
    for _ in range(2):
        world = PushWorld(sc)
        trace = []
        for v, s in commands:
            world.drive(v, s, CONTROL_DT)
            trace.append(np.concatenate([world.robot_pose, world.box_poses().ravel(), world.box_velocities().ravel()]))
        runs.append(np.array(trace))
    assert np.array_equal(runs[0], runs[1])


# ------------------------------------------------------------------------------------------------ bad input, copies


@pytest.mark.parametrize(
    ("speed", "steer", "duration", "name"),
    [
        (math.nan, 0.0, 0.1, "speed"),
        (0.2, math.inf, 0.1, "steer"),
        (0.2, 0.0, math.nan, "duration"),
        ("x", 0, 0.1, "speed"),
    ],
)
def test_drive_refuses_non_finite_values_and_leaves_the_world_unchanged(speed, steer, duration, name):
    robot = (2.0, 3.0, 0.2)
    world = PushWorld(scenario_with(robot, [box_on_bumper(robot)]))
    world.drive(0.2, 0.1, CONTROL_DT)
    before = world.snapshot()
    with pytest.raises(ConfigError, match=f"drive {name} must be a finite number"):
        world.drive(speed, steer, duration)
    after = world.snapshot()
    for field in dataclasses.fields(SimState):
        assert np.array_equal(getattr(after, field.name), getattr(before, field.name)), field.name


def test_world_pickles_and_copies_through_its_snapshot():
    import copy
    import pickle

    robot = (2.0, 3.0, 0.0)
    sc = scenario_with(robot, [box_on_bumper(robot), (4.0, 4.0, 0.3)])
    world = PushWorld(sc)
    for _ in range(5):
        world.drive(0.3, 0.1, CONTROL_DT)
    for twin in (pickle.loads(pickle.dumps(world)), copy.deepcopy(world)):
        snap, again = world.snapshot(), twin.snapshot()
        for field in dataclasses.fields(SimState):
            assert np.array_equal(getattr(again, field.name), getattr(snap, field.name)), field.name
        twin.drive(0.3, 0.0, 0.3)
    world.drive(0.3, 0.0, 0.3)
    assert np.allclose(twin.box_poses(), world.box_poses(), atol=1e-3)


# ------------------------------------------------------------------------------------------------ dormant boxes


def always_awake(monkeypatch):
    """The oracle: every box keeps its joints in the solver (the simulation before dormant boxes)."""
    monkeypatch.setattr(PushWorld, "_plan_dormancy", lambda self, pose, travel: None)


def crowded_scenario(seed):
    rng = np.random.default_rng(seed)
    robot = (0.8, 1.0, 0.0)
    boxes = [box_on_bumper(robot)]
    while len(boxes) < 9:
        b = (float(rng.uniform(0.4, 2.6)), float(rng.uniform(0.4, 2.6)), float(rng.uniform(-3, 3)))
        if all(math.hypot(b[0] - o[0], b[1] - o[1]) > 0.24 for o in boxes) and math.hypot(b[0] - 0.8, b[1] - 1.0) > 0.6:
            boxes.append(b)
    return scenario_with(robot, boxes, (0.0, 0.0, 3.0, 3.0))


def trace(world, commands):
    out = []
    for v, s in commands:
        report = world.drive(v, s, CONTROL_DT)
        state = world.snapshot()
        out.append((state.robot_pose.tobytes(), state.box_poses.tobytes(), state.box_velocities.tobytes(),
                    report.contacts, report.stop))  # fmt: skip
    return out


def seek_boxes(world, blocks, seed):
    """Drive at one box after another (a closed loop that pushes boxes into boxes and walls); the commands."""
    rng = np.random.default_rng(seed)
    commands = []
    for block in range(blocks):
        target = int(rng.integers(world.n_boxes))
        for _ in range(8):
            p = world.robot_pose
            b = world.box_poses()[target]
            bearing = float(angle_diff(math.atan2(b[1] - p[1], b[0] - p[0]), p[2]))
            back = block % 4 == 3
            command = (-0.3 if back else 0.35, float(np.clip(2.0 * bearing, -0.28, 0.28)) * (-1 if back else 1))
            commands.append(command)
            world.drive(*command, CONTROL_DT)
    return commands


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dormant_boxes_change_no_bit_of_the_simulation(seed, monkeypatch):
    sc = crowded_scenario(seed)
    world = PushWorld(sc)
    fewest = []
    original = PushWorld.drive

    def counting(self, *args):
        report = original(self, *args)
        fewest.append(len(self.space.constraints))
        return report

    monkeypatch.setattr(PushWorld, "drive", counting)
    commands = seek_boxes(world, 30, seed)
    monkeypatch.setattr(PushWorld, "drive", original)
    touched = len(sc.objects) - len(world._untouched)
    fast = trace(PushWorld(sc), commands)
    always_awake(monkeypatch)
    slow = trace(PushWorld(sc), commands)
    assert min(fewest) <= 2 * len(sc.objects) - 8  # joints of several boxes were out of the solver ...
    assert touched >= 3  # ... and the car pushed boxes around
    assert any(r[3].box_box for r in fast)
    assert fast == slow


def test_a_dormant_box_is_woken_before_the_car_reaches_it():
    robot = (1.0, 1.5, 0.0)
    ahead = box_on_bumper(robot, gap=0.6)
    world = PushWorld(scenario_with(robot, [ahead, far_box()]))
    world.drive(0.0, 0.0, CONTROL_DT)
    assert world._dormant == {0, 1}
    reports = [world.drive(0.35, 0.0, CONTROL_DT) for _ in range(25)]
    assert any(0 in r.contacts.bumper_box for r in reports)
    assert 0 not in world._dormant
    assert 1 in world._dormant
    assert world.box_poses()[0, 0] > ahead[0] + 0.1
