"""Scenarios: the workspace, the robot start, the boxes and their goals (DESIGN section 3).

A :class:`Scenario` is a tree of frozen dataclasses, loaded from JSON or YAML (unknown keys are an error), from a
line of the legacy format of the published benchmarks, or from the shipped benchmark families by name::

    load_scenario("boss-13#7")            # line 7 of the shipped 13-object BOSS family
    load_scenarios("icra-4")              # every instance of a family
    load_scenarios("boss-8#0:20")         # a slice of it
    load_scenario("my/instances.txt#3")   # line 3 of a legacy file (BOSS workspace, mushr robot)
    load_scenario("tests/data/one_box.json")

Construction checks the structure (finite numbers, positive sizes, unique ids, exactly one goal per object) and
raises :class:`~relopush_env.errors.ScenarioError` naming the field and the value. Geometric validity
(everything inside the workspace, no overlaps, the robot clear of the boxes) is reported by
:meth:`Scenario.problems`, so that published instances that violate the model can still be loaded and named.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
import yaml
from numpy.typing import ArrayLike

from relopush_env.config import check_choice, check_fields, check_range
from relopush_env.errors import ConfigError, ScenarioError
from relopush_env.files import atomic_write_text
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
    rects_overlap,
    wrap_angle,
)
from relopush_env.reading import parse_json, parse_yaml, read_text
from relopush_env.robot import RobotSpec, load_robot_spec

#: Default goal tolerances for physics execution (DESIGN section 2); planner plans are exact.
GOAL_TOL_XY = 0.03
GOAL_TOL_YAW = 0.10
DEFAULT_BOX_SIZE = (0.15, 0.15)
#: Penetration below this depth (metres) is numerical noise, not an overlap.
OVERLAP_EPS = 1e-9


# --------------------------------------------------------------------------------------------------- parsing helpers

#: Largest magnitude of any number of a scenario (coordinates, sizes, angles): far beyond any room, and small
#: enough that the geometry's squares and sums stay exact to well below a micrometre.
MAX_MAGNITUDE = 1e6
#: Longest side of a workspace, metres (the planner's grids and the environment's observations are sized by it).
MAX_WORKSPACE_SIDE = 1000.0


def _show(value: Any) -> str:
    """``repr`` of a value cut to 40 characters, for messages."""
    try:
        text = repr(value)
    except (RecursionError, ValueError):  # nested too deeply; an integer of too many digits
        return f"a {type(value).__name__} too large to show"
    return text if len(text) <= 40 else text[:37] + "..."


def _check_finite(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ScenarioError(f"{what}: expected a number, got {_show(value)}")
    try:
        v = float(value)
    except OverflowError:  # an integer beyond the float range
        v = math.inf
    if not math.isfinite(v):
        raise ScenarioError(f"{what}: expected a finite number, got {_show(value)}")
    if abs(v) > MAX_MAGNITUDE:
        raise ScenarioError(f"{what}: expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {_show(value)}")
    return v


def _number(value: Any, what: str) -> float:
    return _check_finite(value, what)


def _numbers(value: Any, n: int, what: str) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence | np.ndarray):
        raise ScenarioError(f"{what}: expected a list of {n} numbers, got {_show(value)}")
    if len(value) != n:
        raise ScenarioError(f"{what}: expected a list of {n} numbers, got {len(value)}: {_show(list(value))}")
    return tuple(_check_finite(v, f"{what}[{i}]") for i, v in enumerate(value))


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
            f"{what}: expected a non-blank name of printable characters without surrounding spaces, got {_show(value)}"
        )
    return value


def _string(value: Any, what: str) -> str:
    return check_name(value, what)


def _sequence(value: Any, what: str) -> Sequence[Any]:
    if not isinstance(value, list | tuple):
        raise ScenarioError(f"{what}: expected a list, got {type(value).__name__} {_show(value)}")
    return value


def _mapping(value: Any, what: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{what}: expected a mapping, got {type(value).__name__} {_show(value)}")
    for key in value:
        if key not in required and key not in optional:
            known = ", ".join([*required, *optional])
            raise ScenarioError(f"{what}: unknown key {_show(key)} (known keys: {known})")
    for key in required:
        if key not in value:
            raise ScenarioError(f"{what}: missing key {key!r}")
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
            _check_finite(getattr(self, key), f"workspace.{key}")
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
        if not isinstance(self.spec, str) or not self.spec.strip() or not self.spec.isprintable():
            raise ScenarioError(f"robot.spec: expected a robot configuration name or file, got {_show(self.spec)}")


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
        size = _numbers(self.size, 2, f"object {self.id!r} size")
        if not (size[0] > 0.0 and size[1] > 0.0):
            raise ScenarioError(f"object {self.id!r} size: both sides must be > 0, got {list(size)}")
        object.__setattr__(self, "size", (size[0], size[1]))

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
        spec = rb.get("spec", "mushr")
        if not isinstance(spec, str) or not spec.strip() or not spec.isprintable():
            raise ScenarioError(f"{where}: robot.spec: expected a robot configuration name or file, got {_show(spec)}")
        try:
            load_robot_spec(spec)
        except ConfigError as exc:
            raise ScenarioError(f"{where}: robot.spec: {exc}") from None
        objects = []
        for i, o in enumerate(_sequence(d["objects"], f"{where}: objects")):
            om = _mapping(o, f"{where}: objects[{i}]", required=("id", "pose"), optional=("size",))
            size = _numbers(om.get("size", DEFAULT_BOX_SIZE), 2, f"{where}: objects[{i}].size")
            oid = _string(om["id"], f"{where}: objects[{i}].id")
            if not (size[0] > 0.0 and size[1] > 0.0):
                raise ScenarioError(f"{where}: objects[{i}].size: both sides must be > 0, got {list(size)}")
            objects.append(Box(oid, _pose(om["pose"], f"{where}: objects[{i}].pose"), (size[0], size[1])))
        goals = []
        for i, g in enumerate(_sequence(d["goals"], f"{where}: goals")):
            gm = _mapping(g, f"{where}: goals[{i}]", required=("object", "pose"))
            goals.append(
                Goal(
                    _string(gm["object"], f"{where}: goals[{i}].object"),
                    _pose(gm["pose"], f"{where}: goals[{i}].pose"),
                )
            )
        name = _string(d.get("name", Path(where).stem), f"{where}: name")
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


# --------------------------------------------------------------------------------------------------- families


@dataclass(frozen=True)
class Family:
    """A shipped benchmark family: a legacy instance file and the setting its instances are planned in.

    Attributes:
        name: Family name, e.g. ``boss-13``.
        file: The instance file, relative to the shipped ``data/benchmarks`` folder.
        workspace: Workspace of every instance.
        robot_spec: Robot configuration of the experiments.
        paper: Where the instances come from.
    """

    name: str
    file: str
    workspace: Workspace
    robot_spec: str
    paper: str

    @property
    def path(self) -> Path:
        """Absolute path of the instance file."""
        return benchmarks_dir() / self.file


#: 4.0 x 5.2 m: the workspace of the ReloPush-BOSS experiments.
BOSS_WORKSPACE = Workspace(0.0, 0.0, 4.0, 5.2)
#: 4.0 x 5.4 m: the map of the ReloPush (ICRA 2025) planner code.
ICRA_WORKSPACE = Workspace(0.0, 0.0, 4.0, 5.4)

_BOSS = "ReloPush-BOSS (RA-L 2026)"
_ICRA = "ReloPush (ICRA 2025)"
FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family("icra-2", "icra/data_2o1r.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-3", "icra/data_3o_2.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-4", "icra/data_4o.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-5", "icra/data_5o.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-6", "icra/data_6o2.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("icra-8", "icra/data_8o.txt", ICRA_WORKSPACE, "mushr-icra", _ICRA),
        Family("boss-8", "boss/ReloPush-BOSS_8_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
        Family("boss-10", "boss/ReloPush-BOSS_10_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
        Family("boss-12", "boss/ReloPush-BOSS_12_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
        Family("boss-13", "boss/ReloPush-BOSS_13_objects.txt", BOSS_WORKSPACE, "mushr", _BOSS),
    )
}


def benchmarks_dir() -> Path:
    """The shipped copy of the published benchmark instances (with its provenance README)."""
    return Path(str(resources.files("relopush_env").joinpath("data", "benchmarks")))


# --------------------------------------------------------------------------------------------------- legacy


_LEGACY_SECTIONS = ("mo", "robot", "goal", "assign")


def parse_legacy_line(
    line: str,
    name: str,
    workspace: Workspace = BOSS_WORKSPACE,
    robot_spec: str = "mushr",
    box_size: tuple[float, float] = DEFAULT_BOX_SIZE,
) -> Scenario:
    """Parse one line of the legacy benchmark format into a scenario.

    The format (``benchmarks/README.md``) is
    ``mo:<id>,<x>,<y>,<yaw>,<n_sides>;...!robot:<x>,<y>,<yaw>!goal:<id>,<x>,<y>,<yaw>,<n_sides>;...!assign:<object>,<goal>;...``.

    Args:
        line: The line (surrounding whitespace is ignored).
        name: Scenario name, also used in error messages (``boss-8#3``).
        workspace: The workspace (the format does not store it).
        robot_spec: Robot configuration name.
        box_size: Size of every box (0.15 m squares in the published files).

    Raises:
        ScenarioError: Naming the section, the entry and the value.
    """
    text = line.strip()
    if not text:
        raise ScenarioError(f"{name}: empty line")
    parts = text.split("!")
    keys = []
    body: dict[str, str] = {}
    for part in parts:
        key, sep, rest = part.partition(":")
        if not sep:
            raise ScenarioError(f"{name}: section {_show(part)} has no 'name:' prefix")
        keys.append(key)
        body[key] = rest
    if tuple(keys) != _LEGACY_SECTIONS:
        raise ScenarioError(
            f"{name}: expected sections {':..!'.join(_LEGACY_SECTIONS)}:.., got {', '.join(keys) or 'none'}"
        )

    def entries(section: str, width: int, ids: int) -> list[list[str]]:
        raw = [e for e in body[section].split(";") if e.strip()]
        out = []
        for k, e in enumerate(raw):
            fields = [f.strip() for f in e.split(",")]
            if len(fields) != width:
                raise ScenarioError(f"{name}: {section} entry {k} {_show(e)}: expected {width} comma-separated fields")
            for f in fields[:ids]:
                check_name(f, f"{name}: {section} entry {k}: id")
            out.append(fields)
        return out

    def num(s: str, what: str) -> float:
        try:
            v = float(s)
        except ValueError:
            raise ScenarioError(f"{name}: {what}: expected a number, got {_show(s)}") from None
        if not math.isfinite(v):
            raise ScenarioError(f"{name}: {what}: expected a finite number, got {_show(s)}")
        if abs(v) > MAX_MAGNITUDE:
            raise ScenarioError(
                f"{name}: {what}: expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {_show(s)}"
            )
        return v

    def sides(s: str, what: str) -> None:
        if s != "4":
            raise ScenarioError(f"{name}: {what}: only boxes with 4 pushing sides are supported, got n_sides={s!r}")

    objects = []
    for f in entries("mo", 5, 1):
        sides(f[4], f"mo {f[0]!r}")
        objects.append(Box(f[0], Pose(*(num(v, f"mo {f[0]!r}") for v in f[1:4])), box_size))
    robot_fields = [v.strip() for v in body["robot"].split(",")]
    if len(robot_fields) != 3:
        raise ScenarioError(f"{name}: robot: expected x,y,yaw, got {_show(body['robot'])}")
    robot = RobotStart(Pose(*(num(v, "robot") for v in robot_fields)), robot_spec)
    goal_poses: dict[str, Pose] = {}
    for f in entries("goal", 5, 1):
        sides(f[4], f"goal {f[0]!r}")
        if f[0] in goal_poses:
            raise ScenarioError(f"{name}: goal {f[0]!r} is listed twice")
        goal_poses[f[0]] = Pose(*(num(v, f"goal {f[0]!r}") for v in f[1:4]))
    goals = []
    used: set[str] = set()
    for obj, goal in entries("assign", 2, 2):
        if goal not in goal_poses:
            raise ScenarioError(f"{name}: assign {obj},{goal}: no goal named {goal!r}")
        if goal in used:
            raise ScenarioError(f"{name}: assign {obj},{goal}: goal {goal!r} is assigned twice")
        used.add(goal)
        goals.append(Goal(obj, goal_poses[goal]))
    return Scenario(name, workspace, robot, tuple(objects), tuple(goals))


def read_legacy_file(
    path: str | Path,
    family: str | None = None,
    workspace: Workspace = BOSS_WORKSPACE,
    robot_spec: str = "mushr",
    indices: Iterable[int] | None = None,
) -> list[Scenario]:
    """Read instances of a legacy file: line ``i`` becomes the scenario ``<family>#<i>``.

    Args:
        path: The file.
        family: Name prefix (default: the file's stem).
        workspace: Workspace of every instance.
        robot_spec: Robot configuration name.
        indices: Line indices to read (default: all).

    Raises:
        ScenarioError: Unreadable file, a file without instances, an index out of range, or a malformed line
            (named ``<family>#<i>``).
    """
    p = Path(path)
    prefix = family or p.stem
    lines = _legacy_lines(p)
    wanted = select_indices(None, len(lines), str(p)) if indices is None else list(indices)
    out = []
    for i in wanted:
        if not 0 <= i < len(lines):
            raise ScenarioError(f"{p}: no instance #{i} ({_valid_range(len(lines))})")
        out.append(parse_legacy_line(lines[i], f"{prefix}#{i}", workspace, robot_spec))
    return out


# --------------------------------------------------------------------------------------------------- loading

_TARGET = re.compile(r"^(?P<base>.+?)(?:#(?P<sel>[^#]*))?$")


def _selection(sel: str | None, target: str) -> slice | int | None:
    if sel is None:
        return None
    m = re.fullmatch(r"\s*(-?\d+)\s*", sel)
    if m:
        return int(m.group(1))
    m = re.fullmatch(r"\s*(-?\d*)\s*:\s*(-?\d*)\s*", sel)
    if m:
        return slice(int(m.group(1)) if m.group(1) else None, int(m.group(2)) if m.group(2) else None)
    raise ScenarioError(f"{target}: bad instance selector #{_show(sel)}: expected #i or #start:stop")


def _valid_range(size: int) -> str:
    if size == 0:
        return "there are none"
    return f"there are {size}, #0 to #{size - 1}" if size > 1 else "there is 1, #0"


def select_indices(selection: slice | int | None, size: int, target: str) -> Sequence[int]:
    """The indices a selection names among ``size`` instances: all (``None``), ``#i`` or ``#start:stop``.

    Indices count from 0 and never wrap: ``#-1`` is an error, not the last instance. A slice's stop may lie
    beyond the end (``#0:500`` of 100 instances names all 100), but a selection that names nothing is an error.

    Args:
        selection: ``None`` (every instance), an index, or a slice without a step.
        size: Number of instances.
        target: The target as written, for messages (``boss-8#5:2``).

    Raises:
        ScenarioError: Naming the target and the valid range: no instances at all, a negative index or bound, an
            index at or beyond ``size``, or a slice that names no instance.
    """
    if selection is None:
        if size == 0:
            raise ScenarioError(f"{target}: holds no instance (the file is empty)")
        return range(size)
    if isinstance(selection, int):
        if not 0 <= selection < size:
            raise ScenarioError(f"{target}: no instance #{selection} ({_valid_range(size)})")
        return [selection]
    for bound in (selection.start, selection.stop):
        if bound is not None and bound < 0:
            raise ScenarioError(
                f"{target}: instance numbers count from 0 and never from the end, got {bound} ({_valid_range(size)})"
            )
    indices = range(size)[selection]
    if not indices:
        raise ScenarioError(f"{target}: the selection would name no instance ({_valid_range(size)})")
    return indices


def load_scenarios(target: str | Path) -> list[Scenario]:
    """Load the scenarios a target names (at least one).

    Targets: a family (``boss-8``, every instance; or a generated family such as ``gen-eval-8``, see
    :mod:`relopush_env.families`), ``family#i``, ``family#a:b`` (a slice), a legacy ``.txt`` file (optionally
    ``#i`` or ``#a:b``), or a ``.json`` / ``.yaml`` scenario file. Indices count from 0 (:func:`select_indices`).

    Raises:
        ScenarioError: Unknown family, missing file, bad selector, a selection or file that names no instance,
            malformed content; the message names it.
    """
    text = str(target)
    m = _TARGET.match(text)
    if m is None:
        raise ScenarioError(f"empty scenario target {text!r}")
    base, sel = m.group("base"), _selection(m.group("sel"), text)
    if base in FAMILIES:
        fam = FAMILIES[base]
        return _select_legacy(fam.path, sel, text, fam.name, fam.workspace, fam.robot_spec)
    # Generated families are built on the generator of this module, so their module imports this one.
    from relopush_env.families import family_names, load_family

    if base in family_names():
        return load_family(base).instances(sel)
    path = Path(base)
    suffix = path.suffix.lower()
    if suffix in (".json", ".yaml", ".yml"):
        if sel is not None:
            raise ScenarioError(f"{text}: a {suffix} file holds one scenario; drop the #selector")
        return [load_scenario_file(path)]
    if suffix == ".txt":
        return _select_legacy(path, sel, text, path.stem, BOSS_WORKSPACE, "mushr")
    fams = ", ".join((*FAMILIES, *family_names()))
    raise ScenarioError(
        f"unknown scenario target {_show(text)}: expected a family ({fams}), family#i, or a .json/.yaml/.txt file"
    )


def load_scenario(target: str | Path) -> Scenario:
    """Load exactly one scenario (``boss-13#7``, ``file.json``, ``file.txt#3``).

    Raises:
        ScenarioError: The target names no scenario or more than one.
    """
    found = load_scenarios(target)
    if len(found) != 1:
        raise ScenarioError(f"{target}: names {len(found)} scenarios; select one with #i")
    return found[0]


def _select_legacy(
    path: Path, sel: slice | int | None, target: str, family: str, workspace: Workspace, spec: str
) -> list[Scenario]:
    lines = _legacy_lines(path)
    idx = select_indices(sel, len(lines), target)
    return [parse_legacy_line(lines[i], f"{family}#{i}", workspace, spec) for i in idx]


def _legacy_lines(path: Path) -> list[str]:
    """The lines of a legacy file, without the blank lines at its end."""
    lines = read_text(path, ScenarioError).splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    return lines


def load_scenario_file(path: str | Path) -> Scenario:
    """Load a scenario from a ``.json``, ``.yaml`` or ``.yml`` file.

    Raises:
        ScenarioError: One line naming the file: unreadable or not UTF-8, syntax errors (with line and column),
            nesting too deep, and model violations (naming the field).
    """
    p = Path(path)
    text = read_text(p, ScenarioError)
    if p.suffix.lower() == ".json":
        data = parse_json(text, str(p), ScenarioError)
    else:
        data = parse_yaml(text, str(p), ScenarioError)
    return Scenario.from_dict(data, where=str(p))


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write a scenario as JSON (``.json``) or YAML (``.yaml``/``.yml``), atomically."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        return atomic_write_text(p, scenario.to_json())
    if suffix in (".yaml", ".yml"):
        return atomic_write_text(p, yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    raise ScenarioError(f"{p}: unknown scenario file type {suffix!r}: use .json, .yaml or .yml")


# --------------------------------------------------------------------------------------------------- generator

GoalPlacement = Literal["walls", "inside", "mixed"]


@dataclass(frozen=True)
class GeneratorConfig:
    """Settings of the random instance generator (lengths in metres).

    Attributes:
        n_boxes: Number of boxes.
        workspace: ``[x_min, y_min, x_max, y_max]``.
        box_size: Size of every box.
        clearance: Least gap between any two boxes, and between any two goals.
        wall_margin: Least gap between a box (start or goal) and the workspace boundary.
        start_margin: Least gap between a box's start and the boundary, if larger than ``wall_margin`` (a box
            started in a corner often cannot be pushed at all: the robot has no room behind it).
        goals: ``walls``: goals in a band along the walls; ``inside``: anywhere; ``mixed``: each goal either.
        wall_band: Width of the band along the walls where ``walls`` goals are placed (beyond ``wall_margin``).
        robot_pose: Fixed robot start ``[x, y, yaw]``, or ``None`` to draw a free one.
        robot_clearance: Least gap between the robot footprint and any box at the start.
        robot_spec: Robot configuration name.
        goal_on_start: Whether a goal may overlap another box's start (which then must be cleared first).
        max_attempts: Placement attempts per item before giving up.
    """

    n_boxes: int = 4
    workspace: tuple[float, float, float, float] = (0.0, 0.0, 4.0, 5.2)
    box_size: tuple[float, float] = DEFAULT_BOX_SIZE
    clearance: float = 0.3
    wall_margin: float = 0.2
    start_margin: float = 0.0
    goals: GoalPlacement = "mixed"
    wall_band: float = 0.3
    robot_pose: tuple[float, float, float] | None = None
    robot_clearance: float = 0.3
    robot_spec: str = "mushr"
    goal_on_start: bool = True
    max_attempts: int = 2000

    def __post_init__(self) -> None:
        check_fields(self, "generator", ("n_boxes", "max_attempts"), 1, integer=True)
        check_fields(self, "generator", ("clearance", "wall_margin", "start_margin", "wall_band", "robot_clearance"),
                     0.0)  # fmt: skip
        for i, size in enumerate(self.box_size):
            check_range("generator", f"box_size[{i}]", size, 0.0, open_low=True)
        check_choice("generator", "goals", self.goals, get_args(GoalPlacement))
        Workspace(*self.workspace)


def generate_scenario(
    rng: np.random.Generator, config: GeneratorConfig | None = None, name: str = "random"
) -> Scenario:
    """Draw a valid random instance (dense placements by rejection sampling).

    Starts are drawn anywhere inside the workspace (``wall_margin`` from the walls, ``clearance`` apart); goals
    along the walls, inside, or either, per ``config.goals``; the robot start, unless fixed, is drawn clear of the
    boxes. Every draw comes from ``rng``, so the same generator state gives the same instance. The result passes
    :meth:`Scenario.problems` (it says nothing about solvability).

    Raises:
        ScenarioError: The boxes do not fit with these clearances within ``max_attempts`` draws per item.
    """
    cfg = config or GeneratorConfig()
    ws = Workspace(*cfg.workspace)
    sx, sy = cfg.box_size
    circ = 0.5 * math.hypot(sx, sy)
    spec = load_robot_spec(cfg.robot_spec)

    def corners(p: ArrayLike) -> FloatArray:
        return rect_corners(np.asarray(p, dtype=float), sx, sy)

    def inside(c: FloatArray, margin: float = cfg.wall_margin) -> bool:
        return bool(outside_depth(c, ws.bounds) <= -margin)

    def clear_of(c: FloatArray, placed: list[FloatArray], gap: float) -> bool:
        if not placed:
            return True
        return not bool(rects_overlap(c[None], np.stack(placed), gap).any())

    def draw_inside(margin: float = cfg.wall_margin) -> FloatArray:
        lo = circ + margin
        x = rng.uniform(ws.x_min + lo, ws.x_max - lo) if ws.width > 2 * lo else rng.uniform(ws.x_min, ws.x_max)
        y = rng.uniform(ws.y_min + lo, ws.y_max - lo) if ws.height > 2 * lo else rng.uniform(ws.y_min, ws.y_max)
        return np.array([x, y, rng.uniform(-math.pi, math.pi)])

    def draw_wall() -> FloatArray:
        wall = int(rng.integers(4))
        d = cfg.wall_margin + 0.5 * max(sx, sy) + rng.uniform(0.0, cfg.wall_band)
        along_x = rng.uniform(ws.x_min + d, ws.x_max - d)
        along_y = rng.uniform(ws.y_min + d, ws.y_max - d)
        x, y = [
            (along_x, ws.y_min + d),
            (ws.x_max - d, along_y),
            (along_x, ws.y_max - d),
            (ws.x_min + d, along_y),
        ][wall]
        return np.array([x, y, rng.uniform(-math.pi, math.pi)])

    def place(
        draw: Any, placed: list[FloatArray], avoid: list[FloatArray], what: str, margin: float = cfg.wall_margin
    ) -> FloatArray:
        for _ in range(cfg.max_attempts):
            p = draw()
            c = corners(p)
            if inside(c, margin) and clear_of(c, placed, cfg.clearance) and clear_of(c, avoid, OVERLAP_EPS):
                placed.append(c)
                return np.asarray(p)
        raise ScenarioError(
            f"generator: could not place {what} in {cfg.max_attempts} attempts"
            f" (n_boxes={cfg.n_boxes}, clearance={cfg.clearance}, wall_margin={cfg.wall_margin})"
        )

    start_c: list[FloatArray] = []
    start_margin = max(cfg.wall_margin, cfg.start_margin)
    starts = [
        place(lambda: draw_inside(start_margin), start_c, [], f"box {i + 1}", start_margin) for i in range(cfg.n_boxes)
    ]
    goal_c: list[FloatArray] = []
    goals = []
    for i in range(cfg.n_boxes):
        mode = cfg.goals if cfg.goals != "mixed" else ("walls" if rng.random() < 0.5 else "inside")
        avoid = [] if cfg.goal_on_start else start_c
        goals.append(place(draw_wall if mode == "walls" else draw_inside, goal_c, avoid, f"goal {i + 1}"))

    robot_rect = spec.footprint
    if cfg.robot_pose is not None:
        robot = np.asarray(cfg.robot_pose, dtype=float)
    else:
        for _ in range(cfg.max_attempts):
            cand = np.array(
                [
                    rng.uniform(ws.x_min, ws.x_max),
                    rng.uniform(ws.y_min, ws.y_max),
                    rng.uniform(-math.pi, math.pi),
                ]
            )
            rc = robot_rect.corners(cand)
            if bool(outside_depth(rc, ws.bounds) <= -cfg.wall_margin) and clear_of(rc, start_c, cfg.robot_clearance):
                robot = cand
                break
        else:
            raise ScenarioError(f"generator: no free robot start found in {cfg.max_attempts} attempts")
    objects = tuple(Box(f"b{i + 1}", Pose(*map(float, p)), (sx, sy)) for i, p in enumerate(starts))
    goal_t = tuple(Goal(f"b{i + 1}", Pose(*map(float, g))) for i, g in enumerate(goals))
    scenario = Scenario(name, ws, RobotStart(Pose(*map(float, robot)), cfg.robot_spec), objects, goal_t)
    return scenario.require_valid()
