"""The observation rasteriser against shapely's containment of pixel centres, and its view, cues and bounds."""

import math

import numpy as np
import pytest
import shapely

from relopush_env.errors import ConfigError
from relopush_env.geometry import Pose, rect_corners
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
from relopush_env.render.raster import (
    BUMPER_DEPTH,
    FACE_SHADE,
    FRONT_FACE,
    GOAL_ALPHA,
    MIN_DISC_RADIUS,
    ROBOT_ALPHA,
    TopDownRaster,
    fill_convex,
    fill_disc,
    fit_view,
)
from relopush_env.robot import load_robot_spec
from relopush_env.scenario import Box, Goal, RobotStart, Scenario, Workspace

SPEC = load_robot_spec("mushr")
#: Pixel centres this close to a shape's boundary (pixels) may fall either way.
TIE = 1e-7


def centres(height, width):
    """Shapely points of every pixel centre, row by row."""
    rows, cols = np.mgrid[0:height, 0:width] + 0.5
    return shapely.points(cols.ravel(), rows.ravel())


def covered(polygon, height, width):
    """Per pixel, whether the polygon (image coordinates) covers its centre, and whether that centre is a tie."""
    points = centres(height, width)
    inside = shapely.covers(polygon, points).reshape(height, width)
    tie = (shapely.distance(polygon.boundary, points) < TIE).reshape(height, width)
    return inside, tie


def assert_same_pixels(drawn, polygon, height, width):
    inside, tie = covered(polygon, height, width)
    wrong = (drawn != inside) & ~tie
    assert not wrong.any(), f"{int(wrong.sum())} pixels differ from shapely, first at {np.argwhere(wrong)[0]}"


def blank(height=48, width=64):
    return np.zeros((height, width, 3), dtype=np.uint8)


# ------------------------------------------------------------------------------------------------ shapes


def test_convex_polygons_fill_exactly_the_pixel_centres_they_cover():
    rng = np.random.default_rng(0)
    drawn_total = 0
    for trial in range(300):
        h, w = int(rng.integers(5, 60)), int(rng.integers(5, 60))
        # The hull of a few points, some of them beyond the image (clipping), either way round.
        points = rng.uniform(-0.3, 1.3, (int(rng.integers(3, 9)), 2)) * [w, h]
        hull = shapely.convex_hull(shapely.multipoints(points))
        if hull.geom_type != "Polygon":
            continue
        vertices = np.asarray(hull.exterior.coords)[:-1]
        if trial % 2:
            vertices = vertices[::-1]
        image = blank(h, w)
        fill_convex(image, vertices, (255, 0, 0))
        drawn = (image == [255, 0, 0]).all(axis=2)
        assert_same_pixels(drawn, hull, h, w)
        assert (image[~drawn] == 0).all()
        drawn_total += int(drawn.sum())
    assert drawn_total > 10_000


def test_axis_aligned_edges_through_pixel_centres_are_inside():
    image = blank(10, 10)
    fill_convex(image, [[2.5, 3.5], [6.5, 3.5], [6.5, 5.5], [2.5, 5.5]], (1, 2, 3))
    rows, cols = np.nonzero((image == [1, 2, 3]).all(axis=2))
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (3, 5, 2, 6)


def test_a_polygon_without_area_or_beyond_the_image_draws_nothing():
    image = blank()
    fill_convex(image, [[1.0, 1.0], [20.0, 20.0], [30.0, 30.0]], (9, 9, 9))
    fill_convex(image, [[-20.0, -20.0], [-5.0, -20.0], [-5.0, -5.0]], (9, 9, 9))
    fill_convex(image, [[70.0, 10.0], [90.0, 10.0], [90.0, 30.0]], (9, 9, 9))
    assert not image.any()


def test_discs_fill_the_pixel_centres_within_their_radius():
    rng = np.random.default_rng(1)
    rows, cols = np.mgrid[0:48, 0:64] + 0.5
    for _ in range(100):
        centre = rng.uniform(-5, 70, 2)
        radius = float(rng.uniform(0.2, 15))
        image = blank()
        fill_disc(image, centre, radius, (0, 255, 0))
        distance = np.hypot(cols - centre[0], rows - centre[1])
        drawn = image[..., 1] == 255
        assert not (drawn != (distance <= radius))[np.abs(distance - radius) > TIE].any()
    for centre in rng.uniform(2, 40, (50, 2)):  # the least radius of a goal disc always shows
        image = blank()
        fill_disc(image, centre, MIN_DISC_RADIUS, (0, 255, 0))
        assert image.any()


# ------------------------------------------------------------------------------------------------ the view


