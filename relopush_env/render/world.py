"""Drawing the world: scenario and plan pictures (matplotlib), episode frames (PIL) and frame windows.

Other modules hand these functions data (a scenario, a plan, poses) and get a picture file, an RGB frame or a
window back. Matplotlib runs on the Agg backend for pictures, so no display is needed; both backends are
imported by the functions that use them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.geometry import FloatArray, compose, relative
from relopush_env.render.colours import ROBOT_COLOUR, blend, box_colour
from relopush_env.render.figures import save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from relopush_env.robot import RobotSpec
    from relopush_env.scenario.model import Scenario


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
    """Anything with a sequence of steps (a :class:`planner.plans.Plan`)."""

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


# --------------------------------------------------------------------------------------------------- frames
# Environment frames are rasterised with PIL (a few milliseconds per frame, no figure per frame); they follow the
# look of the matplotlib scenario picture: same box colours, dashed goals, push-side ticks, grey robot with a thick
# bumper and a white heading arrow.


@cache
def _frame_font(size: int) -> Any:
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def render_frame(
    scenario: Scenario,
    robot_pose: ArrayLike | None = None,
    box_poses: ArrayLike | None = None,
    scale: float = 100.0,
    labels: bool = True,
) -> np.ndarray:
    """Rasterise a world state: workspace, goals (dashed), boxes with push-side ticks, the robot.

    Args:
        scenario: The scenario (workspace, box sizes and ids, goals, robot specification).
        robot_pose: Rear-axle pose ``(3,)`` (default: the scenario's start).
        box_poses: Box poses ``(n, 3)`` (default: the scenario's).
        scale: Pixels per metre.
        labels: Whether to write the box ids.

    Returns:
        An RGB image ``(H, W, 3)`` of ``uint8``, north up; the workspace plus a 5 % margin.
    """
    from PIL import Image, ImageDraw

    ws = scenario.workspace
    pad = 0.05 * max(ws.width, ws.height)
    width = round((ws.width + 2 * pad) * scale)
    height = round((ws.height + 2 * pad) * scale)
    ox, oy = ws.x_min - pad, ws.y_max + pad

    def px(points: ArrayLike) -> list[tuple[float, float]]:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return [((x - ox) * scale, (oy - y) * scale) for x, y in p]

    image = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    lw = max(1, round(0.018 * scale))
    draw.polygon(px([[ws.x_min, ws.y_min], [ws.x_max, ws.y_min], [ws.x_max, ws.y_max], [ws.x_min, ws.y_max]]),
                 outline=(0, 0, 0), width=max(2, round(0.025 * scale)))  # fmt: skip
    poses = scenario.box_poses() if box_poses is None else np.asarray(box_poses, dtype=float)
    font = _frame_font(max(6, round(0.07 * scale))) if labels else None
    dash = 0.03
    for i, (box, goal) in enumerate(zip(scenario.objects, scenario.goals, strict=True)):
        colour = blend(box_colour(i), 1.0)
        g = np.asarray(goal.pose, dtype=float)
        corners = box.corners(g)
        for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
            n = max(1, int(np.linalg.norm(b - a) / dash))
            for k in range(0, n, 2):
                draw.line(px([a + (b - a) * k / n, a + (b - a) * min(k + 1, n) / n]), fill=colour, width=lw)
        h = box.half_extent(0)
        draw.line(px([g[:2], g[:2] + h * np.array([math.cos(g[2]), math.sin(g[2])])]), fill=colour, width=lw)
        if font is not None:
            draw.text(px([g[0], g[1] - box.size[1]])[0], goal.object, fill=colour, font=font, anchor="mt")
    for i, box in enumerate(scenario.objects):
        p = poses[i]
        draw.polygon(px(box.corners(p)), fill=blend(box_colour(i), 0.85), outline=(0, 0, 0), width=1)
        for k in range(4):
            psi = p[2] + k * 0.5 * math.pi
            h = box.half_extent(k)
            c, s = math.cos(psi), math.sin(psi)
            face = p[:2] - h * np.array([c, s])
            draw.line(px([face, face + 0.4 * h * np.array([c, s])]), fill=(255, 255, 255), width=lw)
        if font is not None:
            draw.text(px(p[:2])[0], box.id, fill=(255, 255, 255), font=font, anchor="mm")
    spec = scenario.robot_spec
    r = np.asarray(scenario.robot.pose if robot_pose is None else robot_pose, dtype=float)
    body = spec.footprint.corners(r)
    draw.polygon(px(body), fill=blend(ROBOT_COLOUR, 0.6), outline=(0, 0, 0), width=1)
    draw.line(px(body[1:3]), fill=(0, 0, 0), width=max(2, round(0.03 * scale)))
    c, s = math.cos(r[2]), math.sin(r[2])
    tip = r[:2] + 0.3 * np.array([c, s])
    head = [tip, tip - 0.06 * np.array([c - 0.5 * s, s + 0.5 * c]), tip - 0.06 * np.array([c + 0.5 * s, s - 0.5 * c])]
    draw.line(px([r[:2], tip]), fill=(255, 255, 255), width=lw)
    draw.polygon(px(head), fill=(255, 255, 255))
    dot = px(r[:2])[0]
    rad = max(1.5, 0.015 * scale)
    draw.ellipse([dot[0] - rad, dot[1] - rad, dot[0] + rad, dot[1] + rad], fill=(255, 255, 255))
    return np.asarray(image, dtype=np.uint8)


class FrameWindow:
    """A window that shows frames (``render_mode="human"``), through matplotlib's interactive backend.

    Raises:
        RelopushError: When opened without a display (matplotlib's backend is non-interactive).
    """

    def __init__(self, title: str = "relopush", fps: float = 10.0) -> None:
        import matplotlib.pyplot as plt

        from relopush_env.errors import RelopushError

        backend = plt.get_backend().lower()
        if backend in ("agg", "pdf", "ps", "svg", "cairo", "pgf", "template"):
            raise RelopushError(
                f"render_mode='human' needs a display, but matplotlib's backend is {backend!r}; use "
                "render_mode='rgb_array' (or set MPLBACKEND=TkAgg with a display)"
            )
        self._plt = plt
        self._fig = plt.figure(title)
        self._ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
        self._ax.set_axis_off()
        self._image: Any = None
        self._pause = 1.0 / fps

    def show(self, frame: np.ndarray) -> None:
        """Display a frame and let the window process its events for one frame period."""
        if self._image is None or self._image.get_array().shape != frame.shape:
            self._ax.clear()
            self._ax.set_axis_off()
            self._image = self._ax.imshow(frame, interpolation="nearest")
        else:
            self._image.set_data(frame)
        self._plt.pause(self._pause)

    def close(self) -> None:
        """Close the window."""
        self._plt.close(self._fig)
