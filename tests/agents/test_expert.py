from dataclasses import replace

import numpy as np
import pytest
from helpers import DATA, assert_valid, data_scenario

from agents.expert import ExpertConfig, execute_plan, load_expert_config
from planner.baselines import plan as run_planner
from planner.plans import Plan, PushStep, TransitStep, failed_plan, load_plan, path_metrics
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.geometry import Pose
from relopush_env.scenario import GOAL_TOL_XY, GOAL_TOL_YAW, Goal


@pytest.fixture(scope="module")
def straight():
    sc = data_scenario("straight_push")
    plan = run_planner(sc, "boss")
    assert_valid(sc, plan)
    return sc, plan


@pytest.fixture(scope="module")
def prerelocation():
    # A kept plan (not planned at test time), so the drift tests below see the same pushes whatever the
    # planner's current version would plan.
    sc = data_scenario("prerelocation")
    plan = load_plan(DATA / "prerelocation_plan.json")
    assert_valid(sc, plan)
    assert plan.metrics.n_prerelocations == 1
    return sc, plan


def with_steps(plan, steps):
    return Plan(plan.scenario, plan.planner, True, None, plan.planning_time_s, path_metrics(steps), tuple(steps))


def test_shipped_config_is_the_defaults():
    assert load_expert_config() == ExpertConfig()
    with pytest.raises(ConfigError, match="unknown key 'gain'"):
        load_expert_config(gain=1.0)
    with pytest.raises(ConfigError, match=r"^expert: max_replans must be an integer >= 0, got -1$"):
        ExpertConfig(max_replans=-1)
    with pytest.raises(ConfigError, match=r"^expert: max_replans must be an integer >= 0, got 1.5$"):
        ExpertConfig(max_replans=1.5)
    with pytest.raises(ConfigError, match=r"^expert: settle_s must be a number >= 0, got -0.5$"):
        ExpertConfig(settle_s=-0.5)
    ExpertConfig(settle_s=0.0)
    with pytest.raises(ConfigError, match=r"^expert: drift_tol_xy must be a number > 0, got 0.0$"):
        ExpertConfig(drift_tol_xy=0.0)
    with pytest.raises(ConfigError, match=r"^expert: rest_speed must be a number > 0, got nan$"):
        ExpertConfig(rest_speed=float("nan"))


def test_straight_push_reaches_the_goal(straight):
    sc, plan = straight
    report = execute_plan(sc, plan)
    assert report.success
    assert report.env_success
    assert report.reason == ""
    assert report.end == ""
    (box,) = report.boxes
    assert box.at_goal
    assert box.error_xy < 0.002
    assert box.error_yaw < 0.01
    assert box.n_pushes == 1
    assert box.contact_losses == 0
    assert box.max_slip < 0.001
    assert report.n_replans == 0
    assert report.n_nudges == 0
    assert [s.kind for s in report.steps] == ["transit", "push"]
    for s in report.steps:
        assert s.completed
        assert s.robot_error_xy < 0.002
        assert s.robot_error_yaw < 0.005
    # The push drives 1.5 m at 0.28 m/s, plus ramps: between 5.4 s and 7 s.
    push = report.steps[1]
    assert 1.5 / 0.28 < push.time_s < 7.0
    assert push.time_s == pytest.approx(box.push_time_s)
    # Every action is in a step, except the wait for the boxes to come to rest at the end.
    assert 0 <= report.n_actions - sum(s.n_actions for s in report.steps) <= 20
    assert report.sim_time_s == pytest.approx(0.1 * report.n_actions)


def test_prerelocation_plan_reaches_the_goal_and_is_deterministic(prerelocation):
    sc, plan = prerelocation
    first = execute_plan(sc, plan, seed=3)
    assert first.success
    assert first.n_replans == 0
    (box,) = first.boxes
    assert box.n_pushes == 2
    assert box.error_xy < GOAL_TOL_XY / 3
    assert box.error_yaw < GOAL_TOL_YAW / 3
    roles = [s.role for s in first.steps if s.kind == "push"]
    assert roles == ["prerelocation", "delivery"]
    second = execute_plan(sc, plan, seed=3)
    assert second == first


def test_drifting_box_is_replanned(prerelocation):
    # A slippery bumper (0.28, below the stable-pushing margin d / R = 0.31 at r_push): the box slides across the
    # bumper on the arcs; after the first push it is 2 cm from where the plan expects it and the expert replans.
    sc, plan = prerelocation
    slippery = {"sim": {"bumper_friction": 0.28}}
    report = execute_plan(sc, plan, env_kwargs=slippery)
    assert report.n_replans >= 1
    assert "mm / 0.0 deg from the plan" in report.replans[0].reason
    assert report.replans[0].after_step == 1
    assert report.steps[2].kind == "retreat"
    assert report.steps[3].plan == 1
    # Either the replans deliver the box or the expert stops at the bound, saying so.
    assert report.success or "no replan left after 3" in report.reason
    again = execute_plan(sc, plan, env_kwargs=slippery)
    assert again == report


