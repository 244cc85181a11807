"""The scenario model: the workspace, the robot start, the boxes and their goals (DESIGN section 3).

A :class:`Scenario` is a tree of frozen dataclasses. Construction checks the structure (finite numbers, positive
sizes, unique ids, exactly one goal per object) and raises :class:`~relopush_env.errors.ScenarioError` naming the
field and the value; :meth:`Scenario.from_dict` builds one from parsed JSON or YAML (unknown keys are an error).
Geometric validity (everything inside the workspace, no overlaps, the robot clear of the boxes) is reported by
:meth:`Scenario.problems`, so that published instances that violate the model can still be loaded and named.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.checks import check_keys, check_number, show
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.geometry import (
    HALF_PI,
    BoolArray,
    Bounds,
    FloatArray,
    Pose,
    Rect,
    angle_diff_mod,
    outside_depth,
    overlap_depth,
    rect_corners,
    wrap_angle,
)
from relopush_env.robot import RobotSpec, load_robot_spec

#: Default goal tolerances for physics execution (DESIGN section 2); planner plans are exact.
GOAL_TOL_XY = 0.03
GOAL_TOL_YAW = 0.10
DEFAULT_BOX_SIZE = (0.15, 0.15)
#: Penetration below this depth (metres) is numerical noise, not an overlap.
OVERLAP_EPS = 1e-9


# --------------------------------------------------------------------------------------------------- checks

#: Largest magnitude of any number of a scenario (coordinates, sizes, angles): far beyond any room, and small
#: enough that the geometry's squares and sums stay exact to well below a micrometre.
MAX_MAGNITUDE = 1e6
#: Longest side of a workspace, metres (the planner's grids and the environment's observations are sized by it).
MAX_WORKSPACE_SIDE = 1000.0


def _number(value: Any, what: str) -> float:
    """A coordinate, size or angle of a scenario: a finite number of magnitude at most :data:`MAX_MAGNITUDE`."""
    return check_number(value, what, ScenarioError, limit=MAX_MAGNITUDE)


def _numbers(value: Any, n: int, what: str) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence | np.ndarray):
        raise ScenarioError(f"{what}: expected a list of {n} numbers, got {show(value)}")
    if len(value) != n:
        raise ScenarioError(f"{what}: expected a list of {n} numbers, got {len(value)}: {show(list(value))}")
    return tuple(_number(v, f"{what}[{i}]") for i, v in enumerate(value))


def _pose(value: Any, what: str) -> Pose:
    x, y, yaw = _numbers(value, 3, what)
    return Pose(x, y, yaw)


def check_name(value: Any, what: str) -> str:
    """An id or a name: a non-blank string of printable characters without surrounding spaces.

    Ids appear in messages, tables and file names; control characters, blank ids and ids that differ only by
    spaces would make those ambiguous.

    Raises:
        ScenarioError: ``"<what>: expected ..., got <value>"``.
    """
    if not isinstance(value, str) or not value.strip() or value != value.strip() or not value.isprintable():
        raise ScenarioError(
            f"{what}: expected a non-blank name of printable characters without surrounding spaces, got {show(value)}"
        )
    return value


def _spec_name(value: Any, what: str) -> str:
    """The name or file of a robot specification: a non-blank string of printable characters."""
    if not isinstance(value, str) or not value.strip() or not value.isprintable():
        raise ScenarioError(f"{what}: expected a robot configuration name or file, got {show(value)}")
    return value


def _sides(size: tuple[float, ...], what: str) -> tuple[float, float]:
    """A box size ``(along, across)`` whose both sides are positive."""
    if not (size[0] > 0.0 and size[1] > 0.0):
        raise ScenarioError(f"{what}: both sides must be > 0, got {list(size)}")
    return size[0], size[1]


def _sequence(value: Any, what: str) -> Sequence[Any]:
    if not isinstance(value, list | tuple):
        raise ScenarioError(f"{what}: expected a list, got {type(value).__name__} {show(value)}")
    return value


def _mapping(value: Any, what: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{what}: expected a mapping, got {type(value).__name__} {show(value)}")
    check_keys(value, what, (*required, *optional), required, ScenarioError)
    return value


# --------------------------------------------------------------------------------------------------- model


@dataclass(frozen=True)
class Workspace:
    """The axis-aligned workspace ``[x_min, x_max] x [y_min, y_max]``, metres."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self) -> None:
        for key in ("x_min", "y_min", "x_max", "y_max"):
            _number(getattr(self, key), f"workspace.{key}")
        for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not b > a:
                raise ScenarioError(f"workspace.{hi}: {hi} ({b!r}) must exceed {lo} ({a!r})")
            if b - a > MAX_WORKSPACE_SIDE:
                raise ScenarioError(
                    f"workspace.{hi}: the workspace is {b - a:g} m from {lo} to {hi}; at most {MAX_WORKSPACE_SIDE:g} m"
                    " is supported"
                )

    @property
    def bounds(self) -> Bounds:
        """``(x_min, y_min, x_max, y_max)``."""
        return Bounds(self.x_min, self.y_min, self.x_max, self.y_max)

    @property
    def width(self) -> float:
        """Extent along x, metres."""
        return self.x_max - self.x_min

    @property
    def height(self) -> float:
        """Extent along y, metres."""
        return self.y_max - self.y_min


