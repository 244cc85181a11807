"""Witnessed instances: goals made by pushes, shipped with the pushes that made them (docs/design.md 3.7).

A witnessed family (``dense-20``) draws box starts like a generated family, then makes its goals by executing a
random sequence of valid pushes with the planner's own motion model (:mod:`planner.witness`); each box's goal is
where the sequence leaves it. The pushes are the *witness*: a plan the validator accepts is rebuilt from them, so
every instance is solvable and a planner that fails on it fails by its own fault.

Generation needs the planner, which this package never imports, so families are generated once
(``relopush families generate NAME``) and shipped as package data, one gzip-compressed JSON file per family in
``relopush_env/data/families/``. This module holds the settings of the push sequence (:class:`WitnessConfig`),
the compact witness (:class:`WitnessPush`: which box, from which side, to which centre and robot heading; the
push path follows), and the reading and writing of the family files.
"""

from __future__ import annotations

import gzip
import json
import math
import statistics
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from relopush_env.config import check_fields, check_range
from relopush_env.errors import ScenarioError
from relopush_env.files import atomic_write_bytes
from relopush_env.geometry import Pose, overlap_depth, rect_corners
from relopush_env.scenario.model import OVERLAP_EPS, Box, Goal, RobotStart, Scenario, Workspace

#: Format tag of the family files.
FORMAT = "relopush-witnessed/1"
#: Decimals kept of drawn numbers, the starts and push targets (0.1 mm, 0.1 mrad). They are rounded when drawn,
#: so the file holds them exactly and the compact form loses nothing.
DRAWN_DECIMALS = 4
#: Decimals kept of the goals (computed end poses of the witness; 1 um is far inside the validator's 1 mm).
GOAL_DECIMALS = 6


@dataclass(frozen=True)
class WitnessConfig:
    """How the push sequence of a witnessed family is drawn (lengths in metres, angles in radians).

    Every box gets one move, a share ``twice`` of them (drawn) a second; the moves are shuffled and executed in
    that order. A move draws ``candidates`` pushes of the box from the sides the robot can approach: straight
    slides along the side's push direction and, with probability ``1 - straight``, Dubins pushes at ``r_push`` to
    a drawn pose. Pushes that leave the room, hit a box, end near the box's start or near another box are dropped;
    the robot's approach to the first of the others that it can reach is the transit. A move that finds none is
    tried again later (other boxes may move out of its way); a box still stuck after a while hands an extra move
    to the box most often in its way.

    Attributes:
        twice: Share of the boxes scheduled for a second move.
        max_moves: Most moves of one box (extra moves of boxes in the way included).
        straight: Probability that a drawn push is a straight slide.
        vacated: Probability that a Dubins push aims at a place another box left earlier in the sequence.
        push_length: Least and largest distance from the box to a drawn target.
        max_push_length: Longest pushing path kept.
        bearing_spread: Largest angle between a side's push direction and the line to a Dubins push's target.
        heading_spread: Largest angle between that line and the robot heading at the end of the push.
        vacated_jitter: Standard deviation of the offset of an aimed target from the vacated place.
        min_displacement: Least distance of a pushed box's centre from its start at the end of every push.
        goal_gap: Least gap between a pushed box at the end of a push and every other box.
        candidates: Pushes drawn per attempt of a move.
        transits: Approaches tried per attempt (the robot's transit to the pre-push pose).
        deferrals: Attempts of one move before the instance is drawn again (a box that moved before keeps its
            earlier moves instead).
        min_enabled: Least pushes per instance that pass where another box stood before it moved.
    """

    twice: float = 0.3
    max_moves: int = 3
    straight: float = 0.4
    vacated: float = 0.5
    push_length: tuple[float, float] = (0.3, 2.0)
    max_push_length: float = 3.0
    bearing_spread: float = 1.2
    heading_spread: float = 1.0
    vacated_jitter: float = 0.05
    min_displacement: float = 0.4
    goal_gap: float = 0.2
    candidates: int = 128
    transits: int = 3
    deferrals: int = 6
    min_enabled: int = 1

    def __post_init__(self) -> None:
        owner = "witness"
        check_fields(self, owner, ("twice", "straight", "vacated"), 0.0, 1.0)
        check_fields(self, owner, ("max_moves", "candidates", "transits", "deferrals"), 1, integer=True)
        check_range(owner, "min_enabled", self.min_enabled, 0, integer=True)
        check_range(owner, "push_length[0]", self.push_length[0], 0.0, open_low=True)
        check_range(owner, "push_length[1]", self.push_length[1], self.push_length[0])
        check_range(owner, "max_push_length", self.max_push_length, self.push_length[0])
        check_fields(self, owner, ("bearing_spread", "heading_spread"), 0.0, math.pi)
        check_fields(self, owner, ("vacated_jitter", "min_displacement", "goal_gap"), 0.0)


