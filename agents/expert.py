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

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from agents.tracking import PathTracker, Segment, TrackerConfig, push_segment, split_at_cusps
from planner.plans import Plan, PushStep, TransitStep
from relopush_env.config import load_config
from relopush_env.envs.push import PushEnv
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.geometry import FloatArray, Rect, angle_diff_mod, overlap_depth, relative, wrap_angle
from relopush_env.scenario import Goal, Scenario, at_goal
from relopush_env.sim import PushWorld

#: A box that moved more than this (metres) during a step it was not pushed in was nudged.
NUDGE_M = 0.001
#: What ends an execution early: the env stopped the car, the time limit, tracking stalled, drift not recovered.
EndReason = Literal["", "robot_wall", "jam", "time_limit", "stalled", "drift"]


@dataclass(frozen=True)
class ExpertConfig:
    """Settings of the expert (``configs/agents/expert.yaml``). Metres, radians, seconds.

    Attributes:
        tracking: Gains and limits of the path tracker.
        drift_tol_xy: A box farther than this from where the plan expects it (not at a goal) triggers a replan.
        drift_tol_yaw: The same for its orientation, modulo the box symmetry.
        slip_abort_xy: A pushed box this far across the bumper from the plan's attachment ends the push and
            triggers a replan. A box met at an angle is turned flat onto the bumper and then rides stably,
            shifted across it by about 1.5 mm per degree (measured in the sim), so only a box close to the
            bumper's end (0.0675 m of margin for a 0.15 m box) is about to be lost.
        slip_abort_yaw: The same for the box turning on the bumper.
        contact_gap_m: A pushed box without bumper contact and this far ahead of its attachment has left the
            bumper (a contact loss).
        retreat_m: How far the robot backs off along its last path before replanning.
        clearance_m: Gap to every box the robot needs before replanning (it backs off until it has it).
        settle_s: Longest wait for the boxes to come to rest before judging or replanning.
        rest_speed: Box speed (m/s, and rad/s for the spin) below which it is at rest.
        replan: Whether to replan when boxes drift.
        max_replans: Replans allowed per execution.
        planner: Planner used for replanning (a name of DESIGN 5.8 or a YAML file).
        replan_time_limit_s: Planning budget of each replan.
    """

    tracking: TrackerConfig = field(default_factory=TrackerConfig)
    drift_tol_xy: float = 0.015
    drift_tol_yaw: float = 0.10
    slip_abort_xy: float = 0.06
    slip_abort_yaw: float = 0.35
    contact_gap_m: float = 0.002
    retreat_m: float = 0.15
    clearance_m: float = 0.01
    settle_s: float = 2.0
    rest_speed: float = 1e-3
    replan: bool = True
    max_replans: int = 3
    planner: str = "boss"
    replan_time_limit_s: float = 120.0

    def __post_init__(self) -> None:
        positive = ("drift_tol_xy", "drift_tol_yaw", "slip_abort_xy", "slip_abort_yaw", "contact_gap_m", "retreat_m",
                    "clearance_m", "rest_speed", "replan_time_limit_s")  # fmt: skip
        for key in positive:
            if not getattr(self, key) > 0.0:
                raise ConfigError(f"expert: {key} must be > 0, got {getattr(self, key)!r}")
        if not self.settle_s >= 0.0:
            raise ConfigError(f"expert: settle_s must be >= 0, got {self.settle_s!r}")
        if self.max_replans < 0:
            raise ConfigError(f"expert: max_replans must be >= 0, got {self.max_replans!r}")


def load_expert_config(name_or_path: str | Path = "expert", **overrides: Any) -> ExpertConfig:
    """Load an :class:`ExpertConfig` from ``configs/agents/<name>.yaml`` or a YAML file, with key overrides.

    Raises:
        ConfigError: Missing file, unknown key, or a bad value (named).
    """
    return load_config(ExpertConfig, "agents", name_or_path, **overrides)


# --------------------------------------------------------------------------------------------------- reports