@dataclass(frozen=True)
class RobotStart:
    """The robot's start pose (rear-axle centre) and the name or file of its specification."""

    pose: Pose
    spec: str = "mushr"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _pose(self.pose, "robot.pose"))
        _spec_name(self.spec, "robot.spec")


@dataclass(frozen=True)
class Box:
    """A rectangular box: centre pose and size ``(along its heading, across)``, metres.

    Pushing side ``k`` (0..3) means the robot pushes in direction ``theta + k pi/2`` from the opposite face.
    """

    id: str
    pose: Pose
    size: tuple[float, float] = DEFAULT_BOX_SIZE

    def __post_init__(self) -> None:
        check_name(self.id, "object id")
        object.__setattr__(self, "pose", _pose(self.pose, f"object {self.id!r} pose"))
        what = f"object {self.id!r} size"
        object.__setattr__(self, "size", _sides(_numbers(self.size, 2, what), what))

    @property
    def rect(self) -> Rect:
        """The box rectangle about its centre."""
        return Rect(self.size[0], self.size[1])

    @property
    def is_square(self) -> bool:
        """Whether both sides are equal (to a micrometre)."""
        return abs(self.size[0] - self.size[1]) < 1e-6

    @property
    def symmetry(self) -> float:
        """Rotation that maps the box onto itself: pi/2 for a square, pi for a rectangle, radians."""
        return HALF_PI if self.is_square else math.pi

    def half_extent(self, side: int) -> float:
        """Half extent of the box along the push direction of ``side`` (0..3), metres."""
        return 0.5 * self.size[side % 2]

    def push_heading(self, side: int, theta: float | None = None) -> float:
        """Push direction of ``side`` for the box at heading ``theta`` (default: its pose), radians."""
        th = self.pose.yaw if theta is None else theta
        return float(wrap_angle(th + side * HALF_PI))

    def corners(self, pose: ArrayLike | None = None) -> FloatArray:
        """Corners ``(..., 4, 2)`` of the box at ``pose`` (default: its own pose)."""
        return self.rect.corners(self.pose if pose is None else pose)

    def at(self, pose: ArrayLike) -> Box:
        """The same box at another pose."""
        p = np.asarray(pose, dtype=float)
        return replace(self, pose=Pose(float(p[0]), float(p[1]), float(wrap_angle(p[2]))))


@dataclass(frozen=True)
class Goal:
    """The goal pose of one object (its centre and heading, metres and radians)."""

    object: str
    pose: Pose

    def __post_init__(self) -> None:
        check_name(self.object, "goal object")
        object.__setattr__(self, "pose", _pose(self.pose, f"goal of {self.object!r} pose"))