@dataclass(frozen=True)
class WitnessPush:
    """One push of a witness, in the compact form the push path is rebuilt from.

    The push starts at the contact pose of ``side`` of box ``box`` where the box stands and follows the shortest
    Dubins path at ``r_push`` to the contact pose that leaves the box centre at ``(x, y)`` with the robot heading
    ``heading`` (``planner.pushing.make_pushes``); the transit before it is planned again.

    Attributes:
        box: Index of the pushed box in the scenario's objects.
        side: Pushed side ``k`` (0..3, DESIGN 2).
        x: Box centre at the end of the push, m.
        y: Box centre at the end of the push, m.
        heading: Robot heading at the end of the push, rad.
        enabled: Whether the push passes where another box stood before it moved (this push was impossible
            before that move).
    """

    box: int
    side: int
    x: float
    y: float
    heading: float
    enabled: bool

    def row(self) -> list[float | int]:
        """The push as a JSON row ``[box, side, x, y, heading, enabled]``."""
        return [self.box, self.side, self.x, self.y, self.heading, int(self.enabled)]

    @classmethod
    def from_row(cls, row: Any, n_boxes: int, where: str) -> WitnessPush:
        """A push from its JSON row.

        Raises:
            ScenarioError: Naming ``where``: not six numbers, a box index outside the scenario, a bad side.
        """
        if not isinstance(row, list) or len(row) != 6 or not all(_is_number(v) for v in row):
            raise ScenarioError(f"{where}: expected [box, side, x, y, heading, enabled], got {row!r:.80}")
        box, side, x, y, heading, enabled = row
        if not (isinstance(box, int) and 0 <= box < n_boxes):
            raise ScenarioError(f"{where}: box must be an index 0..{n_boxes - 1}, got {box!r}")
        if side not in (0, 1, 2, 3) or enabled not in (0, 1):
            raise ScenarioError(f"{where}: side must be 0..3 and enabled 0 or 1, got {side!r} and {enabled!r}")
        return cls(box, int(side), float(x), float(y), float(heading), bool(enabled))


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class WitnessedInstance:
    """An instance of a witnessed family and the pushes that made its goals.

    Attributes:
        scenario: The instance (goals: where the witness leaves the boxes).
        pushes: The witness, in execution order.
        draw: Which draw of the instance's seed succeeded (earlier ones could not be completed).
        seconds: Wall time the generation took, seconds (all draws).
    """

    scenario: Scenario
    pushes: tuple[WitnessPush, ...]
    draw: int
    seconds: float

    @cached_property
    def moves(self) -> tuple[int, ...]:
        """Pushes of each box, in object order."""
        counts = np.bincount([p.box for p in self.pushes], minlength=len(self.scenario.objects))
        return tuple(int(c) for c in counts)

    @property
    def n_enabled(self) -> int:
        """Pushes that pass where another box stood before it moved."""
        return sum(p.enabled for p in self.pushes)

    def goals_on_starts(self) -> int:
        """Boxes whose goal overlaps another box's start: every plan must move that box out first."""
        sc = self.scenario
        sizes = sc.box_sizes()
        goals = rect_corners(sc.goal_poses(), sizes[:, 0], sizes[:, 1])
        starts = rect_corners(sc.box_poses(), sizes[:, 0], sizes[:, 1])
        hit = overlap_depth(goals[:, None], starts[None]) > OVERLAP_EPS
        np.fill_diagonal(hit, False)
        return int(hit.any(axis=1).sum())


