"""All drawing of the project: scenario pictures (matplotlib) for the command line and documentation.

The only module that draws (style guide): other modules hand it data. Matplotlib runs on the Agg backend, so
no display is needed.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.files import atomic_write_bytes
from relopush_env.geometry import FloatArray, compose, relative

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from relopush_env.robot import RobotSpec
    from relopush_env.scenario import Scenario

#: One colour per box, cycled.
BOX_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
               "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173")  # fmt: skip
ROBOT_COLOUR = "#444444"


def box_colour(index: int) -> str:
    """The drawing colour of the box at that index."""
    return BOX_COLOURS[index % len(BOX_COLOURS)]


def new_figure(scenario: Scenario, width_in: float = 6.0) -> tuple[Figure, Axes]:
    """A figure with equal axes framing the scenario's workspace (no pyplot state is used)."""
    from matplotlib.figure import Figure

    ws = scenario.workspace
    aspect = ws.height / ws.width
    fig = Figure(figsize=(width_in, max(2.0, width_in * aspect)), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    pad = 0.05 * max(ws.width, ws.height)
    ax.set_xlim(ws.x_min - pad, ws.x_max + pad)
    ax.set_ylim(ws.y_min - pad, ws.y_max + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return fig, ax


def _polygon(ax: Axes, corners: FloatArray, **kw: Any) -> None:
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(np.asarray(corners), closed=True, **kw))


def draw_workspace(ax: Axes, scenario: Scenario) -> None:
    """The workspace boundary as a thick frame."""
    from matplotlib.patches import Rectangle

    ws = scenario.workspace
    ax.add_patch(Rectangle((ws.x_min, ws.y_min), ws.width, ws.height, fill=False, lw=2.5, ec="black", zorder=1))


def draw_robot(ax: Axes, pose: FloatArray, spec: RobotSpec, colour: str = ROBOT_COLOUR, alpha: float = 0.6) -> None:
    """The robot footprint at a rear-axle pose, its bumper drawn thick and its heading as an arrow."""
    pose = np.asarray(pose, dtype=float)
    corners = spec.footprint.corners(pose)
    _polygon(ax, corners, fc=colour, ec="black", alpha=alpha, lw=1.0, zorder=4)
    ax.plot(corners[1:3, 0], corners[1:3, 1], color="black", lw=3.0, zorder=5)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    ax.annotate("", xy=(pose[0] + 0.3 * c, pose[1] + 0.3 * s), xytext=(pose[0], pose[1]),
                arrowprops={"arrowstyle": "->", "color": "white", "lw": 1.5}, zorder=6)  # fmt: skip
    ax.plot([pose[0]], [pose[1]], "o", color="white", ms=3, zorder=6)


def draw_box(ax: Axes, scenario: Scenario, index: int, pose: FloatArray | None = None, sides: bool = True,
             alpha: float = 0.85, label: bool = True) -> None:  # fmt: skip
    """A box filled in its colour, with a tick on each pushable face pointing in that side's push direction."""
    box = scenario.objects[index]
    p = np.asarray(box.pose if pose is None else pose, dtype=float)
    col = box_colour(index)
    _polygon(ax, box.corners(p), fc=col, ec="black", alpha=alpha, lw=0.8, zorder=3)
    if sides:
        for k in range(4):
            psi = p[2] + k * 0.5 * math.pi
            h = box.half_extent(k)
            # The robot stands on the face behind the push direction; mark that face with an inward tick.
            fx, fy = p[0] - h * math.cos(psi), p[1] - h * math.sin(psi)
            ax.plot([fx, fx + 0.4 * h * math.cos(psi)], [fy, fy + 0.4 * h * math.sin(psi)],
                    color="white", lw=1.2, zorder=4)  # fmt: skip
    if label:
        ax.text(p[0], p[1], box.id, ha="center", va="center", fontsize=6, color="white", zorder=5)


def draw_goal(ax: Axes, scenario: Scenario, index: int) -> None:
    """The goal of a box as a dashed outline in the box's colour, its heading marked."""
    goal = scenario.goals[index]
    box = scenario.objects[index]
    col = box_colour(index)
    g = np.asarray(goal.pose, dtype=float)
    _polygon(ax, box.corners(g), fill=False, ec=col, lw=1.4, ls="--", zorder=2)
    h = box.half_extent(0)
    ax.plot([g[0], g[0] + h * math.cos(g[2])], [g[1], g[1] + h * math.sin(g[2])], color=col, lw=1.0, zorder=2)
    ax.text(g[0], g[1] - box.size[1], goal.object, ha="center", va="top", fontsize=5, color=col, zorder=2)


def draw_scenario(ax: Axes, scenario: Scenario, robot_pose: FloatArray | None = None) -> None:
    """Workspace, goals, boxes (with push sides) and the robot footprint."""
    draw_workspace(ax, scenario)
    for i in range(len(scenario.objects)):
        draw_goal(ax, scenario, i)
        draw_box(ax, scenario, i)
    pose = np.asarray(scenario.robot.pose if robot_pose is None else robot_pose, dtype=float)
    draw_robot(ax, pose, scenario.robot_spec)


def figure_png(fig: Figure) -> bytes:
    """PNG bytes of a figure."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    return buf.getvalue()


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write a figure to ``path`` (format from the suffix: png, pdf, svg), atomically."""
    p = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=p.suffix.lstrip(".").lower() or "png", bbox_inches="tight")
    return atomic_write_bytes(p, buf.getvalue())


