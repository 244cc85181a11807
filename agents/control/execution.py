"""The engine of the expert: one execution of a plan in ``relopush/Push-v0``, as a stream of commands.

How the expert drives, watches pushes, checks drift, backs off and replans is told in :mod:`agents.control.expert`; this
module is the machinery, one job per part:

* :class:`_Motion` turns tracker commands into normalised actions, drives one segment, waits for rest;
* :class:`_PushWatch` watches a pushed box against the plan's rigid attachment;
* :class:`_DriftCheck` compares the boxes with where a plan expects them and with their goals;
* :class:`_Retreat` finds the way back from the boxes before a replan;
* :class:`_Replanner` replans from the physical state;
* :class:`_Ledger` keeps the step outcomes and box tallies and writes the
  :class:`~agents.control.reports.ExecutionReport`;
* :class:`Execution` is the loop over plan steps that ties them together.

The engine never steps the environment itself: :meth:`Execution.run` is a generator that yields one
:class:`Command` per action and is sent back, after the caller applied it, ``True`` when the episode goes on or
``False`` when it ended (the execution then records the step it was in and returns). It reads the state it
needs from ``env.unwrapped.world`` (poses, velocities) and ``env.unwrapped.last_report`` (bumper contacts), so
the same engine serves :func:`agents.control.expert.execute_plan` (which steps the env) and
:class:`agents.control.expert.ExpertPolicy` (whose caller does).
"""

from __future__ import annotations

import math
import time
from collections.abc import Generator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from agents.control.reports import BoxOutcome, EndReason, ExecutionReport, Replan, StepOutcome
from agents.control.tracking import PathTracker, Segment, TrackerConfig, push_segment, split_at_cusps
from planner.plans import Plan, PushStep, TransitStep
from relopush_env.config import check_fields, check_range, load_config
from relopush_env.envs.goals import encode_goals, slots_at_goal
from relopush_env.envs.push import PushEnv
from relopush_env.errors import ConfigError
from relopush_env.geometry import BoolArray, FloatArray, Rect, angle_diff_mod, overlap_depth, relative, wrap_angle
from relopush_env.robot import RobotSpec
from relopush_env.scenario import Goal, Scenario, at_goal
from relopush_env.sim import PushWorld

#: A box that moved more than this (metres) during a step it was not pushed in was nudged.
NUDGE_M = 0.001

#: What an action is for: the plan step's kind (``transit``) or push role, or one of the expert's own
#: manoeuvres: ``retreat`` (backing off before a replan), ``return`` (driving back after a replan that found
#: nothing) and ``settle`` (holding still until the boxes are at rest).
Role = Literal["transit", "delivery", "prerelocation", "relocation", "retreat", "return", "settle"]

T = TypeVar("T")
#: The protocol of the engine: it yields commands and is sent whether the episode goes on; returns ``T``.
Commands = Generator["Command", bool, T]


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
        check_fields(self, "expert", positive, 0.0, open_low=True)
        check_range("expert", "settle_s", self.settle_s, 0.0)
        check_range("expert", "max_replans", self.max_replans, 0, integer=True)


def load_expert_config(name_or_path: str | Path = "expert", **overrides: Any) -> ExpertConfig:
    """Load an :class:`ExpertConfig` from ``configs/agents/<name>.yaml`` or a YAML file, with key overrides.

    Raises:
        ConfigError: Missing file, unknown key, or a bad value (named).
    """
    return load_config(ExpertConfig, "agents", name_or_path, **overrides)


@dataclass(frozen=True)
class Command:
    """One action the execution asks for, and what it is for.

    Attributes:
        action: The normalised action ``(a_speed, a_steer)``, float32 ``(2,)`` (``PushEnv.command_to_action``).
        plan: The plan it executes (0: the given plan, k: the plan of the k-th replan).
        step: Index of the plan step it belongs to; for ``retreat``, ``return`` and a ``settle`` before a
            replan the step it backs off from, for the ``settle`` after a plan the number of its steps.
        role: What it is for (:data:`Role`).
    """

    action: FloatArray
    plan: int
    step: int
    role: Role