@dataclass(frozen=True)
class Scenario:
    """A rearrangement instance: workspace, robot start, boxes and one goal per box.

    Attributes:
        name: Instance name, e.g. ``boss-8#0``.
        workspace: The workspace rectangle.
        robot: Robot start pose and specification name.
        objects: The boxes, in a fixed order.
        goals: One goal per box (any order in files; stored in the order of ``objects``).
    """

    name: str
    workspace: Workspace
    robot: RobotStart
    objects: tuple[Box, ...]
    goals: tuple[Goal, ...]
    _goal_index: dict[str, int] = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        check_name(self.name, "name")
        objects = tuple(self.objects)
        goals = tuple(self.goals)
        if not objects:
            raise ScenarioError(f"{self.name}: objects: a scenario needs at least one object")
        ids = [b.id for b in objects]
        for i, oid in enumerate(ids):
            if oid in ids[:i]:
                raise ScenarioError(f"{self.name}: objects[{i}]: duplicate object id {oid!r}")
        by_object: dict[str, Goal] = {}
        for i, g in enumerate(goals):
            if g.object not in ids:
                raise ScenarioError(f"{self.name}: goals[{i}]: object {g.object!r} is not one of {ids}")
            if g.object in by_object:
                raise ScenarioError(f"{self.name}: goals[{i}]: object {g.object!r} has more than one goal")
            by_object[g.object] = g
        missing = [oid for oid in ids if oid not in by_object]
        if missing:
            raise ScenarioError(f"{self.name}: goals: object {missing[0]!r} has no goal")
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "goals", tuple(by_object[oid] for oid in ids))
        object.__setattr__(self, "_goal_index", {oid: i for i, oid in enumerate(ids)})

    # ------------------------------------------------------------------ access

    @property
    def ids(self) -> tuple[str, ...]:
        """Object ids in order."""
        return tuple(b.id for b in self.objects)

    def box(self, object_id: str) -> Box:
        """The box with that id.

        Raises:
            ScenarioError: No such object.
        """
        try:
            return self.objects[self._goal_index[object_id]]
        except KeyError:
            raise ScenarioError(f"{self.name}: no object {object_id!r} (objects: {list(self.ids)})") from None

    def goal_of(self, object_id: str) -> Goal:
        """The goal of the object with that id."""
        self.box(object_id)
        return self.goals[self._goal_index[object_id]]

    @cached_property
    def robot_spec(self) -> RobotSpec:
        """The loaded robot specification named by ``robot.spec``.

        Raises:
            ConfigError: No such configuration, or a malformed one; the message names the scenario and the field.
        """
        try:
            return load_robot_spec(self.robot.spec)
        except ConfigError as exc:
            raise ConfigError(f"{self.name}: robot.spec: {exc}") from None

    def box_poses(self) -> FloatArray:
        """Box poses ``(n, 3)`` in object order."""
        return np.array([b.pose for b in self.objects], dtype=float)

    def goal_poses(self) -> FloatArray:
        """Goal poses ``(n, 3)`` in object order."""
        return np.array([g.pose for g in self.goals], dtype=float)

    def box_sizes(self) -> FloatArray:
        """Box sizes ``(n, 2)`` in object order."""
        return np.array([b.size for b in self.objects], dtype=float)

    def with_state(
        self, box_poses: ArrayLike | None = None, robot_pose: ArrayLike | None = None, name: str | None = None
    ) -> Scenario:
        """The same instance with other box poses ``(n, 3)`` and/or robot pose, e.g. a world-state snapshot."""
        objects = self.objects
        if box_poses is not None:
            poses = np.asarray(box_poses, dtype=float)
            if poses.shape != (len(objects), 3):
                raise ScenarioError(f"{self.name}: box_poses: expected shape ({len(objects)}, 3), got {poses.shape}")
            objects = tuple(b.at(p) for b, p in zip(objects, poses, strict=True))
        robot = self.robot
        if robot_pose is not None:
            rp = np.asarray(robot_pose, dtype=float)
            robot = replace(robot, pose=Pose(float(rp[0]), float(rp[1]), float(wrap_angle(rp[2]))))
        return replace(self, name=self.name if name is None else name, objects=objects, robot=robot)

    def at_goals(self, tol_xy: float = GOAL_TOL_XY, tol_yaw: float = GOAL_TOL_YAW) -> BoolArray:
        """Which boxes are at their goals (DESIGN section 2 tolerances), in object order."""
        sym = np.array([b.symmetry for b in self.objects])
        return at_goal(self.box_poses(), self.goal_poses(), sym, tol_xy, tol_yaw)

    # ------------------------------------------------------------------ validity

    def problems(self) -> tuple[str, ...]:
        """Violations of the scenario model (empty when the instance is valid).

        Checked: every box and goal inside the workspace, no two boxes or two goals overlapping, the robot
        footprint inside the workspace and clear of every box. Each message names the objects and the amount.
        """
        out: list[str] = []
        bounds = self.workspace.bounds
        sizes = self.box_sizes()
        for label, poses in (("object", self.box_poses()), ("goal of", self.goal_poses())):
            corners = rect_corners(poses, sizes[:, 0], sizes[:, 1])
            depth = outside_depth(corners, bounds)
            for i in np.flatnonzero(depth > OVERLAP_EPS):
                out.append(f"{label} {self.ids[i]!r} is partly outside the workspace (by {depth[i]:.3f} m)")
            pen = overlap_depth(corners[:, None], corners[None, :])
            for i, j in zip(*np.nonzero(np.triu(pen > OVERLAP_EPS, k=1)), strict=True):
                what = "objects" if label == "object" else "goals of"
                out.append(f"{what} {self.ids[i]!r} and {self.ids[j]!r} overlap (by {pen[i, j]:.3f} m)")
        try:
            spec = self.robot_spec
        except ConfigError as exc:
            return (*out, str(exc).removeprefix(f"{self.name}: "))
        robot = spec.footprint.corners(np.asarray(self.robot.pose))
        depth_r = float(outside_depth(robot, bounds))
        if depth_r > OVERLAP_EPS:
            out.append(f"robot footprint is partly outside the workspace (by {depth_r:.3f} m)")
        box_corners = rect_corners(self.box_poses(), sizes[:, 0], sizes[:, 1])
        hit = overlap_depth(robot[None], box_corners)
        for i in np.flatnonzero(hit > OVERLAP_EPS):
            out.append(f"robot footprint overlaps object {self.ids[i]!r} (by {hit[i]:.3f} m)")
        return tuple(out)

    @property
    def is_valid(self) -> bool:
        """Whether :meth:`problems` finds nothing."""
        return not self.problems()

    def require_valid(self) -> Scenario:
        """Return self, or raise :class:`ScenarioError` listing the problems."""
        probs = self.problems()
        if probs:
            raise ScenarioError(f"{self.name}: invalid scenario: " + "; ".join(probs))
        return self

    # ------------------------------------------------------------------ serialisation

    def to_dict(self) -> dict[str, Any]:
        """The scenario as JSON-able data (the DESIGN section 3 format)."""
        return {
            "name": self.name,
            "workspace": {
                "x_min": self.workspace.x_min,
                "y_min": self.workspace.y_min,
                "x_max": self.workspace.x_max,
                "y_max": self.workspace.y_max,
            },
            "robot": {"pose": list(self.robot.pose), "spec": self.robot.spec},
            "objects": [{"id": b.id, "pose": list(b.pose), "size": list(b.size)} for b in self.objects],
            "goals": [{"object": g.object, "pose": list(g.pose)} for g in self.goals],
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "scenario") -> Scenario:
        """Build a scenario from parsed JSON/YAML, rejecting unknown keys.

        Raises:
            ScenarioError: Naming the field (``objects[2].pose``) and the offending value.
        """
        d = _mapping(data, where, required=("workspace", "robot", "objects", "goals"), optional=("name",))
        ws = _mapping(d["workspace"], f"{where}: workspace", required=("x_min", "y_min", "x_max", "y_max"))
        bounds = {k: _number(ws[k], f"{where}: workspace.{k}") for k in ws}
        rb = _mapping(d["robot"], f"{where}: robot", required=("pose",), optional=("spec",))
        pose = _pose(rb["pose"], f"{where}: robot.pose")
        spec = _spec_name(rb.get("spec", "mushr"), f"{where}: robot.spec")
        try:
            load_robot_spec(spec)
        except ConfigError as exc:
            raise ScenarioError(f"{where}: robot.spec: {exc}") from None
        objects = []
        for i, o in enumerate(_sequence(d["objects"], f"{where}: objects")):
            om = _mapping(o, f"{where}: objects[{i}]", required=("id", "pose"), optional=("size",))
            size = _numbers(om.get("size", DEFAULT_BOX_SIZE), 2, f"{where}: objects[{i}].size")
            oid = check_name(om["id"], f"{where}: objects[{i}].id")
            sides = _sides(size, f"{where}: objects[{i}].size")
            objects.append(Box(oid, _pose(om["pose"], f"{where}: objects[{i}].pose"), sides))
        goals = []
        for i, g in enumerate(_sequence(d["goals"], f"{where}: goals")):
            gm = _mapping(g, f"{where}: goals[{i}]", required=("object", "pose"))
            goals.append(
                Goal(
                    check_name(gm["object"], f"{where}: goals[{i}].object"),
                    _pose(gm["pose"], f"{where}: goals[{i}].pose"),
                )
            )
        name = check_name(d.get("name", Path(where).stem), f"{where}: name")
        # The model's own checks (workspace extents, ids, one goal per object) name the field; this names the file.
        try:
            return cls(name, Workspace(**bounds), RobotStart(pose, spec), tuple(objects), tuple(goals))
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(), indent=2) + "\n"

    def digest(self) -> str:
        """A short hash of the content (everything but the name): the identity of a scenario in result tables."""
        content = self.to_dict()
        del content["name"]
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


def at_goal(
    poses: ArrayLike,
    goal_poses: ArrayLike,
    symmetry: ArrayLike = HALF_PI,
    tol_xy: float = GOAL_TOL_XY,
    tol_yaw: float = GOAL_TOL_YAW,
) -> BoolArray:
    """Whether box poses are at goal poses (DESIGN section 2).

    A box is at its goal when its centre is within ``tol_xy`` metres and its heading within ``tol_yaw`` radians
    modulo the box ``symmetry`` (pi/2 for squares, pi for rectangles). Broadcasts over ``(..., 3)``.
    """
    p = np.asarray(poses, dtype=float)
    g = np.asarray(goal_poses, dtype=float)
    dxy = np.hypot(p[..., 0] - g[..., 0], p[..., 1] - g[..., 1])
    dyaw = angle_diff_mod(p[..., 2], g[..., 2], np.asarray(symmetry, dtype=float))
    return np.asarray((dxy <= tol_xy) & (dyaw <= tol_yaw))