def save_scenario_picture(scenario: Scenario, path: str | Path, title: str | None = None) -> Path:
    """Draw a scenario (workspace, boxes with push sides, goals, robot) and write the picture to ``path``."""
    fig, ax = new_figure(scenario)
    draw_scenario(ax, scenario)
    ax.set_title(title if title is not None else f"{scenario.name}: {len(scenario.objects)} boxes", fontsize=9)
    return save_figure(fig, path)


# --------------------------------------------------------------------------------------------------- plans
# Plans are drawn from duck-typed steps (the Plan contract of DESIGN section 3), so this module needs no planner
# import: anything with ``kind`` and ``path`` (and, for pushes, ``object``, ``role``, ``object_start``,
# ``object_end``) can be drawn.


class TransitLike(Protocol):
    """A transit step: ``kind == "transit"``, ``path`` rows ``[x, y, yaw, dir]``."""

    @property
    def kind(self) -> str:
        """``"transit"``."""

    @property
    def path(self) -> ArrayLike:
        """Rows ``[x, y, yaw, dir]``, metres and radians; ``dir`` is the gear (+1 / -1) reaching the row."""


class PushLike(Protocol):
    """A push step: ``kind == "push"``, ``path`` rows ``[x, y, yaw]``, the pushed object and its role."""

    @property
    def kind(self) -> str:
        """``"push"``."""

    @property
    def path(self) -> ArrayLike:
        """Rear-axle poses ``[x, y, yaw]`` from first contact to the end of the push."""

    @property
    def object(self) -> str:
        """Id of the pushed box."""

    @property
    def role(self) -> str:
        """``delivery``, ``prerelocation`` or ``relocation``."""

    @property
    def object_start(self) -> Sequence[float]:
        """Box pose at first contact."""

    @property
    def object_end(self) -> Sequence[float]:
        """Box pose at the end of the push."""


class PlanLike(Protocol):
    """Anything with a sequence of steps (a :class:`planner.plan.Plan`)."""

    @property
    def steps(self) -> Sequence[TransitLike | PushLike]:
        """Transits and pushes in execution order."""


#: Line colour of each push role.
ROLE_COLOURS = {"delivery": "#1a9850", "prerelocation": "#f46d43", "relocation": "#762a83"}
TRANSIT_FORWARD_COLOUR = "#555555"
TRANSIT_REVERSE_COLOUR = "#2171b5"


def plan_end_poses(scenario: Scenario, plan_like: PlanLike) -> FloatArray:
    """Box poses ``(n, 3)`` after a plan: each box at the ``object_end`` of its last push, else where it starts."""
    poses = scenario.box_poses()
    index = {oid: i for i, oid in enumerate(scenario.ids)}
    for step in plan_like.steps:
        if step.kind == "push":
            push = cast(PushLike, step)
            if push.object in index:
                poses[index[push.object]] = np.asarray(push.object_end, dtype=float)
    return poses


def _draw_transit(ax: Axes, path: FloatArray) -> None:
    """A transit as dashed runs (forward) and dotted runs (reverse), drawn over pushes that share its line.

    The gear of the move from row ``p`` to ``p + 1`` is that of row ``p + 1`` (the Plan contract).
    """
    if len(path) < 2:
        return
    gear = path[1:, 3]
    cuts = np.flatnonzero(np.diff(gear)) + 1
    for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [len(gear)]]), strict=True):
        forward = gear[a] > 0
        ax.plot(path[a : b + 1, 0], path[a : b + 1, 1], ls="--" if forward else ":", lw=1.3 if forward else 1.8,
                color=TRANSIT_FORWARD_COLOUR if forward else TRANSIT_REVERSE_COLOUR, zorder=8)  # fmt: skip


