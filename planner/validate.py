"""The independent plan validator (DESIGN section 3): does a plan do what the contract says, in this scenario?

Written from the contract alone: it shares the geometry, scenario and robot model of ``relopush_env`` and the
Plan data types, and nothing of the planner (no Dubins, collision or search code), so that a planner bug cannot
hide behind the same bug here. Every planner test calls :func:`validate_plan` first.

The validator replays the plan from the scenario's robot pose and box poses. Every rule has a short code
(:data:`RULES`); each violation names the step, the first offending sample and the numbers. Checks are vectorised
per step (all samples against all boxes at once); offending samples are grouped into runs, one violation per run,
so that a path that sits in a box reports once, not once per sample.

Kinematics between consecutive samples (simple car, DESIGN section 2), with chord ``c``, heading change ``dyaw``
and mid heading ``yaw0 + dyaw/2``:

* the chord points along the mid heading (for an arc it does exactly): a path of length ``c`` with curvature at
  most ``1/r`` whose heading goes from ``-d`` to ``+d`` relative to the mid heading (``d = dyaw/2``) moves at most
  ``c^2/(4r) - r d^2`` sideways of it, the most being an S-bend at full steering; so the sideways component of
  the chord may not exceed ``max(0, c^2/(4r) - r d^2)`` (``sideways``). The bound is attained: a path sampled
  across an inflection passes, a heading that lags its positions by a sample does not;
* any path with curvature at most ``1/r`` has ``c >= 2 r sin(|dyaw|/2)``, with equality for the arc of radius
  ``r``; so the implied radius ``c / (2 sin(|dyaw|/2))`` must be at least ``r`` (``radius``): ``r_free`` in transit,
  ``r_push`` while pushing;
* the signed motion along the mid heading is the direction: in transit it must match the ``dir`` flag of the
  sample reached (``direction``), while pushing it must be forward (``push-reverse``).

Lengths are recomputed from the same quantities: the arc joining two samples has length ``c (dyaw/2)/sin(dyaw/2)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.plans import Plan, PlanMetrics, PushStep
from relopush_env.config import check_fields, check_range, from_mapping, read_yaml_mapping
from relopush_env.geometry import (
    HALF_PI,
    MAX_SAMPLE_SPACING,
    BoolArray,
    FloatArray,
    angle_diff,
    angle_diff_mod,
    compose,
    outside_depth,
    overlap_depth,
    rect_corners,
    relative,
)
from relopush_env.robot import RobotSpec
from relopush_env.scenario import Scenario

#: Rule codes and what each checks (DESIGN section 3).
RULES: dict[str, str] = {
    "scenario-name": "the plan names this scenario",
    "reason": "a failed plan gives a reason; a successful plan gives none",
    "failure": "a failed plan names the class of its failure; a successful plan names none",
    "failed-steps": "a failed plan carries no steps (a plan that reports failure is no solution)",
    "continuity": "each step starts where the previous ended (the first at the scenario's robot pose)",
    "spacing": f"consecutive samples at most {MAX_SAMPLE_SPACING:g} m apart",
    "sideways": "no sideways motion: the chord between samples points along the heading",
    "radius": "turning radius at least r_free in transit and r_push while pushing",
    "direction": "transit motion agrees with the dir flag of the sample reached",
    "push-reverse": "forward only while pushing",
    "push-object": "the pushed object exists",
    "push-degenerate": "a push moves: at least two samples and a length above still_m",
    "push-start": "object_start is the object's current pose",
    "push-contact": "the first push pose is a contact pose of the object at its current pose",
    "push-rigid": "object_end is the pose the box rides to rigidly on the bumper",
    "robot-outside": "the robot footprint stays inside the workspace",
    "box-outside": "the pushed box stays inside the workspace",
    "robot-box": "the robot does not overlap a box (touching is fine; the pushed box is exempt)",
    "box-box": "the pushed box does not overlap another box",
    "delivery-goal": "a delivery push ends with the box at its goal",
    "prerelocation-order": "a prerelocated object is delivered later in the plan",
    "end-goal": "after the last step every box is at its goal",
    "metrics": "the claimed metrics match the recomputed ones",
}


@dataclass(frozen=True)
class Violation:
    """One broken rule.

    Attributes:
        step: Index of the step (``None`` for plan-level rules).
        sample: Index of the first offending sample in that step (``None`` for step-level rules).
        rule: Rule code, a key of :data:`RULES`.
        message: What is wrong, with the numbers.
    """

    step: int | None
    sample: int | None
    rule: str
    message: str

    def __str__(self) -> str:
        where = "plan" if self.step is None else f"step {self.step}"
        if self.sample is not None:
            where += f", sample {self.sample}"
        return f"{where}: [{self.rule}] {self.message}"


@dataclass(frozen=True)
class ValidationTolerances:
    """Every tolerance of the validator. Planner plans are exact, so the defaults are tight.

    Attributes:
        continuity_m: Largest position jump between a step's start and the previous end, metres.
        continuity_rad: Largest heading jump there, radians.
        max_spacing_m: Contract limit on the distance between consecutive samples, metres.
        spacing_slack_m: Rounding allowed above ``max_spacing_m``, metres.
        sideways_m: Sideways displacement allowed beyond the kinematic bound (module docstring), metres per pair.
        radius_rel: Relative shortfall of the implied turning radius allowed below ``r`` (1e-3: 0.1%).
        still_m: Motion along the heading below this counts as standing still (no direction), metres; also the
            in-place turn allowed, as ``still_m / r`` radians, and the length a push step must exceed.
        contact_m: Position error allowed between the first push pose and the contact pose, metres.
        contact_rad: Heading error allowed there, radians.
        pose_m: Position error allowed in ``object_start`` and ``object_end``, metres.
        pose_rad: Heading error allowed there (exact pose, no symmetry), radians.
        goal_m: Distance allowed between a box and its goal, metres.
        goal_rad: Heading error allowed at the goal, modulo the box symmetry, radians.
        penetration_m: Overlap depth allowed (touching is not an overlap), metres.
        length_rel: Relative difference allowed between claimed and recomputed lengths.
        length_abs_m: Absolute difference allowed there, metres.
    """

    continuity_m: float = 1e-6
    continuity_rad: float = 1e-6
    max_spacing_m: float = MAX_SAMPLE_SPACING
    spacing_slack_m: float = 1e-9
    sideways_m: float = 1e-6
    radius_rel: float = 1e-3
    still_m: float = 1e-9
    contact_m: float = 1e-6
    contact_rad: float = 1e-6
    pose_m: float = 1e-6
    pose_rad: float = 1e-6
    goal_m: float = 1e-3
    goal_rad: float = 1e-3
    penetration_m: float = 1e-6
    length_rel: float = 1e-6
    length_abs_m: float = 1e-9

    def __post_init__(self) -> None:
        owner = "validation tolerances"
        check_fields(self, owner, tuple(self.__dataclass_fields__), 0.0)
        check_range(owner, "max_spacing_m", self.max_spacing_m, 0.0, open_low=True)
        check_range(owner, "radius_rel", self.radius_rel, 0.0, 1.0, open_high=True)


def load_tolerances(path: str | Path) -> ValidationTolerances:
    """Read tolerances from a YAML mapping (keys of :class:`ValidationTolerances`; missing keys keep defaults).

    Raises:
        ConfigError: Unreadable file, unknown key, wrong type, negative value.
    """
    p = Path(path)
    return from_mapping(ValidationTolerances, read_yaml_mapping(p), where=str(p))


@dataclass(frozen=True)
class ValidationReport:
    """The verdict on a plan.

    Attributes:
        ok: Whether no rule is broken.
        violations: The broken rules, in plan order.
        n_steps: Steps in the plan.
        n_samples: Path samples over all steps.
        recomputed: Metrics recomputed from the steps (lengths, role counts; the search counts are the claimed
            ones, which the steps cannot show).
        plan_success: Whether the plan claims success (a failed plan is checked for form only).
    """

    ok: bool
    violations: tuple[Violation, ...]
    n_steps: int
    n_samples: int
    recomputed: PlanMetrics
    plan_success: bool = True

    @property
    def rules(self) -> frozenset[str]:
        """The codes of the broken rules."""
        return frozenset(v.rule for v in self.violations)

    def summary(self) -> str:
        """One line: the verdict, the size of the plan, and the rules broken (with counts)."""
        size = f"{self.n_steps} steps, {self.n_samples} samples"
        kind = "" if self.plan_success else " (failed plan: form only)"
        if self.ok:
            return f"valid{kind}: {size}"
        counts: dict[str, int] = {}
        for v in self.violations:
            counts[v.rule] = counts.get(v.rule, 0) + 1
        rules = ", ".join(f"{r} x{n}" for r, n in counts.items())
        return f"INVALID{kind}: {len(self.violations)} violation(s) in {size}: {rules}"

    def details(self, max_lines: int = 50) -> str:
        """The summary, then one line per violation (at most ``max_lines``, then how many more), for messages.

        Planner tests use it as ``assert report.ok, report.details()``.
        """
        lines = [self.summary()]
        lines += [f"  {v}" for v in self.violations[:max_lines]]
        if len(self.violations) > max_lines:
            lines.append(f"  ... and {len(self.violations) - max_lines} more violation(s)")
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------------- kinematics


@dataclass(frozen=True)
class _Moves:
    """Per-pair quantities of a sampled path ``(M, 3)``, arrays of length ``M - 1`` (pair p joins p and p+1)."""

    chord: FloatArray
    dyaw: FloatArray
    along: FloatArray
    lateral: FloatArray
    length: FloatArray

    @classmethod
    def of(cls, poses: FloatArray) -> _Moves:
        d = np.diff(poses[:, :2], axis=0)
        chord = np.hypot(d[:, 0], d[:, 1])
        dyaw = angle_diff(poses[1:, 2], poses[:-1, 2])
        mid = poses[:-1, 2] + 0.5 * dyaw
        c, s = np.cos(mid), np.sin(mid)
        along = d[:, 0] * c + d[:, 1] * s
        lateral = d[:, 1] * c - d[:, 0] * s
        half = 0.5 * np.abs(dyaw)
        length = chord * np.where(half > 1e-8, half / np.sin(np.maximum(half, 1e-8)), 1.0)
        return cls(chord, dyaw, along, lateral, length)


def _runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Half-open index ranges ``[a, b)`` of the runs of True in a 1-d mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def _run_violations(
    step: int,
    mask: BoolArray,
    severity: FloatArray,
    rule: str,
    describe: Callable[[int], str],
    pairs: bool = False,
) -> list[Violation]:
    """One violation per run of offending items; ``describe(i)`` tells the worst item of the run.

    Items are samples, or (``pairs``) sample pairs ``p -> p+1`` reported at the sample reached, ``p + 1``.
    """
    out = []
    shift = 1 if pairs else 0
    for a, b in _runs(mask):
        worst = a + int(np.argmax(severity[a:b]))
        text = describe(worst)
        if b - a > 1:
            if pairs:
                span = f"pairs {a}->{a + 1} to {b - 1}->{b} ({b - a}), worst"
            else:
                span = f"samples {a}-{b - 1} ({b - a}), worst at {worst}"
            text = f"{span}: {text}"
        out.append(Violation(step, a + shift, rule, text))
    return out


def _kinematic_violations(
    step: int, poses: FloatArray, moves: _Moves, radius: float, which: str, tol: ValidationTolerances
) -> list[Violation]:
    """Spacing, sideways motion and turning radius between consecutive samples of one step."""
    out: list[Violation] = []
    limit = tol.max_spacing_m
    out += _run_violations(
        step,
        moves.chord > limit + tol.spacing_slack_m,
        moves.chord,
        "spacing",
        lambda p: f"samples {p}->{p + 1} are {moves.chord[p]:.6g} m apart (limit {limit:g} m)",
        pairs=True,
    )
    half = 0.5 * np.abs(moves.dyaw)
    # Most sideways motion of a curvature-bounded path between the two poses (module docstring).
    allowed = np.maximum(0.0, moves.chord**2 / (4.0 * radius) - radius * half**2) + tol.sideways_m
    side = np.abs(moves.lateral)
    out += _run_violations(
        step,
        side > allowed,
        side - allowed,
        "sideways",
        lambda p: (
            f"samples {p}->{p + 1} move {moves.lateral[p]:+.6g} m sideways of the mid heading"
            f" {poses[p, 2] + 0.5 * moves.dyaw[p]:.6g} rad (at most {allowed[p]:.3g} m at {which} {radius:.4g} m"
            f" over {moves.chord[p]:.4g} m with a heading change of {moves.dyaw[p]:+.6g} rad)"
        ),
        pairs=True,
    )
    # chord >= 2 r sin(|dyaw|/2) for any path of curvature <= 1/r; still_m allows rounding of in-place turns.
    need = 2.0 * radius * (1.0 - tol.radius_rel) * np.sin(half)
    tight = moves.chord + tol.still_m < need
    implied = np.divide(moves.chord, 2.0 * np.sin(half), out=np.full_like(half, np.inf), where=half > 0.0)
    out += _run_violations(
        step,
        tight,
        -implied,
        "radius",
        lambda p: (
            f"samples {p}->{p + 1} turn {moves.dyaw[p]:+.6g} rad over {moves.chord[p]:.6g} m: radius"
            f" {implied[p]:.6g} m < {which} {radius:.6g} m"
        ),
        pairs=True,
    )
    return out


# --------------------------------------------------------------------------------------------------- validation


def _pose_text(p: FloatArray | tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{float(v):.6g}" for v in p) + ")"


class _Replay:
    """The world while a plan is replayed: box poses and their corners, the robot spec, the tolerances."""

    def __init__(self, scenario: Scenario, tol: ValidationTolerances) -> None:
        self.scenario = scenario
        self.tol = tol
        self.spec: RobotSpec = scenario.robot_spec
        self.ids = scenario.ids
        self.index = {oid: i for i, oid in enumerate(self.ids)}
        self.sizes = scenario.box_sizes()
        self.poses = scenario.box_poses()
        self.bounds = scenario.workspace.bounds
        self.symmetry = np.array([b.symmetry for b in scenario.objects])

    def box_corners(self) -> FloatArray:
        return rect_corners(self.poses, self.sizes[:, 0], self.sizes[:, 1])

    def robot_violations(self, step: int, poses: FloatArray, exempt: int | None) -> list[Violation]:
        """Robot footprint against the workspace and every box but ``exempt`` (the pushed one), all samples."""
        tol = self.tol
        robot = self.spec.footprint.corners(poses)
        out = []
        depth = outside_depth(robot, self.bounds)
        out += _run_violations(
            step,
            depth > tol.penetration_m,
            depth,
            "robot-outside",
            lambda i: f"robot footprint at {_pose_text(poses[i])} is {depth[i]:.6g} m outside the workspace",
        )
        out += self.overlap_violations(step, robot, poses, exempt, "robot-box", "robot footprint")
        return out

    def overlap_violations(
        self, step: int, corners: FloatArray, poses: FloatArray, exempt: int | None, rule: str, what: str
    ) -> list[Violation]:
        """A moving rectangle (corners ``(M, 4, 2)`` at ``poses``) against every box but ``exempt``, all samples."""
        others = [o for o in range(len(self.ids)) if o != exempt]
        if not others:
            return []
        pen = overlap_depth(corners[:, None], self.box_corners()[others][None])
        out = []
        hit = pen > self.tol.penetration_m
        for col in np.flatnonzero(hit.any(axis=0)).tolist():
            o, depth = others[col], pen[:, col]

            def describe(i: int, depth: FloatArray = depth, o: int = o) -> str:
                return (
                    f"{what} at {_pose_text(poses[i])} overlaps box {self.ids[o]!r} at {_pose_text(self.poses[o])}"
                    f" by {depth[i]:.6g} m"
                )

            out += _run_violations(step, hit[:, col], depth, rule, describe)
        return out

    def push_violations(self, step: int, push: PushStep, moves: _Moves) -> list[Violation]:
        """Contact, object poses, rigid ride, pushed box against workspace and boxes, role; then moves the box."""
        tol = self.tol
        j = self.index[push.object]
        poses = push.path
        box = self.poses[j].copy()
        out: list[Violation] = []

        start = np.asarray(push.object_start)
        dxy = float(np.hypot(*(start[:2] - box[:2])))
        dth = float(abs(angle_diff(start[2], box[2])))
        if dxy > tol.pose_m or dth > tol.pose_rad:
            out.append(
                Violation(
                    step,
                    None,
                    "push-start",
                    f"object_start {_pose_text(start)} of {push.object!r} is not its current pose {_pose_text(box)}"
                    f" (off by {dxy:.6g} m, {dth:.6g} rad)",
                )
            )

        # Contact pose of side k: heading psi_k = theta + k pi/2, rear axle contact_offset(h_k) behind the centre.
        psi = box[2] + HALF_PI * np.arange(4)
        off = np.array([self.spec.contact_offset(0.5 * float(self.sizes[j][side % 2])) for side in range(4)])
        contact = np.stack([box[0] - off * np.cos(psi), box[1] - off * np.sin(psi), psi], axis=-1)
        err_xy = np.hypot(poses[0, 0] - contact[:, 0], poses[0, 1] - contact[:, 1])
        err_yaw = np.abs(angle_diff(poses[0, 2], psi))
        best = int(np.argmin(err_xy + err_yaw))
        if err_xy[best] > tol.contact_m or err_yaw[best] > tol.contact_rad:
            out.append(
                Violation(
                    step,
                    0,
                    "push-contact",
                    f"first push pose {_pose_text(poses[0])} is not a contact pose of {push.object!r} at"
                    f" {_pose_text(box)}: nearest is side {best}, {_pose_text(contact[best])}, off by"
                    f" {err_xy[best]:.6g} m, {err_yaw[best]:.6g} rad",
                )
            )

        # The box rides rigidly: its pose in the robot frame stays what it was at the first sample.
        attached = relative(poses[0], box)
        ride = compose(poses, attached)
        end = ride[-1]
        end_claim = np.asarray(push.object_end)
        dxy = float(np.hypot(*(end_claim[:2] - end[:2])))
        dth = float(abs(angle_diff(end_claim[2], end[2])))
        if dxy > tol.pose_m or dth > tol.pose_rad:
            out.append(
                Violation(
                    step,
                    None,
                    "push-rigid",
                    f"object_end {_pose_text(end_claim)} of {push.object!r} is not where the box rides on the bumper,"
                    f" {_pose_text(end)} (off by {dxy:.6g} m, {dth:.6g} rad)",
                )
            )

        out += _run_violations(
            step,
            moves.along < -tol.still_m,
            -moves.along,
            "push-reverse",
            lambda p: f"samples {p}->{p + 1} move {moves.along[p]:.6g} m backwards while pushing",
            pairs=True,
        )

        corners = rect_corners(ride, self.sizes[j, 0], self.sizes[j, 1])
        depth = outside_depth(corners, self.bounds)
        out += _run_violations(
            step,
            depth > tol.penetration_m,
            depth,
            "box-outside",
            lambda i: f"pushed box {push.object!r} at {_pose_text(ride[i])} is {depth[i]:.6g} m outside the workspace",
        )
        out += self.overlap_violations(step, corners, ride, j, "box-box", f"pushed box {push.object!r}")

        if push.role == "delivery":
            goal = np.asarray(self.scenario.goals[j].pose)
            gxy = float(np.hypot(*(end[:2] - goal[:2])))
            gth = float(angle_diff_mod(end[2], goal[2], self.symmetry[j]))
            if gxy > tol.goal_m or gth > tol.goal_rad:
                out.append(
                    Violation(
                        step,
                        None,
                        "delivery-goal",
                        f"delivery of {push.object!r} ends at {_pose_text(end)}, not at its goal {_pose_text(goal)}"
                        f" (off by {gxy:.6g} m, {gth:.6g} rad modulo {self.symmetry[j]:.4g})",
                    )
                )
        # The world follows the physics: the box is where the bumper left it.
        self.poses[j] = end
        return out


def _continuity(step: int, first: FloatArray, previous: FloatArray, tol: ValidationTolerances) -> list[Violation]:
    dxy = float(np.hypot(*(first[:2] - previous[:2])))
    dth = float(abs(angle_diff(first[2], previous[2])))
    if dxy <= tol.continuity_m and dth <= tol.continuity_rad:
        return []
    where = "the scenario's robot pose" if step == 0 else f"the end of step {step - 1}"
    return [
        Violation(
            step,
            0,
            "continuity",
            f"starts at {_pose_text(first)}, but {where} is {_pose_text(previous)} (gap {dxy:.6g} m, {dth:.6g} rad)",
        )
    ]


def _direction_violations(
    step: int, directions: FloatArray, moves: _Moves, tol: ValidationTolerances
) -> list[Violation]:
    """The gear of each sample (the one used to reach it) against the motion; row 0 carries the first gear."""
    out: list[Violation] = []
    if len(directions) >= 2 and directions[0] != directions[1]:
        out.append(
            Violation(
                step,
                0,
                "direction",
                f"dir of the first sample is {directions[0]:+.0f} but the first motion's is {directions[1]:+.0f}"
                " (row 0 carries the gear of the first motion)",
            )
        )
    moving = np.abs(moves.along) > tol.still_m
    wrong = moving & (np.sign(moves.along) != directions[1:])
    gear = {1.0: "forward", -1.0: "reverse"}
    out += _run_violations(
        step,
        wrong,
        np.abs(moves.along),
        "direction",
        lambda p: (
            f"samples {p}->{p + 1} move {moves.along[p]:+.6g} m along the heading"
            f" ({gear[float(np.sign(moves.along[p]))]}) but dir is {directions[p + 1]:+.0f}"
        ),
        pairs=True,
    )
    return out


def _close(claimed: float, actual: float, tol: ValidationTolerances) -> bool:
    return abs(claimed - actual) <= tol.length_abs_m + tol.length_rel * abs(actual)


def validate_plan(scenario: Scenario, plan: Plan, tolerances: ValidationTolerances | None = None) -> ValidationReport:
    """Check a plan against the contract of DESIGN section 3 in a scenario.

    A failed plan (``success`` false) is checked for form only: it names the scenario, gives a reason and carries
    no steps (``failed-steps``: steps under a failure would pass for a solution wherever only the verdict is read).
    A successful plan is replayed from the scenario's start: every rule of :data:`RULES` is checked at every sample.

    Args:
        scenario: The scenario the plan claims to solve.
        plan: The plan.
        tolerances: The tolerances (default :class:`ValidationTolerances`).

    Returns:
        The report: verdict, violations in plan order, sizes, recomputed metrics.

    Raises:
        ConfigError: The scenario's robot specification cannot be loaded.
    """
    tol = tolerances if tolerances is not None else ValidationTolerances()
    out: list[Violation] = []
    if plan.scenario != scenario.name:
        out.append(Violation(None, None, "scenario-name", f"plan is for {plan.scenario!r}, not {scenario.name!r}"))

    moves = [_Moves.of(step.poses) for step in plan.steps]
    push_len = sum(float(m.length.sum()) for m, s in zip(moves, plan.steps, strict=True) if isinstance(s, PushStep))
    transit_len = sum(
        float(m.length.sum()) for m, s in zip(moves, plan.steps, strict=True) if not isinstance(s, PushStep)
    )
    roles = [s.role for s in plan.steps if isinstance(s, PushStep)]
    claimed = plan.metrics
    recomputed = PlanMetrics(
        push_len,
        transit_len,
        push_len + transit_len,
        roles.count("prerelocation"),
        roles.count("relocation"),
        claimed.n_backtracks,
        claimed.n_expanded,
    )

    def report() -> ValidationReport:
        return ValidationReport(not out, tuple(out), len(plan.steps), plan.n_samples, recomputed, plan.success)

    if not plan.success:
        if not plan.reason:
            out.append(Violation(None, None, "reason", "a failed plan must give a reason"))
        if plan.failure is None:
            out.append(Violation(None, None, "failure", "a failed plan must name the class of its failure"))
        if plan.steps:
            out.append(Violation(None, None, "failed-steps", f"a failed plan carries no steps, got {len(plan.steps)}"))
        return report()
    if plan.reason is not None:
        out.append(Violation(None, None, "reason", f"a successful plan gives no reason, got {plan.reason!r}"))
    if plan.failure is not None:
        out.append(Violation(None, None, "failure", f"a successful plan has no failure class, got {plan.failure!r}"))

    world = _Replay(scenario, tol)
    spec = world.spec
    previous = np.asarray(scenario.robot.pose, dtype=float)
    for i, (step, mv) in enumerate(zip(plan.steps, moves, strict=True)):
        poses = step.poses
        out += _continuity(i, poses[0], previous, tol)
        previous = poses[-1]
        if isinstance(step, PushStep):
            out += _kinematic_violations(i, poses, mv, spec.r_push, "r_push", tol)
            length = float(mv.length.sum())
            if len(poses) < 2 or length <= tol.still_m:
                out.append(
                    Violation(
                        i,
                        None,
                        "push-degenerate",
                        f"push of {step.object!r} ({step.role}) has {len(poses)} sample(s) and length {length:.6g} m:"
                        f" a push has at least two samples and moves more than {tol.still_m:g} m",
                    )
                )
            if step.object not in world.index:
                out.append(
                    Violation(i, None, "push-object", f"no object {step.object!r} (objects: {', '.join(world.ids)})")
                )
                out += world.robot_violations(i, poses, None)
                continue
            exempt = world.index[step.object]
            # Robot checks use the other boxes where they stand; the pushed box moves only afterwards.
            out += world.robot_violations(i, poses, exempt)
            out += world.push_violations(i, step, mv)
            if step.role == "prerelocation" and not any(
                isinstance(s, PushStep) and s.role == "delivery" and s.object == step.object
                for s in plan.steps[i + 1 :]
            ):
                out.append(
                    Violation(
                        i, None, "prerelocation-order", f"{step.object!r} is prerelocated but never delivered after"
                    )
                )
        else:
            out += _kinematic_violations(i, poses, mv, spec.r_free, "r_free", tol)
            out += _direction_violations(i, step.directions, mv, tol)
            out += world.robot_violations(i, poses, None)

    goals = scenario.goal_poses()
    gxy = np.hypot(world.poses[:, 0] - goals[:, 0], world.poses[:, 1] - goals[:, 1])
    gth = angle_diff_mod(world.poses[:, 2], goals[:, 2], world.symmetry)
    for j in np.flatnonzero((gxy > tol.goal_m) | (gth > tol.goal_rad)).tolist():
        out.append(
            Violation(
                None,
                None,
                "end-goal",
                f"box {world.ids[j]!r} ends at {_pose_text(world.poses[j])}, not at its goal {_pose_text(goals[j])}"
                f" (off by {gxy[j]:.6g} m, {gth[j]:.6g} rad modulo {world.symmetry[j]:.4g})",
            )
        )

    for key in ("push_length_m", "transit_length_m", "total_length_m"):
        c, r = getattr(claimed, key), getattr(recomputed, key)
        if not _close(c, r, tol):
            out.append(
                Violation(None, None, "metrics", f"{key}: claimed {c:.9g}, recomputed {r:.9g} (diff {c - r:+.3g} m)")
            )
    for key in ("n_prerelocations", "n_relocations"):
        c, r = getattr(claimed, key), getattr(recomputed, key)
        if c != r:
            out.append(Violation(None, None, "metrics", f"{key}: claimed {c}, counted {r} from the step roles"))
    return report()
