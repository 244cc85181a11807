from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_valid, data_scenario

from agents.expert import ExpertConfig, execute_plan, load_expert_config
from planner.baselines import plan as run_planner
from planner.plan import Plan, PushStep, TransitStep, failed_plan, path_metrics
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.scenario import GOAL_TOL_XY, GOAL_TOL_YAW


@pytest.fixture(scope="module")
def straight():
    sc = data_scenario("straight_push")
    plan = run_planner(sc, "boss")
    assert_valid(sc, plan)
    return sc, plan


@pytest.fixture(scope="module")
def prerelocation():
    sc = data_scenario("prerelocation")
    plan = run_planner(sc, "boss")
    assert_valid(sc, plan)
    assert plan.metrics.n_prerelocations == 1
    return sc, plan


def with_steps(plan, steps):
    return Plan(plan.scenario, plan.planner, True, None, plan.planning_time_s, path_metrics(steps), tuple(steps))


def test_shipped_config_is_the_defaults():
    assert load_expert_config() == ExpertConfig()
    with pytest.raises(ConfigError, match="unknown key 'gain'"):
        load_expert_config(gain=1.0)
    with pytest.raises(ConfigError, match="max_replans"):
        ExpertConfig(max_replans=-1)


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


def test_drifting_box_is_replanned_and_delivered(prerelocation):
    # A slippery bumper (0.3, just below the stable-pushing margin d / R of 0.31 at r_push): the box slides
    # across the bumper on the arcs, the expert notices after the first push and replans from the physics.
    sc, plan = prerelocation
    slippery = {"sim": {"bumper_friction": 0.3}}
    report = execute_plan(sc, plan, env_kwargs=slippery)
    assert report.success
    assert report.n_replans >= 1
    assert all(r.success for r in report.replans)
    assert "from the plan" in report.replans[0].reason
    assert any(s.kind == "retreat" for s in report.steps)
    assert {s.plan for s in report.steps} == set(range(report.n_replans + 1))
    again = execute_plan(sc, plan, env_kwargs=slippery)
    assert again == report


def test_box_sliding_off_the_bumper_ends_the_push_and_is_replanned(prerelocation):
    # Slipperier still (0.25): the box slides 3 cm across the bumper within the first arc; the push is cut short.
    sc, plan = prerelocation
    slippery = {"sim": {"bumper_friction": 0.25}}
    report = execute_plan(sc, plan, env_kwargs=slippery)
    assert report.success
    assert report.n_replans >= 1
    assert report.replans[0].reason == "b1 slid off the bumper"
    first_push = next(s for s in report.steps if s.kind == "push")
    assert not first_push.completed
    assert first_push.max_slip > ExpertConfig().slip_abort_xy
    # Open loop, the expert stops there.
    open_loop = execute_plan(sc, plan, load_expert_config(replan=False), env_kwargs=slippery)
    assert not open_loop.success
    assert open_loop.end == "drift"
    assert open_loop.n_replans == 0
    assert "replanning disabled" in open_loop.reason
    assert not open_loop.boxes[0].at_goal


def test_replanning_stops_at_the_bound_with_a_reason(prerelocation):
    sc, plan = prerelocation
    config = load_expert_config(max_replans=1)
    report = execute_plan(sc, plan, config, env_kwargs={"sim": {"bumper_friction": 0.2}})
    assert not report.success
    assert report.end == "drift"
    assert report.n_replans == 1
    assert "no replan left after 1" in report.reason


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


def test_failed_replan_mid_plan_carries_on_with_the_old_plan(prerelocation, monkeypatch):
    # The first replan finds nothing: the robot comes back along its retreat and finishes the old plan, whose
    # delivery still lands within the tolerances on this bumper.
    import planner.baselines

    sc, plan = prerelocation
    real = planner.baselines.plan
    calls = []

    def first_fails(scenario, planner_name, time_limit_s=None, ordering=None):
        calls.append(scenario.name)
        if len(calls) == 1:
            return failed_plan(scenario, "boss", "no plan (test)", 0.0)
        return real(scenario, planner_name, time_limit_s, ordering)

    monkeypatch.setattr(planner.baselines, "plan", first_fails)
    report = execute_plan(sc, plan, env_kwargs={"sim": {"bumper_friction": 0.3}})
    assert calls == ["prerelocation@replan1"]
    assert report.success
    (replan,) = report.replans
    assert not replan.success
    assert replan.planner_reason == "no plan (test)"
    kinds = [s.kind for s in report.steps]
    assert kinds == ["transit", "push", "retreat", "return", "transit", "push"]
    assert [s.index for s in report.steps if s.plan == 0] == [0, 1, 1, 1, 2, 3]
    back = report.steps[3]
    assert back.completed
    assert back.robot_error_xy < 0.002