@dataclass(frozen=True)
class _Label:
    """The ``plan``, ``step`` and ``role`` of the commands of one manoeuvre."""

    plan: int
    step: int
    role: Role


@dataclass
class _Drive:
    """How driving one segment ended: ``done``, ``slip`` (push aborted), ``ended`` (env), ``stalled``."""

    status: Literal["done", "slip", "ended", "stalled"]
    s: float


@dataclass
class _PlanStop:
    """Why :meth:`Execution._run_plan` stopped: ``done``, ``drift``, ``slip``, ``ended`` (env), ``stalled``."""

    kind: Literal["done", "drift", "slip", "ended", "stalled"]
    why: str
    after: int
    last: Segment | None
    s_reached: float
    expected: FloatArray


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


class _Motion:
    """Turns tracker commands into actions: drives one segment, holds still until the boxes are at rest."""

    def __init__(self, base: PushEnv, spec: RobotSpec, cfg: ExpertConfig) -> None:
        self.base = base
        self.spec = spec
        self.cfg = cfg
        self.dt = 1.0 / base.config.control_hz
        self.n_actions = 0

    @property
    def world(self) -> PushWorld:
        return self.base.world

    def act(self, speed: float, steer: float, label: _Label) -> Commands[bool]:
        """Ask for one action; returns whether the episode goes on."""
        going_on = yield Command(self.base.command_to_action(speed, steer), label.plan, label.step, label.role)
        self.n_actions += 1
        return going_on

    def drive(
        self, segment: Segment, speed: float, steer_limit: float, watch: _PushWatch | None, label: _Label
    ) -> Commands[_Drive]:
        """Track one segment to its end (or until the push slips, the episode ends, or the step bound)."""
        tracker = PathTracker(segment, self.cfg.tracking, self.spec.wheelbase, speed, steer_limit, self.dt)
        for _ in range(tracker.max_steps):
            cmd = tracker.command(self.world.robot_pose)
            if cmd.done:
                return _Drive("done", segment.length - cmd.remaining)
            if not (yield from self.act(cmd.speed, cmd.steer, label)):
                return _Drive("ended", segment.length - cmd.remaining)
            if watch is not None:
                report = self.base.last_report
                if watch.observe(report.contacts.bumper_box if report is not None else (), self.cfg):
                    s, _, _ = tracker.errors(self.world.robot_pose)
                    return _Drive("slip", s)
        s, _, _ = tracker.errors(self.world.robot_pose)
        return _Drive("stalled", s)

    def drive_free(self, segment: Segment, label: _Label) -> Commands[_Drive]:
        """Drive a segment without a box (a transit piece, a retreat) at the speed of its gear."""
        speed = self.spec.speed_forward if segment.gear > 0 else self.spec.speed_reverse
        return (yield from self.drive(segment, speed, self.spec.steer_limit_free, None, label))

    def at_rest(self) -> bool:
        """Whether every box moves slower than ``rest_speed`` (m/s and rad/s)."""
        v = self.world.box_velocities()
        return bool(
            np.all(np.hypot(v[:, 0], v[:, 1]) < self.cfg.rest_speed) and np.all(np.abs(v[:, 2]) < self.cfg.rest_speed)
        )

    def settle(self, label: _Label) -> Commands[bool]:
        """Hold still until every box is at rest (at most ``settle_s``); False when the episode ended."""
        for _ in range(math.ceil(self.cfg.settle_s / self.dt)):
            if self.at_rest():
                return True
            if not (yield from self.act(0.0, 0.0, label)):
                return False
        return True


