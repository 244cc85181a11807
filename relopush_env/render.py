"""All drawing of the project: scenario pictures (matplotlib) for the command line and documentation.

The only module that draws (style guide): other modules hand it data. Matplotlib runs on the Agg backend, so
no display is needed.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from relopush_env.files import atomic_write_bytes
from relopush_env.geometry import FloatArray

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