# --------------------------------------------------------------------------------------------------- files


def shipped_path(family: str) -> Path:
    """Where the shipped instances of a witnessed family are (``relopush_env/data/families/<family>.json.gz``)."""
    return Path(str(resources.files("relopush_env") / "data" / "families" / f"{family}.json.gz"))


def encode_instance(instance: WitnessedInstance) -> dict[str, Any]:
    """The compact JSON form of an instance (its name, robot specification and box ids follow from the family)."""
    sc = instance.scenario
    ws = sc.workspace
    return {
        "draw": instance.draw,
        "seconds": round(instance.seconds, 2),
        "room": [ws.x_min, ws.y_min, ws.x_max, ws.y_max],
        "robot": list(sc.robot.pose),
        "boxes": [[*b.pose, *b.size] for b in sc.objects],
        "goals": [[round(v, GOAL_DECIMALS) for v in g.pose] for g in sc.goals],
        "pushes": [p.row() for p in instance.pushes],
    }


def decode_instance(data: Any, name: str, robot_spec: str, where: str) -> WitnessedInstance:
    """An instance from its compact JSON form (:func:`encode_instance`); boxes are named ``b1``, ``b2``, ...

    Raises:
        ScenarioError: Naming ``where`` and the field.
    """
    keys = ("draw", "seconds", "room", "robot", "boxes", "goals", "pushes")
    if not isinstance(data, Mapping) or sorted(data) != sorted(keys):
        raise ScenarioError(f"{where}: expected a mapping with the keys {', '.join(keys)}")
    try:
        boxes = [np.asarray(b, dtype=float).reshape(5) for b in data["boxes"]]
        goals = [np.asarray(g, dtype=float).reshape(3) for g in data["goals"]]
        room = np.asarray(data["room"], dtype=float).reshape(4)
        robot = np.asarray(data["robot"], dtype=float).reshape(3)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: malformed room, robot, boxes or goals ({exc})") from None
    if len(goals) != len(boxes):
        raise ScenarioError(f"{where}: {len(boxes)} boxes but {len(goals)} goals")
    ids = [f"b{i + 1}" for i in range(len(boxes))]
    scenario = Scenario(
        name,
        Workspace(*map(float, room)),
        RobotStart(Pose(*map(float, robot)), robot_spec),
        tuple(
            Box(oid, Pose(*map(float, b[:3])), (float(b[3]), float(b[4]))) for oid, b in zip(ids, boxes, strict=True)
        ),
        tuple(Goal(oid, Pose(*map(float, g))) for oid, g in zip(ids, goals, strict=True)),
    )
    if not isinstance(data["pushes"], list):
        raise ScenarioError(f"{where}: pushes: expected a list")
    pushes = tuple(WitnessPush.from_row(row, len(ids), f"{where}: pushes[{k}]") for k, row in enumerate(data["pushes"]))
    if not _is_number(data["draw"]) or not _is_number(data["seconds"]):
        raise ScenarioError(f"{where}: draw and seconds must be numbers")
    return WitnessedInstance(scenario, pushes, int(data["draw"]), float(data["seconds"]))


