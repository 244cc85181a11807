import json
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from helpers import DATA, assert_valid, data_scenario, twenty_box_scenario

from agents.control.expert import ExpertConfig, ExpertPolicy, execute_plan, load_expert_config, make_expert_env
from planner.plans import Plan, PushStep, TransitStep, failed_plan, load_plan, path_metrics
from planner.registry import plan as run_planner
from relopush_env.errors import ConfigError, RelopushError, ScenarioError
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


def assert_replans_valid_and_used(report, transitions=None):
    """Every replanned plan passes the validator on the scenario it was planned for, and is what plan k ran."""
    planned = [r for r in report.replans if r.success]
    assert planned
    for k, r in enumerate(planned, start=1):
        assert_valid(r.scenario, r.plan)
        executed = [(s.index, s.kind, s.object, s.role) for s in report.steps if s.plan == k and s.kind in
                    ("transit", "push")]  # fmt: skip
        steps = [(i, st.kind, getattr(st, "object", ""), getattr(st, "role", "")) for i, st in enumerate(r.plan.steps)]
        assert executed
        assert executed == steps[: len(executed)]
        # It was planned from the state it started in: the robot where the replanned plan starts.
        start = np.asarray(r.plan.steps[0].path[0, :2])
        assert np.allclose(np.asarray(r.scenario.robot.pose)[:2], start, atol=1e-9)
        if transitions is not None:
            first = next(t for t in transitions if t.plan == k)
            assert np.allclose(first.observation["observation"][:2], start, atol=1e-5)


def test_straight_push_reaches_the_goal(straight):
    sc, plan = straight
    report = execute_plan(sc, plan)
    assert report.success
    assert report.env_success
    assert report.reason == ""
    assert report.end == "success"
    (box,) = report.boxes
    assert box.at_goal
    assert box.error_xy <= GOAL_TOL_XY
    assert box.n_pushes == 1
    assert box.contact_losses == 0
    assert box.max_slip < 0.001
    assert report.n_replans == 0
    assert report.n_nudges == 0
    assert [s.kind for s in report.steps] == ["transit", "push"]
    transit, push = report.steps
    assert transit.completed
    assert transit.robot_error_xy < 0.002
    # The environment terminates the episode as soon as the box is within the tolerance, before the push's end,
    # and the expert stops there: every action belongs to a step, none is taken to settle.
    assert not push.completed
    assert report.n_actions == transit.n_actions + push.n_actions
    assert report.sim_time_s == pytest.approx(0.1 * report.n_actions)


def test_pushes_are_tracked_to_their_end(straight):
    # The goal lies 0.3 m beyond the push's end, so the episode goes on: the push runs to its end, open loop.
    sc, plan = straight
    far = replace(sc, goals=(Goal("b1", Pose(3.3, 2.6, 0.0)),))
    report = execute_plan(far, plan, load_expert_config(replan=False))
    assert not report.success
    assert report.end == "drift"
    assert report.reason == "after plan 0: b1 off its goal by 300 mm / 0.0 deg (replanning disabled)"
    for s in report.steps:
        assert s.completed
        assert s.robot_error_xy < 0.002
        assert s.robot_error_yaw < 0.005
    push = report.steps[1]
    assert push.box_error_xy < 0.002
    assert push.box_error_yaw < 0.01
    # The push drives 1.5 m at 0.28 m/s, plus ramps: between 5.4 s and 7 s.
    assert 1.5 / 0.28 < push.time_s < 7.0
    assert push.time_s == pytest.approx(report.boxes[0].push_time_s)
    # Every action is in a step, except the wait for the boxes to come to rest at the end.
    assert 0 <= report.n_actions - sum(s.n_actions for s in report.steps) <= 20


def test_prerelocation_plan_reaches_the_goal_and_is_deterministic(prerelocation):
    sc, plan = prerelocation
    first = execute_plan(sc, plan, seed=3)
    assert first.success
    assert first.end == "success"
    assert first.n_replans == 0
    (box,) = first.boxes
    assert box.n_pushes == 2
    assert box.at_goal
    assert box.error_xy <= GOAL_TOL_XY
    assert box.error_yaw <= GOAL_TOL_YAW
    roles = [s.role for s in first.steps if s.kind == "push"]
    assert roles == ["prerelocation", "delivery"]
    # The prerelocation push leaves the box where the plan says (the delivery is cut short by the termination).
    prereloc = first.steps[1]
    assert prereloc.completed
    assert prereloc.box_error_xy < 0.003
    second = execute_plan(sc, plan, seed=3)
    assert second == first


