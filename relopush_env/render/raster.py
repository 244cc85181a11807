"""The top-down images of pixel observations, rasterised with numpy at every step (docs/design.md section 6.2).

The environments' ``obs_type="pixels"`` and ``"pixels_agent_pos"`` draw one image per step, so this drawing is
made for that: numpy only (no figure, no PIL image); what does not move within an episode (walls, floor, goals)
is drawn once per reset into a background (:class:`TopDownRaster`); per step only the boxes and the robot, each a
rectangle with a band along its front face, filled by half-plane tests on the pixel centres of its bounding box
(the geometry of the few rectangles in plain floats, the tests and the fills in array operations on the box).
A pixel takes a shape's colour when its centre lies in the shape, boundary included: no antialiasing, so that an
image is a function of the state alone and a drawn shape is exactly the set of pixel centres it covers (tested
against shapely). :func:`fill_convex` and :func:`fill_disc` fill any convex polygon and disc by the same rule.

Images are ``(height, width, 3)`` uint8 RGB, channel last (as gym-pusht's ``pixels``), north up: row 0 is the edge
of largest y, column 0 the edge of least x. Image coordinates are continuous ``(x, y)`` = (column, row) with pixel
``(r, c)`` covering ``[c, c + 1) x [r, r + 1)``, its centre at ``(c + 0.5, r + 0.5)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.errors import ConfigError
from relopush_env.geometry import FloatArray
from relopush_env.render.colours import (
    BUMPER_COLOUR,
    FLOOR_COLOUR,
    ROBOT_COLOUR,
    WALL_COLOUR,
    blend,
    box_colour,
    rgb,
    shade,
)

if TYPE_CHECKING:
    from relopush_env.geometry import Rect
    from relopush_env.scenario.model import Scenario

#: Depth of a box's front face (its local +x side, the face its heading points out of), drawn darker as the
#: orientation cue, as a fraction of the box's extent along x.
FRONT_FACE = 0.25
#: Depth of the robot's bumper band (the front face of its footprint), as a fraction of the footprint length.
BUMPER_DEPTH = 0.15
#: Opacity of goal fills over the floor.
GOAL_ALPHA = 0.35
#: How much darker a front face is than its box: each channel times this.
FACE_SHADE = 0.5
#: Least radius of a position goal's disc, pixels: a disc this large covers a pixel centre wherever it lies.
MIN_DISC_RADIUS = 0.75
#: Opacity of the robot's grey over the floor (as in the episode frames of :mod:`relopush_env.render.world`).
ROBOT_ALPHA = 0.6


@dataclass(frozen=True)
class PixelView:
    """A fixed map from world coordinates (metres) to the image coordinates of a ``height x width`` image.

    World point ``(x, y)`` is at image coordinates ``((x - left) * scale, (top - y) * scale)``.

    Attributes:
        height: Image rows.
        width: Image columns.
        scale: Pixels per metre, the same along both axes.
        left: World x of the image's west edge, m.
        top: World y of the image's north edge, m.
    """

    height: int
    width: int
    scale: float
    left: float
    top: float

    def to_image(self, points: ArrayLike) -> FloatArray:
        """Image coordinates ``(..., 2)`` of world points ``(..., 2)``."""
        p = np.asarray(points, dtype=float)
        out = np.empty(p.shape)
        out[..., 0] = (p[..., 0] - self.left) * self.scale
        out[..., 1] = (self.top - p[..., 1]) * self.scale
        return out


def fit_view(bounds: ArrayLike, height: int, width: int, margin: int = 0) -> PixelView:
    """The view that fits a workspace into an image, aspect kept, centred, ``margin`` pixels clear on every side.

    Args:
        bounds: Workspace ``[x_min, y_min, x_max, y_max]``, m.
        height: Image rows.
        width: Image columns.
        margin: Pixels between the workspace and the image edge along its tighter dimension.

    Raises:
        ConfigError: A size below 1, a margin that leaves no room, or an empty workspace.
    """
    x_min, y_min, x_max, y_max = (float(v) for v in np.asarray(bounds, dtype=float).reshape(4))
    if height < 1 or width < 1 or margin < 0 or 2 * margin >= min(height, width):
        raise ConfigError(f"image {height} x {width} px with a margin of {margin} px leaves no room for the workspace")
    if not (x_max > x_min and y_max > y_min):
        raise ConfigError(f"workspace {[x_min, y_min, x_max, y_max]} is empty")
    scale = min((width - 2 * margin) / (x_max - x_min), (height - 2 * margin) / (y_max - y_min))
    left = 0.5 * (x_min + x_max) - 0.5 * width / scale
    top = 0.5 * (y_min + y_max) + 0.5 * height / scale
    return PixelView(height, width, scale, left, top)


# --------------------------------------------------------------------------------------------------- shapes


def _pixel_range(low: float, high: float, size: int) -> tuple[int, int]:
    """The pixels whose centres (``i + 0.5``) lie in ``[low, high]``, clipped to ``0 .. size - 1``."""
    return max(math.ceil(low - 0.5), 0), min(math.floor(high - 0.5), size - 1)


def _centres(size: int) -> FloatArray:
    """Pixel centres ``i + 0.5`` of ``size`` pixels."""
    return np.arange(size, dtype=float) + 0.5


def fill_convex(image: np.ndarray, vertices: ArrayLike, colour: ArrayLike) -> None:
    """Fill a convex polygon: every pixel whose centre lies in it (boundary included) takes ``colour``.

    Args:
        image: ``(H, W, 3)`` uint8 image, changed in place.
        vertices: ``(k, 2)`` image coordinates, in order around the polygon (either way); parts beyond the image
            are clipped; a polygon without area fills nothing.
        colour: ``(r, g, b)``, 0-255.
    """
    h, w = image.shape[:2]
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    nxt = np.roll(v, -1, axis=0)
    ex, ey = nxt[:, 0] - v[:, 0], nxt[:, 1] - v[:, 1]
    # The sign of the area: the interior lies left of every edge (cross product >= 0) when it is positive.
    turn = float(np.sign((v[:, 0] * nxt[:, 1] - nxt[:, 0] * v[:, 1]).sum()))
    x0, x1 = _pixel_range(float(v[:, 0].min()), float(v[:, 0].max()), w)
    y0, y1 = _pixel_range(float(v[:, 1].min()), float(v[:, 1].max()), h)
    if not turn or x0 > x1 or y0 > y1:
        return
    # cross(e, q - v) = ex (qy - vy) - ey (qx - vx) = -ey qx + ex qy - (ex vy - ey vx) >= 0 on every edge.
    a, b, c = (turn * k[:, None, None] for k in (-ey, ex, ex * v[:, 1] - ey * v[:, 0]))
    inside = (a * _centres(x1 + 1)[x0:] + b * _centres(y1 + 1)[y0:, None] >= c).all(axis=0)
    _paint(image[y0 : y1 + 1, x0 : x1 + 1], inside, np.asarray(colour, dtype=np.uint8))


def _paint(view: np.ndarray, mask: np.ndarray, colour: np.ndarray) -> None:
    """Set the pixels of ``mask`` in an image ``view`` to ``colour``.

    ``copyto`` with a mask costs half as much as boolean indexing on these small blocks.
    """
    np.copyto(view, colour, where=mask[..., None])


def fill_disc(image: np.ndarray, centre: ArrayLike, radius: float, colour: ArrayLike) -> None:
    """Fill a disc: every pixel whose centre lies within ``radius`` of ``centre`` (image coordinates, pixels)."""
    h, w = image.shape[:2]
    cx, cy = (float(v) for v in np.asarray(centre, dtype=float).reshape(2))
    x0, x1 = _pixel_range(cx - radius, cx + radius, w)
    y0, y1 = _pixel_range(cy - radius, cy + radius, h)
    if x0 > x1 or y0 > y1:
        return
    dx = _centres(x1 + 1)[x0:] - cx
    dy = _centres(y1 + 1)[y0:, None] - cy
    _paint(image[y0 : y1 + 1, x0 : x1 + 1], dx * dx + dy * dy <= radius * radius, np.asarray(colour, dtype=np.uint8))


@dataclass(frozen=True)
class _FacedRect:
    """A rectangle attached to a pose, with a band along its front face (its +x end), in pixels.

    Attributes:
        owner: Index of the pose it is attached to.
        u0: Rear end along the pose's heading.
        u1: Front end.
        v0: Right side across the heading (the heading's left is positive).
        v1: Left side.
        face: Where the front band starts along the heading (``u0 <= face <= u1``).
    """

    owner: int
    u0: float
    u1: float
    v0: float
    v1: float
    face: float


@dataclass(frozen=True)
class _Placed:
    """Faced rectangles placed at their poses, ready to fill.

    A pixel centre ``(x, y)`` is in rectangle ``i`` when ``a * x + b * y >= c`` for the coefficients
    ``(a, b, c) = coef[i, :, j]`` of its four sides ``j`` (``coef`` is ``(R, 3, 4, 1, 1)``, to broadcast over a
    bounding box of pixel centres), and in its front band when also ``a * x + b * y >= face[i]`` for side 0 (the
    rear one, whose value is the position along the heading). ``boxes[i]`` is ``(x0, y0, x1, y1)``: the first and
    last pixel columns and rows that can be inside, clipped to the image (empty when ``x0 > x1`` or ``y0 > y1``).
    """

    coef: FloatArray
    face: list[float]
    boxes: list[tuple[int, int, int, int]]


def _place(view: PixelView, poses: list[list[float]], rects: list[_FacedRect]) -> _Placed:
    """Faced rectangles at poses ``[x, y, yaw]`` (m, rad): their half-planes and bounding boxes in the image.

    In image coordinates (y down) a pose of yaw ``t`` has heading ``(c, -s)`` and left normal ``(-s, -c)``
    (``c, s = cos t, sin t``); a pixel centre ``q`` is in a rectangle when ``u0 <= (q - P) . (c, -s) <= u1`` and
    ``v0 <= (q - P) . (-s, -c) <= v1``, ``P`` the pose's image point. Plain floats: for the few rectangles of a
    step, cheaper than array operations.
    """
    frames = []
    for x, y, yaw in poses:
        c, s = math.cos(yaw), math.sin(yaw)
        px, py = (x - view.left) * view.scale, (view.top - y) * view.scale
        frames.append((px, py, c, s, c * px - s * py, s * px + c * py))
    coef: list[float] = []
    face = []
    boxes = []
    for r in rects:
        px, py, c, s, du, dv = frames[r.owner]
        u0, u1, v0, v1 = r.u0, r.u1, r.v0, r.v1
        coef += [c, -c, -s, s, -s, s, -c, c, u0 + du, -u1 - du, v0 - dv, dv - v1]
        face.append(r.face + du)
        # The image point of local (u, v) is (px + c u - s v, py - s u - c v): the extremes are at corners.
        x0, x1 = _pixel_range(px + min(c * u0, c * u1) + min(-s * v0, -s * v1),
                              px + max(c * u0, c * u1) + max(-s * v0, -s * v1), view.width)  # fmt: skip
        y0, y1 = _pixel_range(py + min(-s * u0, -s * u1) + min(-c * v0, -c * v1),
                              py + max(-s * u0, -s * u1) + max(-c * v0, -c * v1), view.height)  # fmt: skip
        boxes.append((x0, y0, x1, y1))
    return _Placed(np.array(coef).reshape(len(rects), 3, 4, 1, 1), face, boxes)


def _fill_faced(image: np.ndarray, placed: _Placed, i: int, body: np.ndarray, front: np.ndarray,
                centres: FloatArray) -> None:  # fmt: skip
    """Fill rectangle ``i`` of ``placed`` with ``body`` and its front band with ``front``.

    ``centres[k]`` is ``k + 0.5`` for every ``k`` up to the image's longer side.
    """
    x0, y0, x1, y1 = placed.boxes[i]
    if x0 > x1 or y0 > y1:
        return
    a, b, c = placed.coef[i]
    values = a * centres[x0 : x1 + 1] + b * centres[y0 : y1 + 1, None]
    inside = (values >= c).all(axis=0)
    view = image[y0 : y1 + 1, x0 : x1 + 1]
    _paint(view, inside, body)
    _paint(view, inside & (values[0] >= placed.face[i]), front)


def _faced_rect(owner: int, length: float, width: float, offset: float, depth: float, scale: float) -> _FacedRect:
    """A rectangle as :class:`~relopush_env.geometry.Rect` with a front band, in pixels.

    ``length``, ``width``, ``offset`` and the band's ``depth`` in metres; ``scale`` pixels per metre.
    """
    front = offset + 0.5 * length
    return _FacedRect(owner, scale * (front - length), scale * front, -0.5 * scale * width, 0.5 * scale * width,
                     scale * (front - depth))  # fmt: skip


# --------------------------------------------------------------------------------------------------- the image


class TopDownRaster:
    """The observation image of one episode: its view and background fixed at construction, a state per call.

    Drawn back to front: walls (everything beyond the workspace, ``WALL_COLOUR`` of
    :mod:`relopush_env.render.colours`), floor, goals (translucent fills in their box's colour: the goal rectangle
    with its front face darker for pose goals; for position goals, whose orientation is free, a disc as wide as the
    box's shorter side), boxes (filled in their colour, their front face, the local +x side, darker: the
    orientation cue), the robot footprint (grey) with its bumper band (black). Box ``i`` has the colour
    ``box_colour(i)`` of every drawing, so a box and its goal share a colour (the palette cycles after 15 boxes).
    Front bands are at least a pixel deep.

    Args:
        view: The world-to-pixel map (:func:`fit_view`).
        workspace: ``[x_min, y_min, x_max, y_max]``, m.
        box_sizes: ``(n, 2)`` box extents along and across their heading, m.
        goal_poses: ``(n, 3)`` goal poses of the boxes.
        footprint: The robot footprint (a rectangle on the rear-axle pose).
        position_goals: Whether goals are positions (discs) rather than poses (rectangles).
    """

    def __init__(self, view: PixelView, workspace: ArrayLike, box_sizes: ArrayLike, goal_poses: ArrayLike,
                 footprint: Rect, position_goals: bool) -> None:  # fmt: skip
        self.view = view
        sizes = np.asarray(box_sizes, dtype=float).reshape(-1, 2).tolist()
        self.n_boxes = n = len(sizes)
        self._centres = _centres(max(view.height, view.width))
        pixel = 1.0 / view.scale  # m

        def depth(fraction: float, length: float) -> float:
            return min(max(fraction * length, pixel), length)

        #: The boxes in their order, then the robot (owner n).
        self._rects = [_faced_rect(i, sx, sy, 0.0, depth(FRONT_FACE, sx), view.scale) for i, (sx, sy) in
                       enumerate(sizes)]  # fmt: skip
        length = footprint.length
        self._rects.append(_faced_rect(n, length, footprint.width, footprint.offset, depth(BUMPER_DEPTH, length),
                                       view.scale))  # fmt: skip
        #: The colours of each rectangle and of its front band, ``(r, g, b)``.
        colours = [(rgb(box_colour(i)), rgb(shade(box_colour(i), FACE_SHADE))) for i in range(n)]
        colours.append((blend(ROBOT_COLOUR, ROBOT_ALPHA), rgb(BUMPER_COLOUR)))
        self._fills = [tuple(np.array(c, dtype=np.uint8) for c in pair) for pair in colours]
        self.background = self._draw_background(workspace, sizes, np.asarray(goal_poses, dtype=float), position_goals)

    @classmethod
    def for_scenario(cls, scenario: Scenario, height: int, width: int, position_goals: bool) -> TopDownRaster:
        """The raster of a scenario's workspace, boxes, goals and robot.

        The workspace is fit into the image with a margin of wall on its tighter side (2 px at 96 px), so that the
        walls stay in sight.
        """
        ws = scenario.workspace.bounds
        view = fit_view(ws, height, width, margin=max(1, round(min(height, width) / 48)))
        sizes = [b.size for b in scenario.objects]
        return cls(view, ws, sizes, scenario.goal_poses(), scenario.robot_spec.footprint, position_goals)

    def _draw_background(self, workspace: ArrayLike, sizes: list[list[float]], goals: FloatArray,
                         position_goals: bool) -> np.ndarray:  # fmt: skip
        view = self.view
        image = np.empty((view.height, view.width, 3), dtype=np.uint8)
        # A row of colour broadcast down the image: a tenth of the time of broadcasting one colour to every pixel.
        image[:] = np.tile(np.array(rgb(WALL_COLOUR), dtype=np.uint8), (view.width, 1))
        # The floor, the pixels whose centres lie in the workspace: an axis-aligned block of the image.
        x_min, y_min, x_max, y_max = np.asarray(workspace, dtype=float).reshape(4).tolist()
        (left, top), (right, bottom) = view.to_image([[x_min, y_max], [x_max, y_min]]).tolist()
        (x0, x1), (y0, y1) = _pixel_range(left, right, view.width), _pixel_range(top, bottom, view.height)
        image[y0 : y1 + 1, x0 : x1 + 1] = np.tile(np.array(rgb(FLOOR_COLOUR), dtype=np.uint8), (max(x1 - x0 + 1, 0), 1))
        goals = goals.reshape(-1, 3)
        if position_goals:
            for i, goal in enumerate(goals):
                radius = max(0.5 * min(sizes[i]) * view.scale, MIN_DISC_RADIUS)
                fill_disc(image, view.to_image(goal[:2]), radius, blend(box_colour(i), GOAL_ALPHA))
            return image
        placed = _place(view, goals.tolist(), self._rects[: self.n_boxes])
        for i in range(self.n_boxes):
            body, front = (np.array(blend(c, GOAL_ALPHA), dtype=np.uint8) for c in
                           (box_colour(i), shade(box_colour(i), FACE_SHADE)))  # fmt: skip
            _fill_faced(image, placed, i, body, front, self._centres)
        return image

    def draw(self, robot_pose: ArrayLike, box_poses: ArrayLike) -> np.ndarray:
        """The image of a state: a new ``(height, width, 3)`` uint8 array.

        Args:
            robot_pose: Rear-axle pose ``(3,)``.
            box_poses: ``(n, 3)`` box poses, in the order of the boxes given at construction.
        """
        image = self.background.copy()
        poses = np.asarray(box_poses, dtype=float).reshape(-1, 3).tolist()
        poses.append(np.asarray(robot_pose, dtype=float).reshape(3).tolist())
        placed = _place(self.view, poses, self._rects)
        for i, (body, front) in enumerate(self._fills):
            _fill_faced(image, placed, i, body, front, self._centres)
        return image