@dataclass(frozen=True)
class StepOutcome:
    """How one plan step went.

    Attributes:
        plan: Which plan the step belongs to (0: the given plan, k: the plan of the k-th replan).
        index: Index of the step in its plan.
        kind: ``transit``, ``push``, ``retreat`` (backing off before a replan; ``index`` is the step it backs
            off from) or ``return`` (driving back after a replan that found no plan, to carry on with the old one).
        object: Pushed box id (pushes), else ``""``.
        role: Push role, else ``""``.
        completed: Whether the robot reached the end of the step (a push ended early by slip is not).
        robot_error_xy: Distance of the rear axle from the step's final pose, metres.
        robot_error_yaw: Heading error there, radians (absolute).
        box_error_xy: Pushes: distance of the box from ``object_end``, metres; else 0.
        box_error_yaw: Pushes: orientation error modulo the box symmetry, radians; else 0.
        contact_losses: Pushes: times the box left the bumper.
        max_slip: Pushes: largest offset of the box across the bumper from the plan's attachment, metres.
        nudged: Boxes other than the pushed one that moved more than ``NUDGE_M`` during the step (touched by the
            robot's body or by the pushed box).
        time_s: Simulated time the step took, seconds.
        n_actions: Environment steps it took.
    """

    plan: int
    index: int
    kind: Literal["transit", "push", "retreat", "return"]
    object: str
    role: str
    completed: bool
    robot_error_xy: float
    robot_error_yaw: float
    box_error_xy: float
    box_error_yaw: float
    contact_losses: int
    max_slip: float
    nudged: tuple[str, ...]
    time_s: float
    n_actions: int


@dataclass(frozen=True)
class BoxOutcome:
    """Where one box ended and how its pushes went.

    Attributes:
        object: Box id.
        error_xy: Distance of the box centre from its goal at the end, metres.
        error_yaw: Orientation error modulo the box symmetry at the end, radians.
        at_goal: Whether both are within the goal tolerances.
        n_pushes: Pushes of this box executed (all plans).
        contact_losses: Times the box left the bumper during its pushes.
        max_slip: Largest offset of the box across the bumper from the plan's attachment, metres.
        push_time_s: Simulated time spent pushing it, seconds.
    """

    object: str
    error_xy: float
    error_yaw: float
    at_goal: bool
    n_pushes: int
    contact_losses: int
    max_slip: float
    push_time_s: float