def _draw_push(ax: Axes, scenario: Scenario, push: PushLike, number: int) -> None:
    """A push: the rear-axle path (solid) and the box-centre trace (thin) in the role colour, the step number."""
    path = np.asarray(push.path, dtype=float)
    colour = ROLE_COLOURS.get(push.role, "black")
    ax.plot(path[:, 0], path[:, 1], "-", color=colour, lw=2.0, zorder=7)
    ride = compose(path, relative(path[0], np.asarray(push.object_start, dtype=float)))
    ax.plot(ride[:, 0], ride[:, 1], "-", color=colour, lw=0.8, alpha=0.8, zorder=7)
    if len(path) >= 2:
        ax.annotate("", xy=(path[-1, 0], path[-1, 1]), xytext=(path[-2, 0], path[-2, 1]),
                    arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.5}, zorder=8)  # fmt: skip
    ax.text(path[0, 0], path[0, 1], str(number), fontsize=6, color=colour, ha="right", va="bottom", zorder=9,
            bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": colour, "lw": 0.5, "alpha": 0.8})  # fmt: skip
    if push.role == "prerelocation" and push.object in scenario.ids:
        box = scenario.box(push.object)
        end = np.asarray(push.object_end, dtype=float)
        _polygon(ax, box.corners(end), fill=False, ec=colour, lw=1.2, hatch="////", zorder=3)
        ax.plot([end[0]], [end[1]], "x", color=colour, ms=6, mew=1.5, zorder=8)


def draw_plan(ax: Axes, scenario: Scenario, plan_like: PlanLike) -> None:
    """Draw a plan over its scenario.

    Workspace and goals; boxes at their start poses (faded) and end poses; pushes as solid lines coloured by role
    (rear-axle path thick, box-centre trace thin, step number at the start); transits dashed (forward) and dotted
    in another colour (reverse); prerelocation end poses hatched and crossed; the robot footprint at its start
    (filled) and at the end of the plan (outline); a legend.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    draw_workspace(ax, scenario)
    for i in range(len(scenario.objects)):
        draw_goal(ax, scenario, i)
        draw_box(ax, scenario, i, sides=False, alpha=0.2, label=False)
    end_poses = plan_end_poses(scenario, plan_like)
    for i in range(len(scenario.objects)):
        draw_box(ax, scenario, i, pose=end_poses[i], sides=False)
    last: FloatArray | None = None
    for number, step in enumerate(plan_like.steps):
        path = np.asarray(step.path, dtype=float)
        if step.kind == "push":
            _draw_push(ax, scenario, cast(PushLike, step), number)
        else:
            _draw_transit(ax, path)
        if len(path):
            last = path[-1, :3]
    spec = scenario.robot_spec
    if last is not None:
        _polygon(ax, spec.footprint.corners(last), fill=False, ec=ROBOT_COLOUR, ls="-.", lw=1.0, zorder=9)
    draw_robot(ax, np.asarray(scenario.robot.pose, dtype=float), spec)
    handles: list[Any] = [Line2D([], [], color=ROLE_COLOURS[r], lw=2.0, label=f"push: {r}") for r in ROLE_COLOURS]
    handles += [
        Line2D([], [], color=TRANSIT_FORWARD_COLOUR, ls="--", lw=1.3, label="transit forward"),
        Line2D([], [], color=TRANSIT_REVERSE_COLOUR, ls=":", lw=1.8, label="transit reverse"),
        Line2D([], [], color=ROLE_COLOURS["prerelocation"], marker="x", ls="", label="prerelocation end"),
        Patch(fc=ROBOT_COLOUR, ec="black", alpha=0.6, label="robot start"),
        Patch(fill=False, ec=ROBOT_COLOUR, ls="-.", label="robot end"),
        Patch(fc="#999999", alpha=0.2, label="box start"),
        Patch(fill=False, ec="#999999", ls="--", label="goal"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)


def save_plan_picture(scenario: Scenario, plan_like: PlanLike, path: str | Path, title: str | None = None) -> Path:
    """Draw a plan over its scenario (:func:`draw_plan`) and write the picture to ``path``, atomically."""
    fig, ax = new_figure(scenario)
    draw_plan(ax, scenario, plan_like)
    if title is None:
        planner = getattr(plan_like, "planner", "plan")
        ok = getattr(plan_like, "success", True)
        title = f"{scenario.name}: {planner}, {len(plan_like.steps)} steps" + ("" if ok else " (failed)")
    ax.set_title(title, fontsize=9)
    return save_figure(fig, path)