def test_drifting_box_is_replanned(prerelocation):
    # A slippery bumper (0.28, below the stable-pushing margin d / R = 0.31 at r_push): the box slides across the
    # bumper on the arcs; after the first push it is 2 cm from where the plan expects it and the expert replans.
    sc, plan = prerelocation
    slippery = {"sim": {"bumper_friction": 0.28}}
    seen = []
    report = execute_plan(sc, plan, env_kwargs=slippery, on_step=seen.append)
    assert report.n_replans >= 1
    assert "mm / 0.0 deg from the plan" in report.replans[0].reason
    assert report.replans[0].after_step == 1
    assert report.steps[2].kind == "retreat"
    assert report.steps[3].plan == 1
    # The replanned plans are valid for the physical state they were planned from, and they are what ran.
    assert_replans_valid_and_used(report, seen)
    first = report.replans[0]
    b1 = np.asarray(first.scenario.box("b1").pose)
    assert 0.015 < float(np.hypot(*(b1[:2] - np.asarray(plan.steps[1].object_end)[:2]))) < 0.03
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
    assert_replans_valid_and_used(report)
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
        execute_plan(sc, failed_plan(sc, "boss", "no way", 0.0, failure="dead_end"))
    push = plan.steps[1]
    assert isinstance(push, PushStep)
    alien = PushStep("zz", push.role, push.path, push.object_start, push.object_end)
    with pytest.raises(RelopushError, match="'zz'"):
        execute_plan(sc, with_steps(plan, [plan.steps[0], alien]))


def test_failed_replan_mid_plan_carries_on_with_the_old_plan(monkeypatch):
    # The first push stops 0.1 m short of b1's goal but claims the goal; the replan after it finds nothing, so the
    # robot comes back along its retreat, delivers b2 with the old plan, and the replan at its end finishes b1.
    import planner.registry

    sc = data_scenario("two_straight")
    short = replace(sc, goals=(Goal("b1", Pose(2.9, 1.5, 0.0)), sc.goals[1]))
    made = run_planner(short, "boss")
    assert_valid(short, made)
    first, push, *rest = made.steps
    assert isinstance(push, PushStep)
    claims = PushStep(push.object, push.role, push.path, push.object_start, sc.goals[0].pose)
    plan = with_steps(made, [first, claims, *rest])
    real = planner.registry.plan
    calls = []

    def first_fails(scenario, planner_name, time_limit_s=None, **kwargs):
        calls.append(scenario.name)
        if len(calls) == 1:
            return failed_plan(scenario, "boss", "no plan (test)", 0.0, failure="dead_end")
        return real(scenario, planner_name, time_limit_s, **kwargs)

    monkeypatch.setattr(planner.registry, "plan", first_fails)
    report = execute_plan(sc, plan)
    assert calls == ["two-straight@replan1", "two-straight@replan2"]
    assert report.success
    assert [(r.after_plan, r.after_step, r.success) for r in report.replans] == [(0, 1, False), (0, 4, True)]
    assert report.replans[0].planner_reason == "no plan (test)"
    kinds = [(s.plan, s.index, s.kind) for s in report.steps]
    assert kinds[:7] == [(0, 0, "transit"), (0, 1, "push"), (0, 1, "retreat"), (0, 1, "return"),
                         (0, 2, "transit"), (0, 3, "push"), (0, 4, "retreat")]  # fmt: skip
    assert_replans_valid_and_used(report)
    back = report.steps[3]
    assert back.completed
    assert back.robot_error_xy < 0.002
    assert report.boxes[0].n_pushes == 2


@pytest.fixture(scope="module")
def twenty():
    sc = twenty_box_scenario()
    assert len(sc.objects) == 20
    plan = run_planner(sc, "boss")
    assert_valid(sc, plan)
    assert len(plan.steps) >= 3
    return sc, plan