def family_stats(instances: Sequence[WitnessedInstance]) -> dict[str, Any]:
    """What a family's instances are like: boxes, moves per box, pushes made possible by other moves, times.

    Keys: ``instances``; ``boxes`` (least, largest, mean); ``rooms`` (``"WxH"`` -> count); ``rectangular_boxes``
    (share of instances with rectangular boxes); ``pushes_per_box`` (mean); ``boxes_by_moves`` (``"1"``, ``"2"``,
    ... -> count of boxes moved that often); ``enabled_pushes`` (total, mean per instance, least per instance);
    ``goals_on_starts`` (mean per instance: boxes whose goal overlaps another box's start); ``displacement_m``
    (least and mean distance of a goal from its box's start); ``seconds`` (mean, median, largest generation time
    per instance); ``draws`` (mean draws per instance).
    """
    if not instances:
        raise ScenarioError("a witnessed family needs at least one instance")
    n = [len(i.scenario.objects) for i in instances]
    moves = [m for i in instances for m in i.moves]
    by_moves = np.bincount(moves)
    rooms: dict[str, int] = {}
    for i in instances:
        key = f"{i.scenario.workspace.width:g}x{i.scenario.workspace.height:g}"
        rooms[key] = rooms.get(key, 0) + 1
    enabled = [i.n_enabled for i in instances]
    disp = [
        float(np.hypot(*(np.asarray(g.pose[:2]) - np.asarray(b.pose[:2]))))
        for i in instances
        for b, g in zip(i.scenario.objects, i.scenario.goals, strict=True)
    ]
    seconds = [i.seconds for i in instances]
    return {
        "instances": len(instances),
        "boxes": [min(n), max(n), round(statistics.fmean(n), 2)],
        "rooms": dict(sorted(rooms.items())),
        "rectangular_boxes": round(sum(not i.scenario.objects[0].is_square for i in instances) / len(instances), 3),
        "pushes_per_box": round(len(moves) and sum(moves) / len(moves), 3),
        "boxes_by_moves": {str(k): int(v) for k, v in enumerate(by_moves) if k > 0 and v > 0},
        "enabled_pushes": [sum(enabled), round(statistics.fmean(enabled), 2), min(enabled)],
        "goals_on_starts": round(statistics.fmean(i.goals_on_starts() for i in instances), 2),
        "displacement_m": [round(min(disp), 3), round(statistics.fmean(disp), 3)],
        "seconds": [round(statistics.fmean(seconds), 2), round(statistics.median(seconds), 2), round(max(seconds), 2)],
        "draws": round(statistics.fmean(i.draw + 1 for i in instances), 2),
    }


@dataclass(frozen=True)
class WitnessedFile:
    """The content of a family file.

    Attributes:
        family: Family name.
        settings: Digest of the family settings the instances were generated with.
        stats: :func:`family_stats` of the instances.
        instances: The instances, index order.
    """

    family: str
    settings: str
    stats: dict[str, Any]
    instances: tuple[WitnessedInstance, ...]


def write_witnessed(path: str | Path, family: str, settings: str, instances: Sequence[WitnessedInstance]) -> Path:
    """Write a family file atomically (gzip-compressed JSON, the same bytes for the same instances).

    Args:
        path: The file (``.json.gz``).
        family: Family name.
        settings: Digest of the family settings (``FamilyConfig.generation_digest``).
        instances: The instances, index order.
    """
    doc = {
        "format": FORMAT,
        "family": family,
        "settings": settings,
        "stats": family_stats(instances),
        "instances": [encode_instance(i) for i in instances],
    }
    text = json.dumps(doc, separators=(",", ":")) + "\n"
    return atomic_write_bytes(path, gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0))


def read_witnessed(path: str | Path, family: str, robot_spec: str) -> WitnessedFile:
    """Read a family file; instance ``i`` is named ``<family>#<i>``.

    Raises:
        ScenarioError: One line naming the file: missing, not gzip or JSON, another format or family, a
            malformed instance.
    """
    p = Path(path)
    try:
        raw = gzip.decompress(p.read_bytes())
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such file") from None
    except (OSError, EOFError, zlib.error) as exc:
        raise ScenarioError(f"{p}: cannot read a gzip file: {exc}") from None
    try:
        doc = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise ScenarioError(f"{p}: not JSON: {exc}") from None
    if not isinstance(doc, Mapping) or doc.get("format") != FORMAT:
        raise ScenarioError(f"{p}: not a witnessed family file (format {FORMAT!r})")
    if doc.get("family") != family:
        raise ScenarioError(f"{p}: holds family {doc.get('family')!r}, not {family!r}")
    items = doc.get("instances")
    if (
        not isinstance(items, list)
        or not isinstance(doc.get("settings"), str)
        or not isinstance(doc.get("stats"), dict)
    ):
        raise ScenarioError(f"{p}: expected settings, stats and a list of instances")
    instances = tuple(
        decode_instance(item, f"{family}#{i}", robot_spec, f"{p}: instances[{i}]") for i, item in enumerate(items)
    )
    return WitnessedFile(family, doc["settings"], doc["stats"], instances)
