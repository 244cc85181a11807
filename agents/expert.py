"""The planner as an expert in physics: execute a Plan in ``relopush/Push-v0`` through actions, closed loop.

:func:`execute_plan` drives the robot of the push environment along every step of a plan (DESIGN section 3)
with normalised actions only (``PushEnv.command_to_action``); it reads the true state from
``env.unwrapped.world`` (robot and box poses, velocities) and never moves anything itself.

* **Transits** are cut into gear segments at their cusps (:func:`agents.tracking.split_at_cusps`) and driven
  forward at ``speed_forward`` and in reverse at ``speed_reverse`` with the free steering limit, stopping at every
  cusp. **Pushes** are driven forward at ``speed_push`` with the steering limited to ``steer_limit_push`` (the
  planner assumes radius >= ``r_push`` while pushing; DESIGN section 2). The tracker (:class:`PathTracker`) brakes
  towards the end of every segment and stops on its final pose; the pose error there is reported per step.
* **Pushes are watched**: the box pose in the robot frame is compared with the attachment the plan assumes (the
  box pose in the frame of the first push pose). An action after which the bumper no longer touches the box
  (the sim's bumper contacts) starts a *contact loss*; a box that slides more than ``slip_abort_xy`` across the
  bumper or turns more than ``slip_abort_yaw`` on it ends the push early.
* **Closed loop**: after every step each box is compared with where the plan expects it (its start pose, or
  ``object_end`` of its last push); a box the plan has delivered must still be at its goal (DESIGN tolerances),
  any other box within ``drift_tol_xy`` / ``drift_tol_yaw``. When a box has drifted, when a push was aborted, or
  when a box is off its goal after the last step, the robot backs off along the path it just drove (so that it
  no longer touches a box), waits for the boxes to come to rest, and the planner replans from the physical state
  (``world.to_scenario()``), at most ``max_replans`` times. In the replanning scenario a box already within the
  goal tolerances keeps its current pose as its goal, so the planner treats it as delivered (a static obstacle)
  instead of asking for an exact push to its nominal goal. When a replan in the middle of a plan finds nothing
  (a budget ran out), the robot drives back along its retreat and carries on with the rest of the old plan
  without drift checks; the goals are checked at its end, where a replan has fewer boxes left to deliver. With
  no replan left (or ``replan: false``) a plan runs open loop to its end.
* **Success** is judged at rest after the last step: every box within ``goal_tol_xy`` (0.03 m) and
  ``goal_tol_yaw`` (0.10 rad, modulo its symmetry) of its goal. The environment signals success (``terminated``)
  as soon as every box is inside the tolerances, usually a few centimetres before the last push ends; the expert
  finishes that push and lets the boxes settle before judging (stepping on after that termination is the only
  departure from the Gymnasium episode protocol, and changes nothing in the world's physics). A failure of the
  environment (``robot_wall``, ``jam``) or its time limit ends the execution.

Execution is deterministic: the world is, the tracker is, and the planner is as long as it finishes within its
time budget (a replan stopped by ``replan_time_limit_s`` depends on the machine's speed).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym

from agents.execution import Command, Execution, ExpertConfig, Role, load_expert_config
from agents.reports import BoxOutcome, EndReason, ExecutionReport, Replan, StepOutcome
from planner.plans import Plan, PushStep
from relopush_env.errors import RelopushError
from relopush_env.scenario import Scenario

__all__ = [
    "BoxOutcome",
    "EndReason",
    "ExecutionReport",
    "ExpertConfig",
    "Observer",
    "Replan",
    "Role",
    "StepOutcome",
    "execute_plan",
    "load_expert_config",
    "make_expert_env",
]

#: Called after ``reset`` and after every action with the environment (e.g. to record frames).
Observer = Callable[[gym.Env[Any, Any]], None]


def make_expert_env(render_mode: str | None = None, **env_kwargs: Any) -> gym.Env[Any, Any]:
    """``relopush/Push-v0`` for executing plans: no scenario pool (each reset names its scenario).

    Args:
        render_mode: ``None`` or ``"rgb_array"`` (frames for animations).
        **env_kwargs: Overrides of the environment configuration (e.g. ``sim={"bumper_friction": 0.3}``,
            ``render_scale=60``).
    """
    kwargs: dict[str, Any] = {"scenario": None, **env_kwargs}
    return gym.make("relopush/Push-v0", render_mode=render_mode, **kwargs)


def execute_plan(
    scenario: Scenario,
    plan: Plan,
    config: ExpertConfig | None = None,
    *,
    seed: int = 0,
    env: gym.Env[Any, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    observer: Observer | None = None,
) -> ExecutionReport:
    """Execute a plan in physics, closed loop (module docstring).

    Args:
        scenario: The scenario the plan solves (its start state is the episode's).
        plan: A successful plan of that scenario.
        config: Expert settings (default: ``configs/agents/expert.yaml``).
        seed: Seed of the environment's reset.
        env: A ``relopush/Push-v0`` environment to use (reset here); default: :func:`make_expert_env`.
        env_kwargs: Environment overrides when ``env`` is not given.
        observer: Called after the reset and after every action.

    Returns:
        The execution report.

    Raises:
        RelopushError: The plan failed (it has no steps to execute), or names a box the scenario does not have.
    """
    if not plan.success:
        raise RelopushError(
            f"plan of {plan.scenario!r} by {plan.planner!r} has no steps: planning failed: {plan.reason}"
        )
    ids = set(scenario.ids)
    for i, step in enumerate(plan.steps):
        if isinstance(step, PushStep) and step.object not in ids:
            raise RelopushError(f"plan step {i} pushes {step.object!r}, which scenario {scenario.name!r} does not have")
    cfg = config if config is not None else load_expert_config()
    own = env is None
    the_env = make_expert_env(**dict(env_kwargs or {})) if env is None else env
    try:
        execution = Execution(the_env.unwrapped, scenario, cfg)
        obs, _ = the_env.reset(seed=seed, options={"scenario": scenario})
        if observer is not None:
            observer(the_env)
        wall0 = time.perf_counter()
        episode = _Episode(the_env, obs, observer)
        episode.follow(execution.run(plan))
        return execution.report(plan, (episode.end, episode.reason), episode.env_success, time.perf_counter() - wall0)
    finally:
        if own:
            the_env.close()


class _Episode:
    """Applies the commands of an execution to the environment and tells it when the episode has ended."""

    def __init__(self, env: gym.Env[Any, Any], obs: Any, observer: Observer | None) -> None:
        self.env = env
        self.obs = obs
        self.observer = observer
        self.end: EndReason = ""
        self.reason = ""
        self.env_success = False

    def follow(self, commands: Any) -> None:
        """Apply every command until the execution returns (it returns at once once told the episode ended)."""
        command = next(commands, None)
        while command is not None:
            going_on = self.apply(command)
            try:
                command = commands.send(going_on)
            except StopIteration:
                return
            if not going_on:
                raise RuntimeError("expert: the execution asked for an action after the episode ended")

    def apply(self, command: Command) -> bool:
        """One env step; False when the episode has ended (failure or time limit)."""
        # Termination on success is not the end here: the last push is finished and the boxes settle first.
        obs, _, _, truncated, info = self.env.step(command.action)
        self.obs = obs
        self.env_success = bool(info["is_success"])
        if self.observer is not None:
            self.observer(self.env)
        if info["failure"]:
            self.end = info["stop"]
            self.reason = f"the environment stopped the car ({info['stop']})"
            return False
        if truncated:
            self.end = "time_limit"
            self.reason = "the environment's time limit was reached"
            return False
        return True