@pytest.mark.parametrize(
    ("bounds", "height", "width", "margin"),
    [((0.0, 0.0, 4.0, 5.2), 96, 96, 2), ((0.0, 0.0, 3.0, 3.0), 64, 128, 1), ((-2.0, 1.0, 8.0, 3.0), 96, 80, 0)],
)
def test_the_view_fits_the_workspace_with_its_aspect_centred(bounds, height, width, margin):
    view = fit_view(bounds, height, width, margin)
    x_min, y_min, x_max, y_max = bounds
    corners = view.to_image([[x_min, y_max], [x_max, y_min]])  # north-west, south-east
    (left, top), (right, bottom) = corners
    assert right - left == pytest.approx((x_max - x_min) * view.scale)
    assert bottom - top == pytest.approx((y_max - y_min) * view.scale)  # one scale: the aspect is kept
    # The tighter dimension has exactly the margin; both are centred.
    gaps = (left, width - right, top, height - bottom)
    assert min(gaps) == pytest.approx(margin)
    assert left == pytest.approx(width - right)
    assert top == pytest.approx(height - bottom)
    # North up, x to the right.
    assert view.to_image([x_min, y_min + 1.0])[1] < view.to_image([x_min, y_min])[1]
    assert view.to_image([x_min + 1.0, y_min])[0] > view.to_image([x_min, y_min])[0]


def test_the_view_refuses_images_without_room_and_empty_workspaces():
    with pytest.raises(ConfigError, match="leaves no room"):
        fit_view((0.0, 0.0, 1.0, 1.0), 4, 10, margin=2)
    with pytest.raises(ConfigError, match="empty"):
        fit_view((0.0, 0.0, 0.0, 1.0), 32, 32)


# ------------------------------------------------------------------------------------------------ the image


def scene(position_goals=False):
    """A square and a rectangular box apart from each other and from the robot, goals elsewhere."""
    boxes = (Box("a", Pose(1.0, 2.2, 0.4), (0.3, 0.3)), Box("b", Pose(2.2, 0.9, -1.1), (0.45, 0.2)))
    goals = (Goal("a", Pose(2.3, 2.3, 0.2)), Goal("b", Pose(0.8, 0.9, 2.5)))
    sc = Scenario("pixels", Workspace(0.0, 0.0, 3.0, 3.2), RobotStart(Pose(0.6, 0.4, 0.3)), boxes, goals)
    return sc, TopDownRaster.for_scenario(sc, 120, 100, position_goals)


def to_image(view, points):
    """World points (m) in image coordinates, by the formula of the view's docstring."""
    p = np.asarray(points, dtype=float)
    return np.stack([(p[..., 0] - view.left) * view.scale, (view.top - p[..., 1]) * view.scale], axis=-1)


def band(pose, length, width, offset, depth):
    """World corners of the front band of a rectangle (``depth`` deep at its +x end)."""
    front = offset + 0.5 * length
    return rect_corners(np.asarray(pose, dtype=float), depth, width, front - 0.5 * depth)


def pixels_of(image, colour):
    return (image == rgb(colour) if isinstance(colour, str) else image == colour).all(axis=2)


@pytest.mark.parametrize("position_goals", [False, True])
def test_boxes_their_faces_the_robot_and_its_bumper_are_the_pixels_they_cover(position_goals):
    sc, raster = scene(position_goals)
    view = raster.view
    robot = np.array([0.6, 0.4, 0.3])
    boxes = np.array([[1.0, 2.2, 0.4], [2.2, 0.9, -1.1]])
    image = raster.draw(robot, boxes)
    assert image.shape == (120, 100, 3)
    assert image.dtype == np.uint8
    h, w = image.shape[:2]
    pixel = 1.0 / view.scale
    for i, box in enumerate(sc.objects):
        body = shapely.Polygon(to_image(view, box.corners(boxes[i])))
        depth = max(FRONT_FACE * box.size[0], pixel)
        face = shapely.Polygon(to_image(view, band(boxes[i], box.size[0], box.size[1], 0.0, depth)))
        colour, front = rgb(box_colour(i)), rgb(shade(box_colour(i), FACE_SHADE))
        assert_same_pixels(pixels_of(image, colour) | pixels_of(image, front), body, h, w)
        assert_same_pixels(pixels_of(image, front), face, h, w)
    fp = SPEC.footprint
    body = shapely.Polygon(to_image(view, fp.corners(robot)))
    bumper = shapely.Polygon(to_image(view, band(robot, fp.length, fp.width, fp.offset, BUMPER_DEPTH * fp.length)))
    grey = blend(ROBOT_COLOUR, ROBOT_ALPHA)
    assert_same_pixels(pixels_of(image, grey) | pixels_of(image, BUMPER_COLOUR), body, h, w)
    assert_same_pixels(pixels_of(image, BUMPER_COLOUR), bumper, h, w)
    # Walls beyond the workspace, floor inside it.
    floor = shapely.Polygon(to_image(view, [[0.0, 0.0], [3.0, 0.0], [3.0, 3.2], [0.0, 3.2]]))
    inside, tie = covered(floor, h, w)
    assert pixels_of(image, WALL_COLOUR)[~inside & ~tie].all()
    assert not pixels_of(image, WALL_COLOUR)[inside & ~tie].any()
    assert pixels_of(image, FLOOR_COLOUR).sum() > 0.8 * (inside & ~tie).sum()