def test_box_sliding_off_the_bumper_ends_the_push(prerelocation):
    # A very slippery bumper (0.1): the box slides 6 cm across the bumper within the first arc; the push stops.
    sc, plan = prerelocation
    slippery = {"sim": {"bumper_friction": 0.1}}
    report = execute_plan(sc, plan, load_expert_config(max_replans=1), env_kwargs=slippery)
    assert report.replans[0].reason == "b1 slid off the bumper"
    first_push = next(s for s in report.steps if s.kind == "push")
    assert not first_push.completed
    assert first_push.max_slip > ExpertConfig().slip_abort_xy
    assert not report.success
    assert "no replan left after 1" in report.reason
    assert report.end == "drift"
    # Open loop, the expert stops at the slip.
    open_loop = execute_plan(sc, plan, load_expert_config(replan=False), env_kwargs=slippery)
    assert not open_loop.success
    assert open_loop.n_replans == 0
    assert open_loop.reason == "in step 1 of plan 0: b1 slid off the bumper (replanning disabled)"


def test_push_that_stops_short_is_completed_by_a_replan(straight):
    # The plan claims its push ends at the goal but stops 0.1 m short: after the plan the box is off its goal,
    # the robot backs off and the planner finishes the job.
    sc, plan = straight
    transit, push = plan.steps
    assert isinstance(push, PushStep)
    short = PushStep(push.object, push.role, push.path[:-2], push.object_start, push.object_end)
    report = execute_plan(sc, with_steps(plan, [transit, short]))
    assert report.success
    assert report.n_replans == 1
    assert "b1 off its goal by 100 mm / 0.0 deg" in report.replans[0].reason
    assert report.replans[0].after_step == 1
    assert report.boxes[0].n_pushes == 2
    never = execute_plan(sc, with_steps(plan, [transit, short]), replace(ExpertConfig(), max_replans=0))
    assert not never.success
    assert "no replan left after 0" in never.reason


def test_driving_into_the_wall_is_an_environment_failure(straight):
    sc, plan = straight
    x, y, yaw = sc.robot.pose
    xs = np.linspace(x, x - 1.0, 21)
    wall = TransitStep(np.c_[xs, np.full_like(xs, y), np.full_like(xs, yaw), -np.ones_like(xs)])
    report = execute_plan(sc, with_steps(plan, [wall]))
    assert not report.success
    assert report.end == "robot_wall"
    assert "robot_wall" in report.reason
    assert not report.steps[0].completed


def test_failed_or_foreign_plans_are_refused(straight):
    sc, plan = straight
    with pytest.raises(RelopushError, match="planning failed: no way"):
        execute_plan(sc, failed_plan(sc, "boss", "no way", 0.0))
    push = plan.steps[1]
    assert isinstance(push, PushStep)
    alien = PushStep("zz", push.role, push.path, push.object_start, push.object_end)
    with pytest.raises(RelopushError, match="'zz'"):
        execute_plan(sc, with_steps(plan, [plan.steps[0], alien]))


def test_failed_replan_mid_plan_carries_on_with_the_old_plan(monkeypatch):
    # The first push stops 0.1 m short of b1's goal but claims the goal; the replan after it finds nothing, so the
    # robot comes back along its retreat, delivers b2 with the old plan, and the replan at its end finishes b1.
    import planner.baselines

    sc = data_scenario("two_straight")
    short = replace(sc, goals=(Goal("b1", Pose(2.9, 1.5, 0.0)), sc.goals[1]))
    made = run_planner(short, "boss")
    assert_valid(short, made)
    first, push, *rest = made.steps
    assert isinstance(push, PushStep)
    claims = PushStep(push.object, push.role, push.path, push.object_start, sc.goals[0].pose)
    plan = with_steps(made, [first, claims, *rest])
    real = planner.baselines.plan
    calls = []

    def first_fails(scenario, planner_name, time_limit_s=None, ordering=None):
        calls.append(scenario.name)
        if len(calls) == 1:
            return failed_plan(scenario, "boss", "no plan (test)", 0.0)
        return real(scenario, planner_name, time_limit_s, ordering)

    monkeypatch.setattr(planner.baselines, "plan", first_fails)
    report = execute_plan(sc, plan)
    assert calls == ["two-straight@replan1", "two-straight@replan2"]
    assert report.success
    assert [(r.after_plan, r.after_step, r.success) for r in report.replans] == [(0, 1, False), (0, 4, True)]
    assert report.replans[0].planner_reason == "no plan (test)"
    kinds = [(s.plan, s.index, s.kind) for s in report.steps]
    assert kinds[:7] == [(0, 0, "transit"), (0, 1, "push"), (0, 1, "retreat"), (0, 1, "return"),
                         (0, 2, "transit"), (0, 3, "push"), (0, 4, "retreat")]  # fmt: skip
    back = report.steps[3]
    assert back.completed
    assert back.robot_error_xy < 0.002
    assert report.boxes[0].n_pushes == 2