@dataclass(frozen=True)
class Replan:
    """One replanning from the physical state.

    Attributes:
        after_plan: Plan whose execution triggered it.
        after_step: Step of that plan after which it happened (its number of steps: after the last).
        reason: What triggered it (which box drifted, by how much).
        success: Whether the planner found a plan.
        planner_reason: The planner's reason on failure, else ``""``.
        planning_time_s: Wall-clock planning time, seconds (not compared between reports).
        scenario: The physical state it planned from (goals of boxes already at them moved onto them).
        plan: The new plan (``None`` when the planner found none).
    """

    after_plan: int
    after_step: int
    reason: str
    success: bool
    planner_reason: str
    planning_time_s: float = field(compare=False)
    scenario: Scenario | None = field(default=None, compare=False, repr=False)
    plan: Plan | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class ExecutionReport:
    """The outcome of executing a plan in physics.

    Attributes:
        scenario: Scenario name.
        planner: Planner of the executed plan.
        success: Every box at its goal (DESIGN tolerances) at rest at the end.
        reason: Why the execution did not succeed (``""`` on success).
        end: What ended it early (``""`` when every plan ran to its end): ``robot_wall``, ``jam`` (the env's
            failure flags), ``time_limit`` (the env truncated), ``stalled`` (the tracker could not reach the end of
            a segment), ``drift`` (boxes off and no replan left or possible).
        boxes: Per box, in scenario order.
        steps: Every executed step, in order.
        replans: Every replan, in order.
        n_actions: Environment steps.
        sim_time_s: Simulated time, seconds.
        env_success: The environment's ``info["is_success"]`` after the last action.
        wall_time_s: Wall-clock time of the whole execution, replanning included (not compared between reports).
    """

    scenario: str
    planner: str
    success: bool
    reason: str
    end: EndReason
    boxes: tuple[BoxOutcome, ...]
    steps: tuple[StepOutcome, ...]
    replans: tuple[Replan, ...]
    n_actions: int
    sim_time_s: float
    env_success: bool
    wall_time_s: float = field(compare=False)

    @property
    def n_replans(self) -> int:
        """Number of replans."""
        return len(self.replans)

    @property
    def contact_losses(self) -> int:
        """Contact losses over all pushes."""
        return sum(b.contact_losses for b in self.boxes)

    @property
    def n_nudges(self) -> int:
        """Boxes nudged (moved without being pushed), summed over the steps."""
        return sum(len(s.nudged) for s in self.steps)

    @property
    def max_step_error_xy(self) -> float:
        """Largest distance of the robot from a completed step's final pose (tracking accuracy), metres."""
        return max((s.robot_error_xy for s in self.steps if s.completed), default=0.0)

    @property
    def max_step_error_yaw(self) -> float:
        """Largest heading error at a completed step's final pose, radians."""
        return max((s.robot_error_yaw for s in self.steps if s.completed), default=0.0)

    @property
    def mean_error_xy(self) -> float:
        """Mean final centre error over the boxes, metres."""
        return float(np.mean([b.error_xy for b in self.boxes])) if self.boxes else 0.0

    @property
    def mean_error_yaw(self) -> float:
        """Mean final orientation error over the boxes, radians."""
        return float(np.mean([b.error_yaw for b in self.boxes])) if self.boxes else 0.0

    @property
    def max_error_xy(self) -> float:
        """Largest final centre error, metres."""
        return max((b.error_xy for b in self.boxes), default=0.0)

    @property
    def max_error_yaw(self) -> float:
        """Largest final orientation error, radians."""
        return max((b.error_yaw for b in self.boxes), default=0.0)

    def summary(self) -> str:
        """A few lines for people: verdict, per-box errors, contact losses, times, replans."""
        n_ok = sum(b.at_goal for b in self.boxes)
        verdict = "succeeded" if self.success else f"failed: {self.reason}"
        lines = [
            f"{self.scenario}: executed {self.planner} plan in physics: {verdict}",
            f"  {n_ok}/{len(self.boxes)} boxes at their goals; error mean {self.mean_error_xy * 1000:.1f} mm /"
            f" {math.degrees(self.mean_error_yaw):.2f} deg, max {self.max_error_xy * 1000:.1f} mm /"
            f" {math.degrees(self.max_error_yaw):.2f} deg",
            f"  {self.sim_time_s:.1f} s simulated ({self.n_actions} actions), {self.wall_time_s:.1f} s wall clock;"
            f" {self.contact_losses} contact losses; {self.n_nudges} boxes nudged; {self.n_replans} replans",
        ]
        for r in self.replans:
            outcome = "replanned" if r.success else f"replanning failed: {r.planner_reason}"
            lines.append(f"  replan after step {r.after_step} of plan {r.after_plan}: {r.reason} ({outcome},"
                         f" {r.planning_time_s:.1f} s)")  # fmt: skip
        lines.append("  box   error mm  error deg  pushes  losses  slip mm  push s")
        for b in self.boxes:
            mark = "" if b.at_goal else "  off goal"
            lines.append(
                f"  {b.object:<5} {b.error_xy * 1000:8.1f}  {math.degrees(b.error_yaw):9.2f}  {b.n_pushes:6d}"
                f"  {b.contact_losses:6d}  {b.max_slip * 1000:7.1f}  {b.push_time_s:6.1f}{mark}"
            )
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------------- execution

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
        run = _Execution(the_env, scenario, cfg, observer)
        the_env.reset(seed=seed, options={"scenario": scenario})
        if observer is not None:
            observer(the_env)
        return run.execute(plan)
    finally:
        if own:
            the_env.close()


@dataclass
class _BoxTally:
    n_pushes: int = 0
    contact_losses: int = 0
    max_slip: float = 0.0
    push_time_s: float = 0.0


@dataclass
class _PlanStop:
    """Why :meth:`_Execution.run_plan` stopped: ``done``, ``drift``, ``slip``, ``ended`` (env), ``stalled``."""

    kind: Literal["done", "drift", "slip", "ended", "stalled"]
    why: str
    after: int
    last: Segment | None
    s_reached: float
    expected: FloatArray


@dataclass
class _Drive:
    """How driving one segment ended: ``done``, ``slip`` (push aborted), ``ended`` (env), ``stalled``."""

    status: Literal["done", "slip", "ended", "stalled"]
    s: float


