"""The legacy instance format of the published benchmarks: one instance per line (DESIGN section 3.1).

A line is ``mo:<id>,<x>,<y>,<yaw>,<n_sides>;...!robot:<x>,<y>,<yaw>!goal:<id>,<x>,<y>,<yaw>,<n_sides>;...
!assign:<object>,<goal>;...`` (``relopush_env/data/benchmarks/README.md``). The format stores neither the
workspace nor the box sizes: the reader is told them (the published families of
:mod:`relopush_env.scenario.catalogue` know theirs).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from relopush_env.checks import check_number, show
from relopush_env.errors import ScenarioError
from relopush_env.geometry import Pose
from relopush_env.reading import read_text
from relopush_env.scenario.catalogue import BOSS_WORKSPACE
from relopush_env.scenario.model import (
    DEFAULT_BOX_SIZE,
    MAX_MAGNITUDE,
    Box,
    Goal,
    RobotStart,
    Scenario,
    Workspace,
    check_name,
)
from relopush_env.scenario.selection import Selection, describe_range, select_indices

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
            raise ScenarioError(f"{name}: section {show(part)} has no 'name:' prefix")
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
                raise ScenarioError(f"{name}: {section} entry {k} {show(e)}: expected {width} comma-separated fields")
            for f in fields[:ids]:
                check_name(f, f"{name}: {section} entry {k}: id")
            out.append(fields)
        return out

    def num(s: str, what: str) -> float:
        try:
            v: float | None = float(s)
        except ValueError:
            v = None  # no number: the check says so, showing the text
        return check_number(v, f"{name}: {what}", ScenarioError, limit=MAX_MAGNITUDE, text=s)

    def sides(s: str, what: str) -> None:
        if s != "4":
            raise ScenarioError(f"{name}: {what}: only boxes with 4 pushing sides are supported, got n_sides={s!r}")

    objects = []
    for f in entries("mo", 5, 1):
        sides(f[4], f"mo {f[0]!r}")
        objects.append(Box(f[0], Pose(*(num(v, f"mo {f[0]!r}") for v in f[1:4])), box_size))
    robot_fields = [v.strip() for v in body["robot"].split(",")]
    if len(robot_fields) != 3:
        raise ScenarioError(f"{name}: robot: expected x,y,yaw, got {show(body['robot'])}")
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
            raise ScenarioError(f"{p}: no instance #{i} ({describe_range(len(lines))})")
        out.append(parse_legacy_line(lines[i], f"{prefix}#{i}", workspace, robot_spec))
    return out


def read_legacy_selection(
    path: Path, selection: Selection, target: str, family: str, workspace: Workspace, robot_spec: str
) -> list[Scenario]:
    """Read the instances a selection names in a legacy file (:func:`~relopush_env.scenario.selection.select_indices`).

    Args:
        path: The file.
        selection: Every instance (``None``), an index, or a slice.
        target: The target as written, for messages (``boss-8#5:2``).
        family: Name prefix: line ``i`` becomes the scenario ``<family>#<i>``.
        workspace: Workspace of every instance.
        robot_spec: Robot configuration name.

    Raises:
        ScenarioError: Unreadable file, a selection that names no instance (naming ``target`` and the instances
            there are), or a malformed line (named ``<family>#<i>``).
    """
    lines = _legacy_lines(path)
    idx = select_indices(selection, len(lines), target)
    return [parse_legacy_line(lines[i], f"{family}#{i}", workspace, robot_spec) for i in idx]


def _legacy_lines(path: Path) -> list[str]:
    """The lines of a legacy file, without the blank lines at its end."""
    lines = read_text(path, ScenarioError).splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    return lines
