"""The random instance generator: dense valid scenarios by rejection sampling (DESIGN section 3.1).

:func:`generate_scenario` draws every number from the ``numpy.random.Generator`` it is given, so the same
generator state gives the same instance; the generated families (:mod:`relopush_env.families`) build on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.config import check_choice, check_fields, check_range
from relopush_env.errors import ScenarioError
from relopush_env.geometry import FloatArray, Pose, outside_depth, rect_corners, rects_overlap
from relopush_env.robot import load_robot_spec
from relopush_env.scenario.model import DEFAULT_BOX_SIZE, OVERLAP_EPS, Box, Goal, RobotStart, Scenario, Workspace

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
