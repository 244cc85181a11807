"""The planner as an expert in physics: execute a Plan in ``relopush/Push-v0`` through actions, closed loop.

:func:`execute_plan` drives the robot of the push environment along every step of a plan (DESIGN section 3)
with normalised actions only (``PushEnv.command_to_action``); it reads the true state from
``env.unwrapped.world`` (robot and box poses, velocities) and never moves anything itself. :class:`ExpertPolicy`
is the same expert as a policy: the caller steps the environment and asks it for every next action.

* **Transits** are cut into gear segments at their cusps (:func:`agents.control.tracking.split_at_cusps`) and driven
  forward at ``speed_forward`` and in reverse at ``speed_reverse`` with the free steering limit, stopping at every
  cusp. **Pushes** are driven forward at ``speed_push`` with the steering limited to ``steer_limit_push`` (the
  planner assumes radius >= ``r_push`` while pushing; DESIGN section 2). The tracker
  (:class:`~agents.control.tracking.PathTracker`) brakes towards the end of every segment and stops on its final
  pose; the pose error there is reported per step.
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
* **The episode protocol is the environment's**: :func:`execute_plan` stops at the step that terminates or
  truncates the episode and never steps after it. **Success** is the environment's termination: every box within
  ``goal_tol_xy`` (0.03 m) and ``goal_tol_yaw`` (0.10 rad, modulo its symmetry) of its goal, usually a few
  centimetres before the last push ends (the report's final errors are measured at that step; the pushed box
  slides on by a few millimetres as the car stops). A failure of the environment (``robot_wall``, ``jam``) also
  ends the execution, even when the environment lets the episode go on (``terminate_on_failure: false``); so does
  the time limit. The report says which (:attr:`ExecutionReport.end`).
* **Recording**: every step the expert takes can be handed to a callback (``on_step``) as an
  :class:`ExpertTransition`: the observation before, the action, the environment's reward, flags, info and next
  observation exactly as ``step`` returned them, plus the plan step and its role (``transit``, ``delivery``,
  ``prerelocation``, ``relocation``, ``retreat``, ``return``, ``settle``), one call per environment step. The
  episode's scenario goes to ``reset`` as its JSON-able mapping (``Scenario.to_dict()``), so a wrapper that stores
  reset options (a dataset collector) can store it.

Execution is deterministic: the world is, the tracker is, and the planner is as long as it finishes within its
time budget (a replan stopped by ``replan_time_limit_s`` depends on the machine's speed).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Mapping
from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np

from agents.control.execution import Command, Execution, ExpertConfig, Role, load_expert_config
from agents.control.reports import BoxOutcome, EndReason, ExecutionReport, Replan, StepOutcome
from planner.plans import Plan, PushStep
from relopush_env.envs.push import EnvConfig, PushEnv, PushEnvConfig, load_env_config
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.geometry import wrap_angle
from relopush_env.scenario import Scenario
from relopush_env.sim import PushWorld

__all__ = [
    "BoxOutcome",
    "EndReason",
    "ExecutionReport",
    "ExpertConfig",
    "ExpertPolicy",
    "ExpertTransition",
    "Observer",
    "Replan",
    "Role",
    "StepHook",
    "StepOutcome",
    "execute_plan",
    "load_expert_config",
    "make_expert_env",
    "plan_mismatch",
]

#: Called after ``reset`` and after every action with the environment (e.g. to record frames).
Observer = Callable[[gym.Env[Any, Any]], None]


@dataclass(frozen=True)
class ExpertTransition:
    """One environment step of the expert, as the environment returned it, and what the action was for.

    Attributes:
        observation: The observation the action was chosen in (``reset``'s or the previous step's).
        action: The action, float32 ``(2,)``.
        next_observation: The observation ``step`` returned.
        reward: The reward ``step`` returned.
        terminated: ``step``'s ``terminated``.
        truncated: ``step``'s ``truncated``.
        info: ``step``'s info.
        plan: The plan being executed (0: the given plan, k: the plan of the k-th replan).
        step: Index of its step the action belongs to (for ``retreat``, ``return`` and the ``settle`` before a
            replan: the step backed off from; for the ``settle`` after a plan: the number of its steps).
        role: What the action is for: ``transit``, a push role (``delivery``, ``prerelocation``, ``relocation``),
            ``retreat``, ``return`` or ``settle``.
    """

    observation: Any
    action: np.ndarray
    next_observation: Any
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]
    plan: int
    step: int
    role: Role


#: Called once per environment step of the expert with that step (e.g. to write a demonstration dataset).
StepHook = Callable[[ExpertTransition], None]


def make_expert_env(
    render_mode: str | None = None, *, sized_for: Scenario | None = None, **env_kwargs: Any
) -> gym.Env[Any, Any]:
    """``relopush/Push-v0`` for executing plans: no scenario pool (each reset names its scenario).

    Args:
        render_mode: ``None`` or ``"rgb_array"`` (frames for animations).
        sized_for: A scenario the environment must hold: ``max_boxes`` is raised to its box count when the
            configuration's (16 by default) is smaller, unless ``max_boxes`` is given.
        **env_kwargs: Overrides of the environment configuration (e.g. ``sim={"bumper_friction": 0.3}``,
            ``render_scale=60``, ``max_boxes=20``) and ``gymnasium.make``'s own (``max_episode_steps``).

    Raises:
        ConfigError: A bad override.
    """
    kwargs: dict[str, Any] = {"scenario": None, **env_kwargs}
    if sized_for is not None and "max_boxes" not in kwargs:
        n_boxes = len(sized_for.objects)
        if n_boxes > _configured_max_boxes(kwargs):
            kwargs["max_boxes"] = n_boxes
    return gym.make("relopush/Push-v0", render_mode=render_mode, **kwargs)


def _configured_max_boxes(env_kwargs: Mapping[str, Any]) -> int:
    """The ``max_boxes`` an environment made with these keyword arguments would have."""
    config = env_kwargs.get("config")
    if isinstance(config, EnvConfig):
        return config.max_boxes
    # Only the configuration's keys: gym.make's own (max_episode_steps, ...) are not the environment's.
    keys = {f.name for f in fields(PushEnvConfig)}
    overrides = {k: v for k, v in env_kwargs.items() if k in keys}
    return load_env_config(PushEnvConfig, config or PushEnv.config_name, overrides).max_boxes


def _check_plan(scenario: Scenario, plan: Plan) -> None:
    """Refuse a failed plan, or one that pushes a box the scenario does not have."""
    if not plan.success:
        raise RelopushError(
            f"plan of {plan.scenario!r} by {plan.planner!r} has no steps: planning failed: {plan.reason}"
        )
    ids = set(scenario.ids)
    for i, step in enumerate(plan.steps):
        if isinstance(step, PushStep) and step.object not in ids:
            raise RelopushError(f"plan step {i} pushes {step.object!r}, which scenario {scenario.name!r} does not have")


def plan_mismatch(scenario: Scenario, plan: Plan, tol_m: float = 1e-3, tol_rad: float = 1e-3) -> str | None:
    """Why a plan looks made for another scenario, or ``None`` when it fits this one.

    A plan fits when it names the scenario, its first step starts at the scenario's robot pose, and its first push
    finds its box where the scenario puts it (nothing has moved the box before the first push). A plan of
    another instance, even one named like this scenario, fails the pose checks; a plan of this instance saved
    under another name fails only the first. (Executing such a plan drives the robot along paths planned among
    other boxes: the command line refuses it unless forced.)

    Args:
        scenario: The scenario to execute in.
        plan: The plan.
        tol_m: Position tolerance of the pose checks, metres.
        tol_rad: Heading tolerance of the pose checks, radians.
    """
    if plan.scenario != scenario.name:
        return f"the plan is for scenario {plan.scenario!r}, not {scenario.name!r}"
    if not plan.steps:
        return None
    start = plan.steps[0].poses[0]
    robot = np.asarray(scenario.robot.pose)
    if np.hypot(*(start[:2] - robot[:2])) > tol_m or abs(float(wrap_angle(start[2] - robot[2]))) > tol_rad:
        return (
            f"the plan starts the robot at ({start[0]:.3f}, {start[1]:.3f}, {start[2]:.3f}), but {scenario.name!r}"
            f" starts it at ({robot[0]:.3f}, {robot[1]:.3f}, {robot[2]:.3f})"
        )
    first = next((s for s in plan.steps if isinstance(s, PushStep)), None)
    if first is None:
        return None
    if first.object not in scenario.ids:
        return f"the plan pushes {first.object!r}, which {scenario.name!r} does not have"
    box = np.asarray(scenario.box(first.object).pose)
    claim = np.asarray(first.object_start)
    if np.hypot(*(claim[:2] - box[:2])) > tol_m or abs(float(wrap_angle(claim[2] - box[2]))) > tol_rad:
        return (
            f"the plan's first push finds {first.object!r} at ({claim[0]:.3f}, {claim[1]:.3f}, {claim[2]:.3f}),"
            f" but {scenario.name!r} has it at ({box[0]:.3f}, {box[1]:.3f}, {box[2]:.3f})"
        )
    return None


def execute_plan(
    scenario: Scenario,
    plan: Plan,
    config: ExpertConfig | None = None,
    *,
    seed: int = 0,
    env: gym.Env[Any, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    observer: Observer | None = None,
    on_step: StepHook | None = None,
) -> ExecutionReport:
    """Execute a plan in physics, closed loop, for one episode (module docstring).

    Args:
        scenario: The scenario the plan solves (its start state is the episode's).
        plan: A successful plan of that scenario.
        config: Expert settings (default: ``configs/agents/expert.yaml``).
        seed: Seed of the environment's reset.
        env: A ``relopush/Push-v0`` environment to use (reset here with ``options={"scenario":
            scenario.to_dict()}``; wrappers allowed; its ``max_boxes`` must hold the scenario's boxes); default:
            :func:`make_expert_env` sized for the scenario.
        env_kwargs: Environment overrides when ``env`` is not given (``max_boxes`` among them: at least the
            scenario's box count).
        observer: Called with the environment after the reset and after every action.
        on_step: Called with every environment step (:class:`ExpertTransition`), the last being the one that
            ended the episode or the execution.

    Returns:
        The execution report.

    Raises:
        RelopushError: The plan failed (it has no steps to execute), or names a box the scenario does not have;
            :class:`~relopush_env.errors.ScenarioError` when the environment's ``max_boxes`` is too small.
    """
    _check_plan(scenario, plan)
    cfg = config if config is not None else load_expert_config()
    own = env is None
    the_env = make_expert_env(sized_for=scenario, **dict(env_kwargs or {})) if env is None else env
    try:
        execution = Execution(the_env.unwrapped, scenario, cfg)
        obs, _ = the_env.reset(seed=seed, options={"scenario": scenario.to_dict()})
        if observer is not None:
            observer(the_env)
        wall0 = time.perf_counter()
        episode = _Episode(the_env, obs, observer, on_step)
        episode.follow(execution.run(plan))
        return execution.report(plan, (episode.end, episode.reason), episode.env_success, time.perf_counter() - wall0)
    finally:
        if own:
            the_env.close()


class _Episode:
    """Applies the commands of an execution to the environment until the episode or the execution ends."""

    def __init__(self, env: gym.Env[Any, Any], obs: Any, observer: Observer | None, on_step: StepHook | None):
        self.env = env
        self.obs = obs
        self.observer = observer
        self.on_step = on_step
        self.end: EndReason = ""
        self.reason = ""
        self.env_success = False

    def follow(self, commands: Generator[Command, bool, None]) -> None:
        """Apply every command; once told the episode ended, the execution returns without asking for more."""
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
        """One environment step; False when it ended the episode (or the env stopped the car)."""
        obs, reward, terminated, truncated, info = self.env.step(command.action)
        if self.on_step is not None:
            self.on_step(ExpertTransition(self.obs, command.action, obs, float(reward), bool(terminated),
                                          bool(truncated), info, command.plan, command.step, command.role))  # fmt: skip
        self.obs = obs
        self.env_success = bool(info["is_success"])
        if self.observer is not None:
            self.observer(self.env)
        if info["failure"]:
            self.end = info["stop"]
            self.reason = f"the environment stopped the car ({info['stop']})"
        elif terminated and self.env_success:
            self.end = "success"
        elif terminated:
            self.end = "terminated"
            self.reason = "the environment ended the episode"
        elif truncated:
            self.end = "time_limit"
            self.reason = "the environment's time limit was reached"
        return not self.end


class ExpertPolicy:
    """The expert as a policy: the next action for the current state of an environment that the caller steps.

    On the first :meth:`act` of an episode it plans the episode's scenario (``config.planner`` with
    ``config.replan_time_limit_s``; from the physical state when the episode is under way), or follows the plan
    given to :meth:`reset`; every later call advances the same execution as :func:`execute_plan` (tracking, push
    watch, drift checks, retreat, replanning; module docstring), reading the state from ``env.unwrapped``. The
    caller may have stepped the environment with any action, the expert's or a learner's (DAgger): the tracker
    steers back to the path from wherever the robot is, and a box that drifted from the plan is replanned from.
    A call in the same state as the last one (no step since) returns the same action again; a call after
    ``env.reset`` starts over as after :meth:`reset`. Once its execution has ended (every step driven, or it gave
    up) the policy holds still; :meth:`finish` ends it and returns its report. Deterministic like
    :func:`execute_plan`: driven with its own actions from the same reset, it issues exactly the actions
    :func:`execute_plan` issues, and :meth:`finish` returns the same report.

    Args:
        env: A ``relopush/Push-v0`` environment (wrappers allowed).
        config: Expert settings (default: ``configs/agents/expert.yaml``).
        plan: A plan of the first episode's scenario to follow instead of planning.

    Raises:
        ConfigError: ``env`` is not a ``relopush/Push-v0`` environment.
    """

    def __init__(self, env: gym.Env[Any, Any], config: ExpertConfig | None = None, plan: Plan | None = None):
        if not isinstance(env.unwrapped, PushEnv):
            raise ConfigError(f"expert: needs a relopush/Push-v0 environment, got {type(env.unwrapped).__name__}")
        self.env = env
        self.config = config if config is not None else load_expert_config()
        self._run: _PolicyRun | None = None
        self._next_plan: Plan | None = plan

    def reset(self, plan: Plan | None = None) -> None:
        """Forget the episode: the next :meth:`act` starts over, following ``plan`` or planning."""
        self._run = None
        self._next_plan = plan

    @property
    def plan(self) -> Plan | None:
        """The plan the episode started with (``None`` before the first :meth:`act`)."""
        return self._run.plan if self._run is not None else None

    @property
    def command(self) -> Command | None:
        """The command of the last action (its plan, step and role); ``None`` when holding still or not started."""
        return self._run.command if self._run is not None else None

    @property
    def finished(self) -> bool:
        """Whether the execution has ended (the policy holds still from then on)."""
        return self._run is not None and self._run.finished

    def act(self, observation: Any) -> np.ndarray:
        """The next action, float32 ``(2,)``, for the environment's current state.

        Args:
            observation: The environment's current observation (``reset``'s or the last step's); the state is read
                from the environment, and a Dict observation is checked against it.

        Raises:
            RelopushError: The observation is not the environment's current one, or planning the episode failed.
        """
        base = self.env.unwrapped
        assert isinstance(base, PushEnv)
        world = base.world
        _check_observation(observation, world.robot_pose)
        run = self._run
        if run is None or run.world is not world:
            run = self._run = self._start(base)
        elif world.time != run.time:
            run.advance()
        return np.array(run.action)

    def finish(self) -> ExecutionReport:
        """End the episode's execution (its episode ended, or the caller stops it) and return its report.

        The step under way is recorded as cut short, as :func:`execute_plan` records the step at which the
        environment ended the episode; ``end`` is ``success`` when every box is at its goal, the environment's
        stop (``robot_wall``, ``jam``) after a failure, the expert's own end (``drift``, ``stalled``) if it gave
        up, else ``""``. Until the next episode (or :meth:`reset`), :meth:`act` then holds still.

        Raises:
            RelopushError: Before the first :meth:`act`.
        """
        if self._run is None:
            raise RelopushError("expert policy: no episode yet (call act() first)")
        run = self._run
        run.finish()
        base = self.env.unwrapped
        assert isinstance(base, PushEnv)
        placed = bool(run.execution.check.env_placed(run.world.box_poses()).all())
        stop = base.last_report.stop if base.last_report is not None else None
        env_end: tuple[EndReason, str] = ("", "")
        if stop:
            env_end = (stop, f"the environment stopped the car ({stop})")
        elif placed:
            env_end = ("success", "")
        return run.execution.report(run.plan, env_end, placed, run.wall_s)

    def _start(self, base: PushEnv) -> _PolicyRun:
        """A new execution in the episode of ``base``, planned unless a plan was given."""
        from planner.registry import plan as run_planner

        t0 = time.perf_counter()
        world = base.world
        fresh = world.time == 0.0
        scenario = base.scenario if fresh else world.to_scenario(name=base.scenario.name)
        execution = Execution(base, scenario, self.config)
        plan, self._next_plan = self._next_plan, None
        if plan is None:
            target = scenario if fresh else execution.replanner.physical_scenario(world, scenario.name)
            plan = run_planner(target, self.config.planner, self.config.replan_time_limit_s)
            if not plan.success:
                raise RelopushError(f"expert policy: no plan for {scenario.name}: {plan.reason}")
        _check_plan(scenario, plan)
        return _PolicyRun(world, execution, plan, time.perf_counter() - t0)


def _check_observation(observation: Any, robot_pose: np.ndarray) -> None:
    """Refuse a Dict observation whose robot position is not the world's."""
    if not (isinstance(observation, Mapping) and "observation" in observation):
        return
    xy = np.asarray(observation["observation"], dtype=float)[..., :2]
    if xy.shape != (2,) or not np.allclose(xy, robot_pose[:2], rtol=0.0, atol=1e-4):
        raise RelopushError(
            f"expert policy: the observation (robot at {xy.tolist()}) is not the environment's current state"
            f" (robot at {robot_pose[:2].round(4).tolist()}); pass the observation of the last reset or step"
        )


class _PolicyRun:
    """One episode of :class:`ExpertPolicy`: the execution's command stream and the last action."""

    def __init__(self, world: PushWorld, execution: Execution, plan: Plan, wall_s: float) -> None:
        self.world = world
        self.execution = execution
        self.plan = plan
        self.commands = execution.run(plan)
        self.command: Command | None = None
        self.action: np.ndarray = np.zeros(2, dtype=np.float32)
        self.time = world.time
        self.finished = False
        self.wall_s = wall_s
        self._started = False
        self.advance()

    def finish(self) -> None:
        """Tell the execution that the episode ended: it records the step under way and returns."""
        if self._started and not self.finished:
            try:
                self.commands.send(False)
            except StopIteration:
                pass
            else:
                raise RuntimeError("expert: the execution asked for an action after the episode ended")
        self._started = True
        self.finished = True
        self.command = None
        self.action = np.zeros(2, dtype=np.float32)

    def advance(self) -> None:
        """Take the next command (the last one having been applied, by whichever action, and the episode going on)."""
        if self.finished:
            return
        t0 = time.perf_counter()
        try:
            command = self.commands.send(True) if self._started else next(self.commands)
        except StopIteration:
            command = None
        self._started = True
        self.wall_s += time.perf_counter() - t0
        self.command = command
        self.finished = command is None
        self.action = command.action if command is not None else np.zeros(2, dtype=np.float32)
        self.time = self.world.time