def test_twenty_boxes_are_executed_in_an_environment_sized_for_them(twenty):
    sc, plan = twenty
    seen = []
    report = execute_plan(sc, plan, observer=lambda env: seen.append(env.observation_space["observation"].shape))
    assert report.success
    assert len(report.boxes) == 20
    assert all(b.at_goal for b in report.boxes)
    assert [b.n_pushes for b in report.boxes[:2]] == [1, 1]
    assert [s.kind for s in report.steps] == [s.kind for s in plan.steps]
    assert set(seen) == {(10 + 10 * 20,)}
    # A larger size is kept; a smaller one is refused by the environment, saying how to raise it.
    wide = make_expert_env(sized_for=sc, max_boxes=24)
    assert wide.observation_space["observation"].shape == (10 + 10 * 24,)
    wide.close()
    small = make_expert_env(max_boxes=16)
    with pytest.raises(ScenarioError, match=r"20 boxes do not fit in max_boxes=16 \(make the environment with "
                       r"gym\.make\(\.\.\., max_boxes=20\) or more\)$"):  # fmt: skip
        execute_plan(sc, plan, env=small)
    small.close()


def test_small_scenarios_keep_the_configured_size():
    env = make_expert_env(sized_for=data_scenario("straight_push"))
    assert env.unwrapped.config.max_boxes == 16
    env.close()


class StepLog(gym.Wrapper):
    """Keeps what the environment saw and returned: reset options and observations, every step's result."""

    def __init__(self, env):
        super().__init__(env)
        self.resets = []
        self.steps = []

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.resets.append((options, obs))
        return obs, info

    def step(self, action):
        result = self.env.step(action)
        self.steps.append((np.array(action), *result))
        return result


def assert_hook_saw_the_env(log, seen):
    assert len(seen) == len(log.steps) > 0
    ((options, reset_obs),) = log.resets
    before = reset_obs
    for t, (action, obs, reward, terminated, truncated, info) in zip(seen, log.steps, strict=True):
        assert t.observation is before
        assert np.array_equal(t.action, action)
        assert t.next_observation is obs
        assert t.info is info
        assert (t.reward, t.terminated, t.truncated) == (reward, terminated, truncated)
        before = obs
    # Nothing after the step that ended the episode.
    assert not any(t.terminated or t.truncated for t in seen[:-1])
    return options


def test_step_hook_sees_every_env_step_and_nothing_after_the_termination(straight):
    sc, plan = straight
    log = StepLog(make_expert_env())
    seen = []
    report = execute_plan(sc, plan, env=log, on_step=seen.append)
    options = assert_hook_saw_the_env(log, seen)
    assert report.success
    assert report.n_actions == len(seen)
    last = seen[-1]
    assert last.terminated
    assert not last.truncated
    assert last.info["is_success"]
    assert last.reward == 0.0
    assert all(t.reward == -1.0 for t in seen[:-1])
    # Roles and plan steps as the report counts them.
    assert [(t.plan, t.step, t.role) for t in seen] == [(0, 0, "transit")] * report.steps[0].n_actions + [
        (0, 1, "delivery")
    ] * report.steps[1].n_actions
    # The reset option is the scenario's JSON-able mapping, from which the environment rebuilt the same scenario.
    assert json.loads(json.dumps(options)) == {"scenario": sc.to_dict()}
    assert log.unwrapped.scenario == sc


def test_step_hook_on_failure_and_truncation(straight):
    sc, plan = straight
    x, y, yaw = sc.robot.pose
    xs = np.linspace(x, x - 1.0, 21)
    wall = TransitStep(np.c_[xs, np.full_like(xs, y), np.full_like(xs, yaw), -np.ones_like(xs)])
    log = StepLog(make_expert_env(terminate_on_failure=True))
    seen = []
    report = execute_plan(sc, with_steps(plan, [wall]), env=log, on_step=seen.append)
    assert_hook_saw_the_env(log, seen)
    assert report.end == "robot_wall"
    assert seen[-1].terminated
    assert seen[-1].info["stop"] == "robot_wall"
    # The time limit: the expert stops at the truncating step, saying so.
    log = StepLog(make_expert_env(max_episode_steps=30))
    seen = []
    report = execute_plan(sc, plan, env=log, on_step=seen.append)
    assert_hook_saw_the_env(log, seen)
    assert len(seen) == 30
    assert seen[-1].truncated
    assert report.end == "time_limit"
    assert not report.success
    assert report.reason == "the environment's time limit was reached"
    # With a failure that does not end the episode (terminate_on_failure: false, the default) the expert still
    # stops there.
    log = StepLog(make_expert_env())
    seen = []
    report = execute_plan(sc, with_steps(plan, [wall]), env=log, on_step=seen.append)
    assert_hook_saw_the_env(log, seen)
    assert report.end == "robot_wall"
    assert seen[-1].info["failure"]
    assert not seen[-1].terminated