@pytest.mark.parametrize("position_goals", [False, True])
def test_goals_are_translucent_in_their_box_colour_as_poses_or_as_discs(position_goals):
    sc, raster = scene(position_goals)
    view = raster.view
    image = raster.background
    h, w = image.shape[:2]
    for i, (box, goal) in enumerate(zip(sc.objects, sc.goals, strict=True)):
        g = np.asarray(goal.pose, dtype=float)
        light, front = blend(box_colour(i), GOAL_ALPHA), blend(shade(box_colour(i), FACE_SHADE), GOAL_ALPHA)
        if position_goals:
            # No orientation to show: a disc as wide as the box's shorter side, in one colour.
            disc = shapely.Point(*to_image(view, g[:2])).buffer(0.5 * min(box.size) * view.scale, quad_segs=256)
            assert not pixels_of(image, front).any()
            drawn = pixels_of(image, light)
            inside, _ = covered(disc, h, w)
            assert abs(int(drawn.sum()) - int(inside.sum())) <= 0.02 * inside.sum() + 2  # the polygonal circle
            assert not (drawn & ~covered(disc.buffer(0.01), h, w)[0]).any()
        else:
            body = shapely.Polygon(to_image(view, box.corners(g)))
            face = shapely.Polygon(to_image(view, band(g, box.size[0], box.size[1], 0.0, FRONT_FACE * box.size[0])))
            assert_same_pixels(pixels_of(image, light) | pixels_of(image, front), body, h, w)
            assert_same_pixels(pixels_of(image, front), face, h, w)


def heading_of_face(image, view, body_colour, face_colour):
    """World direction (rad) from the centroid of a shape's pixels to the centroid of its front band's pixels."""
    body = pixels_of(image, body_colour) | pixels_of(image, face_colour)
    face = pixels_of(image, face_colour)
    (r0, c0), (r1, c1) = np.argwhere(body).mean(axis=0), np.argwhere(face).mean(axis=0)
    return math.atan2(-(r1 - r0), c1 - c0)  # rows grow southwards


@pytest.mark.parametrize("yaw", np.linspace(-math.pi, math.pi, 13)[:-1])
def test_the_front_face_and_the_bumper_point_along_the_heading(yaw):
    boxes = (Box("a", Pose(1.0, 1.0, 0.0), (0.45, 0.3)), Box("b", Pose(2.0, 2.0, 0.0), (0.3, 0.3)))
    goals = (Goal("a", Pose(2.5, 0.5, 0.0)), Goal("b", Pose(0.5, 2.5, 0.0)))
    sc = Scenario("cue", Workspace(0.0, 0.0, 3.0, 3.0), RobotStart(Pose(1.5, 2.4, 0.0)), boxes, goals)
    raster = TopDownRaster.for_scenario(sc, 160, 160, position_goals=True)
    image = raster.draw([0.8, 2.2, yaw], [[1.0, 1.0, yaw], [2.0, 2.0, -yaw]])
    for i, expected in ((0, yaw), (1, -yaw)):
        got = heading_of_face(image, raster.view, box_colour(i), shade(box_colour(i), FACE_SHADE))
        assert abs(math.remainder(got - expected, 2 * math.pi)) < 0.1
    got = heading_of_face(image, raster.view, blend(ROBOT_COLOUR, ROBOT_ALPHA), BUMPER_COLOUR)
    assert abs(math.remainder(got - yaw, 2 * math.pi)) < 0.1


def test_shapes_beyond_the_image_are_clipped_and_every_draw_starts_from_the_background():
    _, raster = scene()
    background = raster.background.copy()
    far = raster.draw([50.0, 50.0, 0.0], [[-40.0, 1.0, 0.0], [1.5, 90.0, 1.0]])
    assert np.array_equal(far, background)
    edge = raster.draw([0.2, 3.1, 0.7], [[-0.05, 1.0, 0.3], [3.05, 3.2, 1.0]])  # partly beyond the image
    assert not np.array_equal(edge, background)
    edge[:] = 0  # the caller owns the image
    assert np.array_equal(raster.background, background)
    again = raster.draw([0.2, 3.1, 0.7], [[-0.05, 1.0, 0.3], [3.05, 3.2, 1.0]])
    assert again.any()


def test_the_same_state_draws_the_same_bits():
    _, raster = scene()
    _, twin = scene()
    state = ([0.61, 0.43, 0.31], [[1.01, 2.2, 0.41], [2.2, 0.9, -1.1]])
    assert raster.draw(*state).tobytes() == twin.draw(*state).tobytes()
    nudged = raster.draw([0.61 + 0.5 / raster.view.scale, 0.43, 0.31], state[1])  # half a pixel
    assert not np.array_equal(nudged, raster.draw(*state))