class _PushWatch:
    """Watches the pushed box against the plan's rigid attachment during a push."""

    def __init__(self, world: PushWorld, box: int, attachment: FloatArray, symmetry: float) -> None:
        self.world = world
        self.box = box
        self.attachment = attachment
        self.symmetry = symmetry
        self.touched = False
        self.in_contact = False
        self.losses = 0
        self.max_slip = 0.0

    def observe(self, bumper_boxes: tuple[int, ...], cfg: ExpertConfig) -> bool:
        """Update from the last action; True when the box slipped beyond the abort limits."""
        rel = relative(self.world.robot_pose, self.world.box_poses()[self.box])
        touching = self.box in bumper_boxes
        # Off the bumper: no bumper contact and a visible gap (a box ahead by a fraction of a millimetre for a
        # moment while the car brakes is still pushed).
        off = not touching and float(rel[0] - self.attachment[0]) > cfg.contact_gap_m
        if touching:
            self.touched = True
        elif off and self.touched and self.in_contact:
            self.losses += 1
        self.in_contact = not off
        lateral = abs(float(rel[1] - self.attachment[1]))
        self.max_slip = max(self.max_slip, lateral)
        turned = float(angle_diff_mod(rel[2], self.attachment[2], self.symmetry))
        return lateral > cfg.slip_abort_xy or turned > cfg.slip_abort_yaw


