"""The Plan contract (DESIGN section 3): what every planner returns, its JSON form and its metrics.

A :class:`Plan` is a sequence of steps executed in order from the scenario's robot pose:

* :class:`TransitStep`: the robot drives without a box; ``path`` rows are ``[x, y, yaw, dir]`` with ``dir`` the gear
  (+1 forward, -1 reverse) used to reach that row from the previous one; the first row carries the gear of the
  first motion, so at a cusp the cusp row still carries the old gear and the row after it the new one.
* :class:`PushStep`: the robot pushes ``object`` forward from the contact pose; ``path`` rows are rear-axle poses
  ``[x, y, yaw]`` from first contact to the end of the push, and the box rides rigidly on the bumper from
  ``object_start`` to ``object_end``.

Consecutive samples are at most ``relopush_env.geometry.MAX_SAMPLE_SPACING`` (0.05 m) apart. Paths are float64
arrays made read-only, so a plan can be shared without copies. Plans are checked against a scenario by
:func:`planner.validate.validate_plan`; this module only checks their form (types, shapes, finite numbers), raising
:class:`PlanError` naming the field.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.certificate import certify_unsolvable
from relopush_env.errors import RelopushError
from relopush_env.files import atomic_write_text
from relopush_env.geometry import FloatArray, Pose, wrap_angle
from relopush_env.reading import parse_json, read_text
from relopush_env.scenario import MAX_MAGNITUDE as SCENARIO_MAX_MAGNITUDE
from relopush_env.scenario import check_name

if TYPE_CHECKING:
    from relopush_env.scenario import Scenario

PushRole = Literal["delivery", "prerelocation", "relocation"]
#: The push roles of DESIGN section 3, in the order plans and pictures list them.
PUSH_ROLES: tuple[PushRole, ...] = get_args(PushRole)

FailureKind = Literal["invalid", "time_limit", "dead_end", "unsolvable"]
#: Why a planner found no plan, as a class (docs/design.md 3.2): the scenario violates the model; the budget ran
#: out; the search ran out of options (a dead end: the planner's failure); a certificate proves that no planner can
#: solve the instance.
FAILURE_KINDS: tuple[FailureKind, ...] = get_args(FailureKind)

#: Largest magnitude of a coordinate or angle in a plan (the scenario's bound, ``relopush_env.scenario``).
MAX_MAGNITUDE = SCENARIO_MAX_MAGNITUDE


class PlanError(RelopushError, ValueError):
    """Plan data is malformed: unknown key, wrong type or shape, non-finite number. The message names the field."""


# --------------------------------------------------------------------------------------------------- steps


def _path_array(path: ArrayLike, columns: int, what: str) -> FloatArray:
    """A read-only float64 copy of ``path`` with shape ``(M, columns)``, ``M >= 1``, all finite."""
    try:
        a = np.array(path, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise PlanError(f"{what}: expected an array of shape (M, {columns}) of numbers: {exc}") from None
    if a.ndim != 2 or a.shape[1] != columns or a.shape[0] < 1:
        raise PlanError(f"{what}: expected shape (M, {columns}) with M >= 1, got {a.shape}")
    bad = np.argwhere(~(np.abs(a) <= MAX_MAGNITUDE))
    if len(bad):
        i, j = (int(v) for v in bad[0])
        raise PlanError(
            f"{what}[{i}][{j}]: expected a finite number of magnitude at most {MAX_MAGNITUDE:g}, got {a[i, j]!r}"
        )
    a.setflags(write=False)
    return a


def _finite_pose(value: ArrayLike, what: str) -> Pose:
    try:
        p = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise PlanError(f"{what}: expected a finite pose [x, y, theta], got {_show(value)}") from None
    if p.shape != (3,) or not (np.abs(p) <= MAX_MAGNITUDE).all():
        raise PlanError(f"{what}: expected a finite pose [x, y, theta], got {_show(value)}")
    return Pose(float(p[0]), float(p[1]), float(p[2]))


@dataclass(frozen=True, eq=False)
class TransitStep:
    """The robot drives without a box (reverse allowed, radius ``r_free``).

    Attributes:
        path: Read-only float64 array ``(M, 4)`` of rows ``[x, y, yaw, dir]``: rear-axle pose (metres, radians)
            and the gear used to reach this row from the previous one (+1 forward, -1 reverse; row 0 carries the
            gear of the first motion).
    """

    kind: ClassVar[Literal["transit"]] = "transit"
    path: FloatArray

    def __post_init__(self) -> None:
        a = _path_array(self.path, 4, "transit path")
        bad = np.flatnonzero((a[:, 3] != 1.0) & (a[:, 3] != -1.0))
        if len(bad):
            raise PlanError(f"transit path[{bad[0]}][3]: dir must be +1 or -1, got {a[bad[0], 3]!r}")
        object.__setattr__(self, "path", a)

    @property
    def poses(self) -> FloatArray:
        """Rear-axle poses ``(M, 3)`` (a read-only view)."""
        return self.path[:, :3]

    @property
    def directions(self) -> FloatArray:
        """Gears ``(M,)``: +1 forward, -1 reverse (a read-only view)."""
        return self.path[:, 3]


@dataclass(frozen=True, eq=False)
class PushStep:
    """The robot pushes one box forward (radius ``r_push``), the box rigidly on the bumper.

    Attributes:
        object: Id of the pushed box.
        role: ``delivery`` (ends at the box's goal), ``prerelocation`` (the box being delivered moves to an
            intermediate pose) or ``relocation`` (a blocking box is moved out of the way).
        path: Read-only float64 array ``(M, 3)`` of rear-axle poses from first contact to the end of the push.
        object_start: Box pose at first contact ``(x, y, theta)``, metres and radians.
        object_end: Box pose at the end of the push.
    """

    kind: ClassVar[Literal["push"]] = "push"
    object: str
    role: PushRole
    path: FloatArray
    object_start: Pose
    object_end: Pose

    def __post_init__(self) -> None:
        if not isinstance(self.object, str) or not self.object:
            raise PlanError(f"push object: expected a non-empty object id, got {self.object!r}")
        if self.role not in PUSH_ROLES:
            raise PlanError(f"push role: expected one of {', '.join(PUSH_ROLES)}, got {self.role!r}")
        object.__setattr__(self, "path", _path_array(self.path, 3, "push path"))
        object.__setattr__(self, "object_start", _finite_pose(self.object_start, "push object_start"))
        object.__setattr__(self, "object_end", _finite_pose(self.object_end, "push object_end"))

    @property
    def poses(self) -> FloatArray:
        """Rear-axle poses ``(M, 3)`` (the path itself, read-only)."""
        return self.path


Step = TransitStep | PushStep


# --------------------------------------------------------------------------------------------------- metrics


@dataclass(frozen=True)
class PlanMetrics:
    """Summary numbers of a plan (DESIGN section 3).

    Attributes:
        push_length_m: Length driven while pushing, metres.
        transit_length_m: Length driven without a box (forward and reverse), metres.
        total_length_m: Sum of both, metres.
        n_prerelocations: Number of pushes with role ``prerelocation``.
        n_relocations: Number of pushes with role ``relocation``.
        n_backtracks: Times the search undid a choice.
        n_expanded: Search nodes expanded.
    """

    push_length_m: float
    transit_length_m: float
    total_length_m: float
    n_prerelocations: int
    n_relocations: int
    n_backtracks: int
    n_expanded: int

    def __post_init__(self) -> None:
        for key in LENGTH_KEYS:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0.0:
                raise PlanError(f"metrics.{key}: expected a finite number >= 0, got {v!r}")
            object.__setattr__(self, key, float(v))
        for key in COUNT_KEYS:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
                raise PlanError(f"metrics.{key}: expected an integer >= 0, got {v!r}")
            object.__setattr__(self, key, int(v))

    def to_dict(self) -> dict[str, float | int]:
        """The metrics as a JSON-able mapping (key order of DESIGN section 3)."""
        return {key: getattr(self, key) for key in METRIC_KEYS}


LENGTH_KEYS = ("push_length_m", "transit_length_m", "total_length_m")
COUNT_KEYS = ("n_prerelocations", "n_relocations", "n_backtracks", "n_expanded")
METRIC_KEYS = LENGTH_KEYS + COUNT_KEYS


def path_length(poses: ArrayLike) -> float:
    """Length driven along sampled rear-axle poses ``(M, >=3)``, metres.

    Between consecutive samples the robot is taken to drive the circular arc (simple car, constant steering)
    that joins them: with chord ``c`` and heading change ``dyaw`` its length is ``c (dyaw/2) / sin(dyaw/2)``.
    This is exact for paths sampled from straight lines and arcs (every Dubins and Reeds-Shepp path), whatever the
    sampling step, so lengths of different planners compare; it equals the polyline length on straight paths.
    """
    p = np.asarray(poses, dtype=float)
    if len(p) < 2:
        return 0.0
    chord = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    half = 0.5 * np.abs(wrap_angle(np.diff(p[:, 2])))
    # half / sin(half) -> 1 as half -> 0; below 1e-8 rad the factor is 1 to double precision.
    factor = np.where(half > 1e-8, half / np.sin(np.maximum(half, 1e-8)), 1.0)
    return float((chord * factor).sum())


def path_metrics(steps: Iterable[Step], n_backtracks: int = 0, n_expanded: int = 0) -> PlanMetrics:
    """Metrics of a sequence of steps: lengths from the sampled paths (:func:`path_length`), counts from roles.

    Args:
        steps: The plan's steps.
        n_backtracks: Times the search undid a choice (not derivable from the steps).
        n_expanded: Search nodes expanded (not derivable from the steps).
    """
    push = transit = 0.0
    n_pre = n_rel = 0
    for step in steps:
        length = path_length(step.path)
        if isinstance(step, PushStep):
            push += length
            n_pre += step.role == "prerelocation"
            n_rel += step.role == "relocation"
        else:
            transit += length
    return PlanMetrics(push, transit, push + transit, n_pre, n_rel, n_backtracks, n_expanded)


# --------------------------------------------------------------------------------------------------- plan


@dataclass(frozen=True, eq=False)
class Plan:
    """What a planner returns (DESIGN section 3).

    Attributes:
        scenario: Name of the scenario the plan solves.
        planner: Name of the planner (``boss``, ``relopush``, ...).
        success: Whether the planner found a plan; a failed plan carries a ``reason`` and a ``failure``.
        reason: Why planning failed (``None`` on success).
        planning_time_s: Wall-clock planning time, seconds.
        metrics: Lengths and counts (see :class:`PlanMetrics`).
        steps: Transits and pushes, executed in order from the scenario's robot pose.
        failure: The class of the failure (:data:`FAILURE_KINDS`; ``None`` on success).
    """

    scenario: str
    planner: str
    success: bool
    reason: str | None
    planning_time_s: float
    metrics: PlanMetrics
    steps: tuple[Step, ...] = field(default=())
    failure: FailureKind | None = None

    def __post_init__(self) -> None:
        for key in ("scenario", "planner"):
            if not isinstance(getattr(self, key), str):
                raise PlanError(f"{key}: expected a string, got {getattr(self, key)!r}")
        if not isinstance(self.success, bool | np.bool_):
            raise PlanError(f"success: expected true or false, got {self.success!r}")
        object.__setattr__(self, "success", bool(self.success))
        if self.reason is not None and not isinstance(self.reason, str):
            raise PlanError(f"reason: expected a string or null, got {self.reason!r}")
        if self.failure is not None and self.failure not in FAILURE_KINDS:
            raise PlanError(f"failure: expected one of {', '.join(FAILURE_KINDS)} or null, got {self.failure!r}")
        t = self.planning_time_s
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0.0:
            raise PlanError(f"planning_time_s: expected a finite number >= 0, got {t!r}")
        object.__setattr__(self, "planning_time_s", float(t))
        if not isinstance(self.metrics, PlanMetrics):
            raise PlanError(f"metrics: expected PlanMetrics, got {type(self.metrics).__name__}")
        steps = tuple(self.steps)
        for i, s in enumerate(steps):
            if not isinstance(s, TransitStep | PushStep):
                raise PlanError(f"steps[{i}]: expected a TransitStep or PushStep, got {type(s).__name__}")
        object.__setattr__(self, "steps", steps)

    @property
    def n_samples(self) -> int:
        """Total number of path samples over all steps."""
        return sum(len(s.path) for s in self.steps)

    # ------------------------------------------------------------------ serialisation

    def to_dict(self) -> dict[str, Any]:
        """The plan as JSON-able data in the DESIGN section 3 format (floats kept exactly)."""
        steps: list[dict[str, Any]] = []
        for s in self.steps:
            if isinstance(s, TransitStep):
                rows = [[x, y, yaw, int(d)] for x, y, yaw, d in s.path.tolist()]
                steps.append({"kind": "transit", "path": rows})
            else:
                steps.append(
                    {
                        "kind": "push",
                        "object": s.object,
                        "role": s.role,
                        "path": s.path.tolist(),
                        "object_start": list(s.object_start),
                        "object_end": list(s.object_end),
                    }
                )
        return {
            "scenario": self.scenario,
            "planner": self.planner,
            "success": self.success,
            "reason": self.reason,
            "failure": self.failure,
            "planning_time_s": self.planning_time_s,
            "metrics": self.metrics.to_dict(),
            "steps": steps,
        }

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict`: one path row per line; floats in shortest round-trip form (exact)."""
        d = self.to_dict()

        def dump(v: Any) -> str:
            return json.dumps(v, allow_nan=False)

        lines = ["{"]
        lines += [f"  {dump(k)}: {dump(v)}," for k, v in d.items() if k != "steps"]
        if not d["steps"]:
            lines.append('  "steps": []')
        else:
            lines.append('  "steps": [')
            for i, s in enumerate(d["steps"]):
                # The long path goes last so the step's other fields stay on its first line.
                head = ", ".join(f"{dump(k)}: {dump(v)}" for k, v in s.items() if k != "path")
                rows = ",\n".join(f"      {dump(r)}" for r in s["path"])
                comma = "," if i + 1 < len(d["steps"]) else ""
                lines.append(f'    {{{head}, "path": [\n{rows}\n    ]}}{comma}')
            lines.append("  ]")
        lines.append("}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_dict(cls, data: Any, where: str = "plan") -> Plan:
        """Build a plan from parsed JSON, strictly: unknown or missing keys, wrong types and shapes are errors.

        Args:
            data: Parsed JSON (the DESIGN section 3 format).
            where: Prefix of error messages (the file name).

        A plan written before failures had classes has no ``failure`` key: a failed one gets the class its reason
        names (``invalid scenario: ...``, ``time limit of ...``, else a dead end).

        Raises:
            PlanError: Naming the field, e.g. ``plan.json: steps[3].path[17][2]: expected a finite number``.
        """
        d = _mapping(data, where, _PLAN_KEYS, optional=("failure",))
        scenario = _string(d["scenario"], f"{where}: scenario")
        planner = _string(d["planner"], f"{where}: planner")
        success = d["success"]
        if not isinstance(success, bool):
            raise PlanError(f"{where}: success: expected true or false, got {_show(success)}")
        reason = d["reason"]
        if reason is not None and not isinstance(reason, str):
            raise PlanError(f"{where}: reason: expected a string or null, got {_show(reason)}")
        failure = d["failure"] if "failure" in d else (None if success else _older_failure(reason))
        if failure is not None and failure not in FAILURE_KINDS:
            raise PlanError(
                f"{where}: failure: expected one of {', '.join(FAILURE_KINDS)} or null, got {_show(failure)}"
            )
        t = _number(d["planning_time_s"], f"{where}: planning_time_s")
        if t < 0.0:
            raise PlanError(f"{where}: planning_time_s: expected a number >= 0, got {t!r}")
        m = _mapping(d["metrics"], f"{where}: metrics", METRIC_KEYS)
        lengths = []
        for key in LENGTH_KEYS:
            v = _number(m[key], f"{where}: metrics.{key}")
            if v < 0.0:
                raise PlanError(f"{where}: metrics.{key}: expected a number >= 0, got {v!r}")
            lengths.append(v)
        counts = []
        for key in COUNT_KEYS:
            v = m[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise PlanError(f"{where}: metrics.{key}: expected an integer >= 0, got {_show(v)}")
            counts.append(v)
        metrics = PlanMetrics(lengths[0], lengths[1], lengths[2], counts[0], counts[1], counts[2], counts[3])
        raw_steps = d["steps"]
        if not isinstance(raw_steps, list | tuple):
            raise PlanError(f"{where}: steps: expected a list, got {_show(raw_steps)}")
        steps = tuple(_step_from_dict(s, f"{where}: steps[{i}]") for i, s in enumerate(raw_steps))
        return cls(scenario, planner, success, reason, t, metrics, steps, failure)


def _older_failure(reason: Any) -> FailureKind:
    """The class of a failed plan written before failures had classes, from its reason."""
    text = reason if isinstance(reason, str) else ""
    if text.startswith("invalid scenario: "):
        return "invalid"
    return "time_limit" if text.startswith("time limit of ") else "dead_end"


_PLAN_KEYS = ("scenario", "planner", "success", "reason", "planning_time_s", "metrics", "steps")
_TRANSIT_KEYS = ("kind", "path")
_PUSH_KEYS = ("kind", "object", "role", "path", "object_start", "object_end")


def _show(value: Any) -> str:
    try:
        text = repr(value)
    except (RecursionError, ValueError):  # nested too deeply; an integer of too many digits
        return f"a {type(value).__name__} too large to show"
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:37] + '...'}"