class _DriftCheck:
    """Compares the boxes with where a plan expects them and with their goals (DESIGN tolerances)."""

    def __init__(self, scenario: Scenario, cfg: ExpertConfig, tol_xy: float, tol_yaw: float | None) -> None:
        self.ids = scenario.ids
        self.goals = scenario.goal_poses()
        self.symmetry = np.array([b.symmetry for b in scenario.objects])
        self.cfg = cfg
        self.tol_xy = tol_xy
        self.tol_yaw = tol_yaw if tol_yaw is not None else math.inf

    def placed(self, poses: FloatArray) -> BoolArray:
        """Which of the box poses ``(n, 3)`` are at their goals."""
        return at_goal(poses, self.goals, self.symmetry, self.tol_xy, self.tol_yaw)

    def env_placed(self, poses: FloatArray) -> BoolArray:
        """Which boxes the environment counts as at their goals: the same test on its float32 goal vectors.

        The report judges success with it, so that it agrees with the environment's ``is_success`` even for a
        box on the edge of a tolerance.
        """
        n = len(self.ids)
        achieved = encode_goals(poses, self.symmetry, n).astype(np.float32)
        desired = encode_goals(self.goals, self.symmetry, n).astype(np.float32)
        tol_yaw = self.tol_yaw if math.isfinite(self.tol_yaw) else None
        return np.asarray(slots_at_goal(achieved, desired, self.tol_xy, tol_yaw) > 0.5)

    def goal_errors(self, poses: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Centre distances (metres) and orientation errors modulo the symmetry (radians) from the goals."""
        dxy = np.hypot(*(poses[:, :2] - self.goals[:, :2]).T)
        dyaw = np.asarray(angle_diff_mod(poses[:, 2], self.goals[:, 2], self.symmetry), dtype=float)
        return dxy, dyaw

    def drifted(self, poses: FloatArray, expected: FloatArray) -> str:
        """Which boxes are not where the plan expects them ("" when all are).

        A box the plan has delivered (expected at its goal) must still be at its goal; any other box within
        ``drift_tol_xy`` / ``drift_tol_yaw`` of its expected pose.
        """
        out = []
        expected_placed = self.placed(expected)
        placed = self.placed(poses)
        dxy, dyaw = self.goal_errors(poses)
        for i, oid in enumerate(self.ids):
            if bool(expected_placed[i]):
                if not bool(placed[i]):
                    out.append(f"{oid} off its goal by {dxy[i] * 1000:.0f} mm / {math.degrees(dyaw[i]):.1f} deg")
                continue
            exy = float(np.hypot(*(poses[i, :2] - expected[i, :2])))
            eyaw = float(angle_diff_mod(poses[i, 2], expected[i, 2], self.symmetry[i]))
            if exy > self.cfg.drift_tol_xy or eyaw > self.cfg.drift_tol_yaw:
                out.append(f"{oid} {exy * 1000:.0f} mm / {math.degrees(eyaw):.1f} deg from the plan")
        return ", ".join(out)

    def nudged(self, before: FloatArray, after: FloatArray, pushed: int) -> tuple[str, ...]:
        """Ids of the boxes (other than index ``pushed``) that moved more than ``NUDGE_M`` from ``before``."""
        moved = np.hypot(*(after[:, :2] - before[:, :2]).T) > NUDGE_M
        return tuple(oid for i, oid in enumerate(self.ids) if moved[i] and i != pushed)


class _Retreat:
    """The way back from the boxes before a replan: along the last driven path, while the robot touches a box."""

    def __init__(self, scenario: Scenario, cfg: ExpertConfig) -> None:
        body = scenario.robot_spec.footprint
        gap = 2.0 * cfg.clearance_m
        self.clear_rect = Rect(body.length + gap, body.width + gap, body.offset)
        self.sizes = scenario.box_sizes()
        self.distance = cfg.retreat_m

    def touching(self, world: PushWorld) -> bool:
        """Whether the robot is within ``clearance_m`` of a box."""
        corners = self.clear_rect.corners(world.robot_pose)
        for pose, size in zip(world.box_poses(), self.sizes, strict=True):
            box = Rect(float(size[0]), float(size[1])).corners(pose)
            if float(overlap_depth(corners, box)) > 0.0:
                return True
        return False

    def path(self, world: PushWorld, last: Segment | None, s_reached: float) -> Segment | None:
        """The last ``retreat_m`` driven on ``last`` (up to ``s_reached``) backwards, or None when clear already."""
        if last is None or not self.touching(world):
            return None
        tail = last.tail(s_reached, self.distance)
        return tail.reversed() if tail is not None else None


class _Replanner:
    """Replans from the physical state at rest, at most ``max_replans`` times (``replan: false``: never)."""

    def __init__(self, scenario: Scenario, cfg: ExpertConfig, check: _DriftCheck) -> None:
        self.name = scenario.name
        self.cfg = cfg
        self.check = check
        self.replans: list[Replan] = []

    @property
    def may_replan(self) -> bool:
        """Whether a replan is still allowed (otherwise the current plan runs open loop to its end)."""
        return self.cfg.replan and len(self.replans) < self.cfg.max_replans

    def none_left(self, where: str, why: str) -> str:
        """The reason of an execution that needs a replan it may not make."""
        if not self.cfg.replan:
            return f"{where}: {why} (replanning disabled)"
        return f"{where}: {why} (no replan left after {self.cfg.max_replans})"

    def planning_scenario(self, world: PushWorld, k: int) -> Scenario:
        """The physical state as the scenario of replan ``k`` (:meth:`physical_scenario`)."""
        return self.physical_scenario(world, f"{self.name}@replan{k}")

    def physical_scenario(self, world: PushWorld, name: str) -> Scenario:
        """The physical state as a scenario; boxes within the goal tolerances get their pose as goal."""
        current = world.to_scenario(name=name)
        placed = self.check.placed(current.box_poses())
        goals = tuple(Goal(g.object, current.objects[i].pose) if placed[i] else g for i, g in enumerate(current.goals))
        adjusted = replace(current, goals=goals)
        # A goal moved onto a box's actual pose may touch a neighbouring goal; keep the nominal goals then.
        return adjusted if adjusted.is_valid else current

    def replan(self, world: PushWorld, plan_no: int, after_step: int, why: str) -> Plan | None:
        """A new plan from the physical state, or None (the reason is in the last :class:`Replan`)."""
        from planner.registry import plan as run_planner

        scenario = self.planning_scenario(world, len(self.replans) + 1)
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


@dataclass(frozen=True)
class _Totals:
    """Counts of a whole execution: actions, simulated seconds, the env's last success flag, wall seconds."""

    n_actions: int
    sim_time_s: float
    env_success: bool
    wall_time_s: float


@dataclass
class _BoxTally:
    n_pushes: int = 0
    contact_losses: int = 0
    max_slip: float = 0.0
    push_time_s: float = 0.0


class _Ledger:
    """The step outcomes and per-box tallies of an execution, and its report."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario.name
        self.ids = scenario.ids
        self.tallies = [_BoxTally() for _ in scenario.objects]
        self.steps: list[StepOutcome] = []

    def add_push(self, box: int, watch: _PushWatch, time_s: float) -> None:
        """Count one push of box ``box`` (index) that took ``time_s`` simulated seconds."""
        tally = self.tallies[box]
        tally.n_pushes += 1
        tally.contact_losses += watch.losses
        tally.max_slip = max(tally.max_slip, watch.max_slip)
        tally.push_time_s += time_s

    def report(
        self,
        planner: str,
        check: _DriftCheck,
        poses: FloatArray,
        replans: list[Replan],
        end: EndReason,
        reason: str,
        totals: _Totals,
    ) -> ExecutionReport:
        """The report from the final box poses ``(n, 3)``, the replans, what ended the execution and why."""
        ok = check.env_placed(poses)
        dxy, dyaw = check.goal_errors(poses)
        boxes = tuple(
            BoxOutcome(
                oid, float(dxy[i]), float(dyaw[i]), bool(ok[i]), t.n_pushes, t.contact_losses, t.max_slip, t.push_time_s
            )
            for i, (oid, t) in enumerate(zip(self.ids, self.tallies, strict=True))
        )
        success = bool(ok.all()) and end in ("", "success")
        if not success and not reason:
            reason = "boxes off their goals: " + check.drifted(poses, check.goals)
        return ExecutionReport(
            scenario=self.scenario,
            planner=planner,
            success=success,
            reason=reason,
            end=end,
            boxes=boxes,
            steps=tuple(self.steps),
            replans=tuple(replans),
            n_actions=totals.n_actions,
            sim_time_s=totals.sim_time_s,
            env_success=totals.env_success,
            wall_time_s=totals.wall_time_s,
        )


class Execution:
    """The loop of one execution: the steps of a plan, drift checks, retreat, replanning (:mod:`agents.control.expert`).

    Args:
        base: The unwrapped push environment, reset to the scenario's start.
        scenario: The scenario the plan solves.
        cfg: Expert settings.

    Raises:
        ConfigError: ``base`` is not a ``relopush/Push-v0`` environment.
    """

    def __init__(self, base: Any, scenario: Scenario, cfg: ExpertConfig) -> None:
        if not isinstance(base, PushEnv):
            raise ConfigError(f"expert: needs a relopush/Push-v0 environment, got {type(base).__name__}")
        self.base = base
        self.scenario = scenario
        self.cfg = cfg
        self.spec = scenario.robot_spec
        self.index = {b.id: i for i, b in enumerate(scenario.objects)}
        self.motion = _Motion(base, self.spec, cfg)
        self.check = _DriftCheck(scenario, cfg, base.config.goal_tol_xy, base.config.goal_tol_yaw)
        self.retreat = _Retreat(scenario, cfg)
        self.replanner = _Replanner(scenario, cfg, self.check)
        self.ledger = _Ledger(scenario)
        self.end: EndReason = ""
        self.reason = ""

    @property
    def world(self) -> PushWorld:
        """The push world of the episode."""
        return self.base.world

    # ------------------------------------------------------------------ steps

    def _run_step(
        self, plan_no: int, index: int, step: TransitStep | PushStep
    ) -> Commands[tuple[_Drive, Segment | None]]:
        """Drive one step; returns how it ended and the last segment driven (for backing off)."""
        world = self.world
        t0, n0 = world.time, self.motion.n_actions
        before = world.box_poses()
        last: Segment | None = None
        result = _Drive("done", 0.0)
        watch: _PushWatch | None = None
        if isinstance(step, TransitStep):
            label = _Label(plan_no, index, "transit")
            for seg in split_at_cusps(step.path):
                last = seg
                result = yield from self.motion.drive_free(seg, label)
                if result.status != "done":
                    break
        else:
            last = push_segment(step.path)
            box = self.index[step.object]
            attachment = relative(step.path[0], np.asarray(step.object_start))
            watch = _PushWatch(world, box, attachment, float(self.check.symmetry[box]))
            if last is not None:
                label = _Label(plan_no, index, step.role)
                speed, limit = self.spec.speed_push, self.spec.steer_limit_push
                result = yield from self.motion.drive(last, speed, limit, watch, label)
        robot = world.robot_pose
        end = np.asarray(step.path[-1, :3])
        box_xy = box_yaw = 0.0
        if isinstance(step, PushStep) and watch is not None:
            b = self.index[step.object]
            actual = world.box_poses()[b]
            target = np.asarray(step.object_end)
            box_xy = float(np.hypot(*(actual[:2] - target[:2])))
            box_yaw = float(angle_diff_mod(actual[2], target[2], self.check.symmetry[b]))
            self.ledger.add_push(b, watch, world.time - t0)
        self.ledger.steps.append(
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
                nudged=self.check.nudged(before, world.box_poses(), watch.box if watch is not None else -1),
                time_s=world.time - t0,
                n_actions=self.motion.n_actions - n0,
            )
        )
        return result, last

    def _drive_extra(
        self, kind: Literal["retreat", "return"], plan_no: int, index: int, seg: Segment
    ) -> Commands[bool]:
        """Drive a segment that is not a plan step (backing off, coming back); False when the episode ended."""
        world = self.world
        t0, n0 = world.time, self.motion.n_actions
        before = world.box_poses()
        result = yield from self.motion.drive_free(seg, _Label(plan_no, index, kind))
        robot = world.robot_pose
        self.ledger.steps.append(
            StepOutcome(plan_no, index, kind, "", "", result.status == "done",
                        float(np.hypot(*(robot[:2] - seg.end[:2]))), abs(float(wrap_angle(robot[2] - seg.end[2]))),
                        0.0, 0.0, 0, 0.0, self.check.nudged(before, world.box_poses(), -1), world.time - t0,
                        self.motion.n_actions - n0)
        )  # fmt: skip
        return result.status != "ended"

    def _run_plan(
        self, plan: Plan, plan_no: int, start: int, expected: FloatArray, checks: bool
    ) -> Commands[_PlanStop]:
        """Run the steps of a plan from ``start``; stop at the end, at a slip, or (with ``checks``) at a drift."""
        expected = np.array(expected)
        last: Segment | None = None
        for i in range(start, len(plan.steps)):
            step = plan.steps[i]
            result, last = yield from self._run_step(plan_no, i, step)
            if result.status in ("ended", "stalled"):
                return _PlanStop(result.status, "", i, last, result.s, expected)
            if isinstance(step, PushStep):
                expected[self.index[step.object]] = step.object_end
                if result.status == "slip":
                    return _PlanStop("slip", f"{step.object} slid off the bumper", i, last, result.s, expected)
            why = self.check.drifted(self.world.box_poses(), expected) if checks else ""
            if why:
                return _PlanStop("drift", why, i, last, result.s, expected)
        return _PlanStop("done", "", len(plan.steps), last, last.length if last is not None else 0.0, expected)

    # ------------------------------------------------------------------ the loop

    def run(self, plan: Plan) -> Commands[None]:
        """Execute the plan, replanning on drift (:mod:`agents.control.expert`); the outcome is in :meth:`report`."""
        current, plan_no, start, checks = plan, 0, 0, self.replanner.may_replan
        expected = self.scenario.box_poses()
        while True:
            stop = yield from self._run_plan(current, plan_no, start, expected, checks)
            expected = stop.expected
            if stop.kind == "stalled":
                self.end = "stalled"
                self.reason = f"step {stop.after} of plan {plan_no}: tracking stalled before its end"
            if stop.kind in ("ended", "stalled"):
                return
            where = f"{'in' if stop.kind == 'slip' else 'after'} step {stop.after} of plan {plan_no}"
            why = stop.why
            if stop.kind == "done":
                if not (yield from self.motion.settle(_Label(plan_no, stop.after, "settle"))):
                    return
                why = self.check.drifted(self.world.box_poses(), self.check.goals)
                if not why:
                    return
                where = f"after plan {plan_no}"
            if not self.replanner.may_replan:
                self.end = "drift"
                self.reason = self.replanner.none_left(where, why)
                return
            retreat = self.retreat.path(self.world, stop.last, stop.s_reached)
            if retreat is not None and not (yield from self._drive_extra("retreat", plan_no, stop.after, retreat)):
                return
            if not (yield from self.motion.settle(_Label(plan_no, stop.after, "settle"))):
                return
            new_plan = self.replanner.replan(self.world, plan_no, stop.after, why)
            if new_plan is not None:
                current, plan_no, start, checks = new_plan, plan_no + 1, 0, self.replanner.may_replan
                expected = self.world.box_poses()
                continue
            if stop.kind == "drift" and stop.after + 1 < len(current.steps):
                # No new plan: come back and carry on with the rest of this one without drift checks; the goals
                # are checked at its end, where a replan has fewer boxes left to deliver.
                if retreat is not None and not (
                    yield from self._drive_extra("return", plan_no, stop.after, retreat.reversed())
                ):
                    return
                start, checks = stop.after + 1, False
                continue
            self.end = "drift"
            self.reason = f"{where}: {why}; replanning failed: {self.replanner.replans[-1].planner_reason}"
            return

    def report(
        self, plan: Plan, env_end: tuple[EndReason, str], env_success: bool, wall_time_s: float
    ) -> ExecutionReport:
        """The report of the execution so far.

        Args:
            plan: The plan given to :meth:`run`.
            env_end: What the environment ended (``robot_wall``, ``jam``, ``time_limit``) and why, or ``("", "")``.
            env_success: The environment's ``info["is_success"]`` after the last action.
            wall_time_s: Wall-clock time of the execution, seconds.
        """
        end, reason = env_end if env_end[0] else (self.end, self.reason)
        totals = _Totals(self.motion.n_actions, self.world.time, env_success, wall_time_s)
        poses = self.world.box_poses()
        return self.ledger.report(plan.planner, self.check, poses, self.replanner.replans, end, reason, totals)