class _Execution:
    """State of one execution (the loop of :func:`execute_plan`)."""

    def __init__(self, env: gym.Env[Any, Any], scenario: Scenario, cfg: ExpertConfig, observer: Observer | None):
        base = env.unwrapped
        if not isinstance(base, PushEnv):
            raise ConfigError(f"expert: needs a relopush/Push-v0 environment, got {type(base).__name__}")
        self.env = env
        self.base = base
        self.scenario = scenario
        self.cfg = cfg
        self.observer = observer
        self.spec = scenario.robot_spec
        self.dt = 1.0 / base.config.control_hz
        self.tol_xy = base.config.goal_tol_xy
        self.tol_yaw = base.config.goal_tol_yaw
        self.goals = scenario.goal_poses()
        self.symmetry = np.array([b.symmetry for b in scenario.objects])
        self.index = {b.id: i for i, b in enumerate(scenario.objects)}
        self.tallies = [_BoxTally() for _ in scenario.objects]
        self.steps: list[StepOutcome] = []
        self.replans: list[Replan] = []
        self.n_actions = 0
        self.end: EndReason = ""
        self.reason = ""
        self.env_success = False
        body = self.spec.footprint
        gap = 2.0 * cfg.clearance_m
        self.clear_rect = Rect(body.length + gap, body.width + gap, body.offset)

    @property
    def world(self) -> PushWorld:
        return self.base.world

    # ------------------------------------------------------------------ actions

    def act(self, speed: float, steer: float) -> bool:
        """One action; False when the episode has ended (failure or time limit)."""
        action = self.base.command_to_action(speed, steer)
        # Termination on success is not the end here: the last push is finished and the boxes settle first.
        _, _, _, truncated, info = self.env.step(action)
        self.n_actions += 1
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

    def at_rest(self) -> bool:
        """Whether every box moves slower than ``rest_speed`` (m/s and rad/s)."""
        v = self.world.box_velocities()
        return bool(
            np.all(np.hypot(v[:, 0], v[:, 1]) < self.cfg.rest_speed) and np.all(np.abs(v[:, 2]) < self.cfg.rest_speed)
        )

    def settle(self) -> bool:
        """Hold still until every box is at rest (at most ``settle_s``); False when the episode ended."""
        for _ in range(math.ceil(self.cfg.settle_s / self.dt)):
            if self.at_rest():
                return True
            if not self.act(0.0, 0.0):
                return False
        return True

    def drive(self, segment: Segment, speed: float, steer_limit: float, watch: _PushWatch | None) -> _Drive:
        """Track one segment to its end (or until the push slips, the episode ends, or the step bound)."""
        tracker = PathTracker(segment, self.cfg.tracking, self.spec.wheelbase, speed, steer_limit, self.dt)
        for _ in range(tracker.max_steps):
            cmd = tracker.command(self.world.robot_pose)
            if cmd.done:
                return _Drive("done", segment.length - cmd.remaining)
            if not self.act(cmd.speed, cmd.steer):
                return _Drive("ended", segment.length - cmd.remaining)
            if watch is not None:
                report = self.base.last_report
                if watch.observe(report.contacts.bumper_box if report is not None else (), self.cfg):
                    s, _, _ = tracker.errors(self.world.robot_pose)
                    return _Drive("slip", s)
        s, _, _ = tracker.errors(self.world.robot_pose)
        return _Drive("stalled", s)

    # ------------------------------------------------------------------ steps

    def run_step(self, plan_no: int, index: int, step: TransitStep | PushStep) -> tuple[_Drive, Segment | None]:
        """Drive one step; returns how it ended and the last segment driven (for backing off)."""
        t0, n0 = self.world.time, self.n_actions
        before = self.world.box_poses()
        spec = self.spec
        last: Segment | None = None
        result = _Drive("done", 0.0)
        watch: _PushWatch | None = None
        if isinstance(step, TransitStep):
            for seg in split_at_cusps(step.path):
                last = seg
                speed = spec.speed_forward if seg.gear > 0 else spec.speed_reverse
                result = self.drive(seg, speed, spec.steer_limit_free, None)
                if result.status != "done":
                    break
        else:
            last = push_segment(step.path)
            box = self.index[step.object]
            attachment = relative(step.path[0], np.asarray(step.object_start))
            watch = _PushWatch(self.world, box, attachment, float(self.symmetry[box]))
            if last is not None:
                result = self.drive(last, spec.speed_push, spec.steer_limit_push, watch)
        robot = self.world.robot_pose
        end = np.asarray(step.path[-1, :3])
        box_xy = box_yaw = 0.0
        if isinstance(step, PushStep) and watch is not None:
            b = self.index[step.object]
            actual = self.world.box_poses()[b]
            target = np.asarray(step.object_end)
            box_xy = float(np.hypot(*(actual[:2] - target[:2])))
            box_yaw = float(angle_diff_mod(actual[2], target[2], self.symmetry[b]))
            tally = self.tallies[b]
            tally.n_pushes += 1
            tally.contact_losses += watch.losses
            tally.max_slip = max(tally.max_slip, watch.max_slip)
            tally.push_time_s += self.world.time - t0
        self.steps.append(
            StepOutcome(
                plan=plan_no,
                index=index,
                kind=step.kind,
                object=step.object if isinstance(step, PushStep) else "",
                role=step.role if isinstance(step, PushStep) else "",
                completed=result.status == "done",
                robot_error_xy=float(np.hypot(*(robot[:2] - end[:2]))),
                robot_error_yaw=abs(float(wrap_angle(robot[2] - end[2]))),
                box_error_xy=box_xy,
                box_error_yaw=box_yaw,
                contact_losses=watch.losses if watch is not None else 0,
                max_slip=watch.max_slip if watch is not None else 0.0,
                nudged=self.nudged(before, watch.box if watch is not None else -1),
                time_s=self.world.time - t0,
                n_actions=self.n_actions - n0,
            )
        )
        return result, last

    def nudged(self, before: FloatArray, pushed: int) -> tuple[str, ...]:
        """Ids of the boxes (other than ``pushed``) that moved more than ``NUDGE_M`` since ``before``."""
        moved = np.hypot(*(self.world.box_poses()[:, :2] - before[:, :2]).T) > NUDGE_M
        return tuple(b.id for i, b in enumerate(self.scenario.objects) if moved[i] and i != pushed)

    def drifted(self, expected: FloatArray) -> str:
        """Which boxes are not where the plan expects them ("" when all are)."""
        poses = self.world.box_poses()
        out = []
        for i, box in enumerate(self.scenario.objects):
            if bool(at_goal(expected[i], self.goals[i], self.symmetry[i], self.tol_xy, self._tol_yaw)):
                if not bool(at_goal(poses[i], self.goals[i], self.symmetry[i], self.tol_xy, self._tol_yaw)):
                    dxy = float(np.hypot(*(poses[i, :2] - self.goals[i, :2])))
                    dyaw = float(angle_diff_mod(poses[i, 2], self.goals[i, 2], self.symmetry[i]))
                    out.append(f"{box.id} off its goal by {dxy * 1000:.0f} mm / {math.degrees(dyaw):.1f} deg")
                continue
            dxy = float(np.hypot(*(poses[i, :2] - expected[i, :2])))
            dyaw = float(angle_diff_mod(poses[i, 2], expected[i, 2], self.symmetry[i]))
            if dxy > self.cfg.drift_tol_xy or dyaw > self.cfg.drift_tol_yaw:
                out.append(f"{box.id} {dxy * 1000:.0f} mm / {math.degrees(dyaw):.1f} deg from the plan")
        return ", ".join(out)

    @property
    def _tol_yaw(self) -> float:
        return self.tol_yaw if self.tol_yaw is not None else math.inf

    # ------------------------------------------------------------------ replanning

    def touching(self) -> bool:
        """Whether the robot is within ``clearance_m`` of a box."""
        corners = self.clear_rect.corners(self.world.robot_pose)
        sizes = self.scenario.box_sizes()
        poses = self.world.box_poses()
        for pose, size in zip(poses, sizes, strict=True):
            box = Rect(float(size[0]), float(size[1])).corners(pose)
            if float(overlap_depth(corners, box)) > 0.0:
                return True
        return False

    def drive_extra(self, kind: Literal["retreat", "return"], plan_no: int, index: int, seg: Segment) -> bool:
        """Drive a segment that is not a plan step (backing off, coming back); False when the episode ended."""
        t0, n0 = self.world.time, self.n_actions
        before = self.world.box_poses()
        speed = self.spec.speed_forward if seg.gear > 0 else self.spec.speed_reverse
        result = self.drive(seg, speed, self.spec.steer_limit_free, None)
        robot = self.world.robot_pose
        self.steps.append(
            StepOutcome(plan_no, index, kind, "", "", result.status == "done",
                        float(np.hypot(*(robot[:2] - seg.end[:2]))), abs(float(wrap_angle(robot[2] - seg.end[2]))),
                        0.0, 0.0, 0, 0.0, self.nudged(before, -1), self.world.time - t0, self.n_actions - n0)
        )  # fmt: skip
        return result.status != "ended"

    def back_off(self, plan_no: int, index: int, stop: _PlanStop) -> tuple[bool, Segment | None]:
        """Back off along the last driven segment when touching a box.

        Returns:
            False when the episode ended, and the segment driven back (``None`` if the robot did not move).
        """
        if stop.last is None or not self.touching():
            return True, None
        tail = stop.last.tail(stop.s_reached, self.cfg.retreat_m)
        if tail is None:
            return True, None
        seg = tail.reversed()
        return self.drive_extra("retreat", plan_no, index, seg), seg

    def planning_scenario(self, k: int) -> Scenario:
        """The physical state as a scenario; boxes within the goal tolerances get their pose as goal."""
        current = self.world.to_scenario(name=f"{self.scenario.name}@replan{k}")
        poses = current.box_poses()
        placed = at_goal(poses, self.goals, self.symmetry, self.tol_xy, self._tol_yaw)
        goals = tuple(Goal(g.object, current.objects[i].pose) if placed[i] else g for i, g in enumerate(current.goals))
        adjusted = replace(current, goals=goals)
        # A goal moved onto a box's actual pose may touch a neighbouring goal; keep the nominal goals then.
        return adjusted if adjusted.is_valid else current

    @property
    def may_replan(self) -> bool:
        """Whether a replan is still allowed (otherwise the current plan runs open loop to its end)."""
        return self.cfg.replan and len(self.replans) < self.cfg.max_replans

    def no_replan_left(self, where: str, why: str) -> None:
        self.end = "drift"
        if not self.cfg.replan:
            self.reason = f"{where}: {why} (replanning disabled)"
        else:
            self.reason = f"{where}: {why} (no replan left after {self.cfg.max_replans})"

    def replan(self, plan_no: int, after_step: int, why: str) -> Plan | None:
        """A new plan from the physical state at rest, or None (the reason is in the last :class:`Replan`)."""
        from planner.baselines import plan as run_planner

        scenario = self.planning_scenario(len(self.replans) + 1)
        t0 = time.perf_counter()
        problems = scenario.problems()
        if problems:
            result = None
            planner_reason = "the physical state is not a valid scenario: " + "; ".join(problems)
        else:
            result = run_planner(scenario, self.cfg.planner, self.cfg.replan_time_limit_s)
            planner_reason = "" if result.success else str(result.reason)
        ok = result is not None and result.success
        elapsed = time.perf_counter() - t0
        kept = result if ok else None
        self.replans.append(Replan(plan_no, after_step, why, ok, planner_reason, elapsed, scenario, kept))
        return kept

    # ------------------------------------------------------------------ the loop

    def run_plan(self, plan: Plan, plan_no: int, start: int, expected: FloatArray, checks: bool) -> _PlanStop:
        """Run the steps of a plan from ``start``; stop at the end, at a slip, or (with ``checks``) at a drift."""
        expected = np.array(expected)
        last: Segment | None = None
        for i in range(start, len(plan.steps)):
            step = plan.steps[i]
            result, last = self.run_step(plan_no, i, step)
            if result.status in ("ended", "stalled"):
                return _PlanStop(result.status, "", i, last, result.s, expected)
            if isinstance(step, PushStep):
                expected[self.index[step.object]] = step.object_end
                if result.status == "slip":
                    return _PlanStop("slip", f"{step.object} slid off the bumper", i, last, result.s, expected)
            why = self.drifted(expected) if checks else ""
            if why:
                return _PlanStop("drift", why, i, last, result.s, expected)
        return _PlanStop("done", "", len(plan.steps), last, last.length if last is not None else 0.0, expected)

    def execute(self, plan: Plan) -> ExecutionReport:
        """Run the plan, replanning on drift (module docstring), and report."""
        wall0 = time.perf_counter()
        current, plan_no, start, checks = plan, 0, 0, self.may_replan
        expected = self.scenario.box_poses()
        while True:
            stop = self.run_plan(current, plan_no, start, expected, checks)
            expected = stop.expected
            if stop.kind == "stalled":
                self.end = "stalled"
                self.reason = f"step {stop.after} of plan {plan_no}: tracking stalled before its end"
            if stop.kind in ("ended", "stalled"):
                return self.report(plan, wall0)
            where = f"{'in' if stop.kind == 'slip' else 'after'} step {stop.after} of plan {plan_no}"
            why = stop.why
            if stop.kind == "done":
                if not self.settle():
                    return self.report(plan, wall0)
                why = self.drifted(self.goals)
                if not why:
                    return self.report(plan, wall0)
                where = f"after plan {plan_no}"
            if not self.may_replan:
                self.no_replan_left(where, why)
                return self.report(plan, wall0)
            ok, retreat = self.back_off(plan_no, stop.after, stop)
            if not ok or not self.settle():
                return self.report(plan, wall0)
            new_plan = self.replan(plan_no, stop.after, why)
            if new_plan is not None:
                current, plan_no, start, checks = new_plan, plan_no + 1, 0, self.may_replan
                expected = self.world.box_poses()
                continue
            if stop.kind == "drift" and stop.after + 1 < len(current.steps):
                # No new plan: come back and carry on with the rest of this one without drift checks; the goals
                # are checked at its end, where a replan has fewer boxes left to deliver.
                if retreat is not None and not self.drive_extra("return", plan_no, stop.after, retreat.reversed()):
                    return self.report(plan, wall0)
                start, checks = stop.after + 1, False
                continue
            self.end = "drift"
            self.reason = f"{where}: {why}; replanning failed: {self.replans[-1].planner_reason}"
            return self.report(plan, wall0)

    def report(self, plan: Plan, wall0: float) -> ExecutionReport:
        poses = self.world.box_poses()
        ok = at_goal(poses, self.goals, self.symmetry, self.tol_xy, self._tol_yaw)
        boxes = []
        for i, box in enumerate(self.scenario.objects):
            t = self.tallies[i]
            boxes.append(
                BoxOutcome(
                    object=box.id,
                    error_xy=float(np.hypot(*(poses[i, :2] - self.goals[i, :2]))),
                    error_yaw=float(angle_diff_mod(poses[i, 2], self.goals[i, 2], self.symmetry[i])),
                    at_goal=bool(ok[i]),
                    n_pushes=t.n_pushes,
                    contact_losses=t.contact_losses,
                    max_slip=t.max_slip,
                    push_time_s=t.push_time_s,
                )
            )
        success = bool(ok.all()) and not self.end
        if not success and not self.reason:
            self.reason = "boxes off their goals: " + self.drifted(self.goals)
        return ExecutionReport(
            scenario=self.scenario.name,
            planner=plan.planner,
            success=success,
            reason=self.reason,
            end=self.end,
            boxes=tuple(boxes),
            steps=tuple(self.steps),
            replans=tuple(self.replans),
            n_actions=self.n_actions,
            sim_time_s=self.world.time,
            env_success=self.env_success,
            wall_time_s=time.perf_counter() - wall0,
        )