def _mapping(value: Any, what: str, keys: Sequence[str], optional: Sequence[str] = ()) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise PlanError(f"{what}: expected a mapping, got {_show(value)}")
    for key in value:
        if key not in keys and key not in optional:
            known = ", ".join((*keys, *optional))
            raise PlanError(f"{what}: unknown key {_show(key).partition(' ')[2]} (known keys: {known})")
    for key in keys:
        if key not in value:
            raise PlanError(f"{what}: missing key {key!r}")
    return value


def _string(value: Any, what: str) -> str:
    try:
        return check_name(value, what)
    except RelopushError as exc:
        raise PlanError(str(exc)) from None


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def _finite(value: Any) -> bool:
    """Whether a number is finite (an integer beyond the float range is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _number(value: Any, what: str) -> float:
    if not _is_number(value):
        raise PlanError(f"{what}: expected a number, got {_show(value)}")
    if not _finite(value):
        raise PlanError(f"{what}: expected a finite number, got {_show(value)}")
    return float(value)


def _coordinate(value: Any, what: str) -> float:
    if not _is_number(value) or not _finite(value):
        raise PlanError(f"{what}: expected a finite number, got {_show(value)}")
    v = float(value)
    if abs(v) > MAX_MAGNITUDE:
        raise PlanError(f"{what}: expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {_show(value)}")
    return v


def _rows(value: Any, columns: int, names: str, what: str) -> FloatArray:
    """Parse a list of rows of ``columns`` finite numbers, naming the first bad row and entry."""
    if not isinstance(value, list | tuple):
        raise PlanError(f"{what}: expected a list of rows [{names}], got {_show(value)}")
    if not value:
        raise PlanError(f"{what}: expected at least one row [{names}], got an empty list")
    for j, row in enumerate(value):
        if not isinstance(row, list | tuple) or len(row) != columns:
            raise PlanError(f"{what}[{j}]: expected a list of {columns} numbers [{names}], got {_show(row)}")
        for c, v in enumerate(row):
            _coordinate(v, f"{what}[{j}][{c}]")
    return np.array(value, dtype=np.float64)


def _pose_field(value: Any, what: str) -> Pose:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise PlanError(f"{what}: expected a pose [x, y, theta], got {_show(value)}")
    x, y, th = (_coordinate(v, f"{what}[{c}]") for c, v in enumerate(value))
    return Pose(x, y, th)


def _step_from_dict(value: Any, what: str) -> Step:
    if not isinstance(value, Mapping):
        raise PlanError(f"{what}: expected a mapping, got {_show(value)}")
    kind = value.get("kind")
    if kind == "transit":
        d = _mapping(value, what, _TRANSIT_KEYS)
        path = _rows(d["path"], 4, "x, y, yaw, dir", f"{what}.path")
        bad = np.flatnonzero((path[:, 3] != 1.0) & (path[:, 3] != -1.0))
        if len(bad):
            raise PlanError(f"{what}.path[{bad[0]}][3]: dir must be +1 or -1, got {d['path'][bad[0]][3]!r}")
        return TransitStep(path)
    if kind == "push":
        d = _mapping(value, what, _PUSH_KEYS)
        obj = _string(d["object"], f"{what}.object")
        role = d["role"]
        if role not in PUSH_ROLES:
            raise PlanError(f"{what}.role: expected one of {', '.join(PUSH_ROLES)}, got {_show(role)}")
        path = _rows(d["path"], 3, "x, y, yaw", f"{what}.path")
        start = _pose_field(d["object_start"], f"{what}.object_start")
        end = _pose_field(d["object_end"], f"{what}.object_end")
        return PushStep(obj, role, path, start, end)
    raise PlanError(f"{what}.kind: expected 'transit' or 'push', got {_show(kind)}")


# --------------------------------------------------------------------------------------------------- helpers


def failed_plan(
    scenario: str | Scenario,
    planner: str,
    reason: str,
    planning_time_s: float,
    n_backtracks: int = 0,
    n_expanded: int = 0,
    *,
    failure: FailureKind,
) -> Plan:
    """A plan that reports failure: no steps, zero lengths, the search counts, the reason and its class.

    Args:
        scenario: The scenario or its name.
        planner: Name of the planner.
        reason: Why planning failed (non-empty).
        planning_time_s: Time spent, seconds.
        n_backtracks: Times the search undid a choice.
        n_expanded: Search nodes expanded.
        failure: The class of the failure (:data:`FAILURE_KINDS`).
    """
    if not isinstance(reason, str) or not reason:
        raise PlanError(f"reason: a failed plan needs a non-empty reason, got {reason!r}")
    name = scenario if isinstance(scenario, str) else scenario.name
    metrics = PlanMetrics(0.0, 0.0, 0.0, 0, 0, n_backtracks, n_expanded)
    return Plan(name, planner, False, reason, planning_time_s, metrics, (), failure)


def refusal(scenario: Scenario, planner: str) -> Plan | None:
    """The failed plan a planner returns before searching: an invalid scenario, or one no plan can solve.

    A scenario that violates the model is ``invalid`` (its problems are the reason): a plan in an invalid world
    could not pass the validator. One that the certificate of unsolvability (docs/design.md 3.8) proves unsolvable is
    ``unsolvable`` (its reasons are the reason): no planner can solve it, so no search is spent on it. ``None``
    otherwise. Planners call it first.
    """
    problems = scenario.problems()
    if problems:
        return failed_plan(scenario, planner, "invalid scenario: " + "; ".join(problems), 0.0, failure="invalid")
    proof = certify_unsolvable(scenario)
    if proof:
        return failed_plan(scenario, planner, "unsolvable instance: " + "; ".join(proof), 0.0, failure="unsolvable")
    return None


def save_plan(plan: Plan, path: str | Path) -> Path:
    """Write a plan as JSON (:meth:`Plan.to_json`), atomically. Returns the path written."""
    return atomic_write_text(path, plan.to_json())


def load_plan(path: str | Path) -> Plan:
    """Read a plan JSON file.

    Raises:
        PlanError: One line: missing or unreadable file, not UTF-8, invalid JSON (with line and column), nesting
            too deep, or a bad field (named, e.g. ``plan.json: steps[3].path[17]: ...``).
    """
    p = Path(path)
    data = parse_json(read_text(p, PlanError), str(p), PlanError)
    return Plan.from_dict(data, where=str(p))