def run_policy(env, policy, scenario, limit=5000, learner=None):
    """Drive the environment with the policy's actions (or the learner's, where it returns one) in a plain loop."""
    obs, _ = env.reset(seed=0, options={"scenario": scenario.to_dict()})
    actions = []
    for _ in range(limit):
        action = policy.act(obs)
        if learner is not None:
            action = learner(policy, action)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return actions, info, obs
    raise AssertionError("the episode did not end")


def test_policy_issues_the_actions_of_execute_plan(prerelocation):
    sc, plan = prerelocation
    seen = []
    report = execute_plan(sc, plan, on_step=seen.append)
    env = make_expert_env()
    policy = ExpertPolicy(env, plan=plan)
    actions, info, obs = run_policy(env, policy, sc)
    assert info["is_success"]
    assert len(actions) == len(seen)
    assert all(np.array_equal(a, t.action) for a, t in zip(actions, seen, strict=True))
    assert policy.plan is plan
    assert not policy.finished
    assert policy.finish() == report
    assert policy.finished
    assert np.array_equal(policy.act(obs), np.zeros(2))
    env.close()


@pytest.mark.parametrize("name", ["straight_push", "two_straight", "blocker"])
def test_policy_plans_on_first_use_and_reaches_every_goal(name):
    sc = data_scenario(name)
    env = make_expert_env()
    policy = ExpertPolicy(env)
    assert policy.plan is None
    actions, info, _ = run_policy(env, policy, sc)
    assert info["is_success"]
    assert info["n_at_goal"] == len(sc.objects)
    assert_valid(sc, policy.plan)
    assert policy.finish().n_replans == 0
    # A new episode starts over, as after reset(): the same actions again (deterministic).
    first_plan = policy.plan
    again, _, _ = run_policy(env, policy, sc)
    assert policy.plan is not first_plan
    assert len(again) == len(actions)
    assert all(np.array_equal(a, b) for a, b in zip(actions, again, strict=True))
    policy.reset()
    assert policy.plan is None
    env.close()


def test_policy_answers_the_same_state_alike_and_refuses_a_foreign_observation(straight):
    sc, plan = straight
    env = make_expert_env()
    obs, _ = env.reset(seed=0, options={"scenario": sc.to_dict()})
    policy = ExpertPolicy(env, plan=plan)
    first = policy.act(obs)
    assert np.array_equal(policy.act(obs), first)
    assert policy.command.role == "transit"
    stale = obs
    obs, *_ = env.step(first)
    policy.act(obs)
    with pytest.raises(RelopushError, match="not the environment's current state"):
        policy.act(stale)
    with pytest.raises(ConfigError, match="needs a relopush/Push-v0 environment, got CartPoleEnv"):
        ExpertPolicy(gym.make("CartPole-v1"))
    with pytest.raises(RelopushError, match="no episode yet"):
        ExpertPolicy(env).finish()
    env.close()


def test_policy_replans_when_a_learner_pushes_the_box_astray(straight):
    # DAgger: the learner's actions drive the environment; during the push it steers hard left for 10 steps. The
    # expert's labels then steer back, and after the plan the box is off its goal: it backs off and replans.
    sc, _ = straight
    env = make_expert_env()
    policy = ExpertPolicy(env)
    wild = []

    def learner(policy, action):
        if policy.command is not None and policy.command.role == "delivery" and len(wild) < 10:
            wild.append(action)
            return np.array([1.0, 1.0], dtype=np.float32)
        return action

    _, info, _ = run_policy(env, policy, sc, learner=learner)
    assert len(wild) == 10
    assert info["is_success"]
    report = policy.finish()
    assert report.success
    assert report.n_replans == 1
    assert "b1 off its goal by" in report.replans[0].reason
    assert_replans_valid_and_used(report)
    env.close()
