"""What an execution of a plan in physics reports: per step, per box, per replan, and the whole (DESIGN section 3).

:func:`agents.control.expert.execute_plan` returns an :class:`ExecutionReport`; ``relopush execute`` prints its
:meth:`~ExecutionReport.summary` and ``relopush execute-bench`` writes one row of it per plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from planner.plans import Plan
from relopush_env.scenario import Scenario

#: What ended an execution: the environment's termination on success, the env stopped the car, another
#: termination, the time limit; tracking stalled, drift not recovered; ``""``: none of these (the execution ran out
#: of steps).
EndReason = Literal["", "success", "robot_wall", "jam", "terminated", "time_limit", "stalled", "drift"]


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
        nudged: Boxes other than the pushed one that moved more than ``agents.control.execution.NUDGE_M`` (1 mm) during
            the step (touched by the robot's body or by the pushed box).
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
        at_goal: Whether both are within the goal tolerances, judged as the environment judges (from its goal
            vectors, :func:`relopush_env.envs.goals.slots_at_goal`).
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
        success: Every box at its goal (DESIGN tolerances) at the end: the environment terminated the episode on
            success.
        reason: Why the execution did not succeed (``""`` on success).
        end: What ended it: ``success`` (the environment terminated the episode: every box at its goal),
            ``robot_wall``, ``jam`` (the env's failure flags), ``terminated`` (another termination, e.g. by a
            wrapper), ``time_limit`` (the env truncated), ``stalled`` (the tracker could not reach the end of a
            segment), ``drift`` (boxes off and no replan left or possible), ``""`` (none of these: a policy's
            report while its episode goes on).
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
