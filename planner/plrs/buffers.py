"""Buffer poses for blocking boxes, and the swept footprints they must keep clear of (DESIGN 5.8, plRS-Push).

A box in the way of a push is moved to a *buffer*: a free pose off the blocked path, reached by a straight push
along one of its side directions or by a Dubins push at ``r_push`` to a pose sampled uniformly over the
workspace. The samples are drawn once per planning call from a ``numpy.random.Generator`` seeded from the
configuration, so a scenario always gets the same buffers. :class:`BufferSampler` turns them into the candidate
pushes of one blocker in one world state, filtered by the footprint at the buffer and ordered by preference.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from planner.motion.collision import CollisionConfig, Obstacles, footprints_free
from planner.motion.dubins import shortest_length
from planner.motion.push_pose import arrival_headings, box_from_robot, contact_pose, push_heading, robot_behind
from planner.plrs.config import PlrsPushConfig
from planner.pushing import Push, PushBatch, make_pushes
from planner.world import Problem, WorldState
from relopush_env.geometry import BoolArray, FloatArray, Rect, rect_corners, rects_overlap, wrap_angle


def swept_corners(problem: Problem, push: Push, step: float) -> FloatArray:
    """Corners ``(K, 4, 2)`` of the robot and the pushed box at the samples of a push, metres."""
    poses = push.robot_path(step)
    size = problem.sizes[push.box]
    boxes = box_from_robot(poses, push.side, push.offset)
    return np.concatenate([problem.spec.footprint.corners(poses), rect_corners(boxes, size[0], size[1])], axis=0)


def first_in_way(problem: Problem, push: Push, blockers: Sequence[int], poses: FloatArray, step: float) -> int:
    """The box of ``blockers`` that a push reaches first.

    The earliest sample (``step`` metres apart) at which the pushed box or the robot body comes within the sum of
    circumradii of a blocker at ``poses``; ties to the blocker listed first. A blocker touched only at a corner
    (never that near) counts as reached after the end of the push.
    """
    robot = push.robot_path(step)
    box = box_from_robot(robot, push.side, push.offset)
    spec = problem.spec
    # The centre of the robot's footprint, between its rear and front ends.
    mid = 0.5 * (spec.front_overhang - spec.rear_overhang)
    body = robot[:, :2] + mid * np.column_stack([np.cos(robot[:, 2]), np.sin(robot[:, 2])])
    reach_box = 0.5 * float(np.hypot(*problem.sizes[push.box]))
    reach_body = 0.5 * float(np.hypot(spec.length, spec.width))
    if not blockers:
        raise ValueError("first_in_way needs at least one blocker")
    reached = []
    for order, j in enumerate(blockers):
        c = poses[j, :2]
        r = 0.5 * float(np.hypot(*problem.sizes[j]))
        near = (np.hypot(*(box[:, :2] - c).T) <= reach_box + r) | (np.hypot(*(body - c).T) <= reach_body + r)
        reached.append((int(np.argmax(near)) if near.any() else len(robot), order, j))
    return min(reached)[2]


def overlaps_any(corners: FloatArray, zone: FloatArray, clearance: float) -> BoolArray:
    """Per rectangle of ``corners`` ``(R, 4, 2)``: whether it comes within ``clearance`` of a rectangle of ``zone``.

    Pairs farther apart than their circumradii and the clearance are skipped before the exact test.
    """
    out = np.zeros(len(corners), dtype=bool)
    if not len(corners) or not len(zone):
        return out
    ca, cz = corners.mean(axis=1), zone.mean(axis=1)
    ra = np.linalg.norm(corners - ca[:, None], axis=2).max(axis=1)
    rz = np.linalg.norm(zone - cz[:, None], axis=2).max(axis=1)
    near = np.linalg.norm(ca[:, None] - cz[None], axis=2) <= ra[:, None] + rz[None] + clearance
    rows, cols = np.nonzero(near)
    if len(rows):
        hit = rects_overlap(corners[rows], zone[cols], clearance)
        np.logical_or.at(out, rows[hit], True)
    return out


class BufferSampler:
    """Candidate buffer pushes of blocking boxes for one planning problem."""

    def __init__(
        self, problem: Problem, collision: CollisionConfig, config: PlrsPushConfig, approach_room: float
    ) -> None:
        """Bind the problem, the clearances, the settings and the approach room of a side; sample the buffers.

        Args:
            problem: The planning problem.
            collision: Clearances of the swept checks.
            config: plRS-Push settings.
            approach_room: Room a side needs straight behind its pre-push pose to be approached, metres.
        """
        self.problem = problem
        self.collision = collision
        self.config = config
        self.approach_room = approach_room
        rng = np.random.default_rng(config.seed)
        b = problem.bounds
        n = config.buffer_samples
        #: ``(N, 3)`` sampled buffer poses: box centre and the robot heading at the end of the push, radians.
        xs, ys = rng.uniform(b.x_min, b.x_max, n), rng.uniform(b.y_min, b.y_max, n)
        self.samples = np.column_stack([xs, ys, rng.uniform(-np.pi, np.pi, n)])
        self.slides = np.arange(config.slide_step, config.slide_max + 1e-9, config.slide_step)

    def candidates(self, state: WorldState, box: int, sides: ArrayLike, keep_out: FloatArray) -> PushBatch | None:
        """Pushes of ``box`` to buffers in ``state``, most preferred first (``None``: no side to push from).

        Straight slides from each approachable side and Dubins pushes to every sampled pose; kept if the box at
        the buffer is inside the workspace, clear of the other boxes and at least ``keep_out_clearance`` away
        from ``keep_out``. Order: buffers off the goals of the other undelivered boxes first (a box left on a
        goal blocks it again), then by the pushing length to the buffer plus the shortest Dubins length from the
        buffer on to the box's own goal (from any side, with any arrival heading that leaves it at its goal): a
        lower bound of what moving the box there costs in all, so that buffers on the way to the goal come
        first. Ties keep the construction order (slides, then samples; lower sides first).

        Args:
            state: The world.
            box: The blocking box.
            sides: ``(4,)`` sides of the box the robot can approach.
            keep_out: ``(K, 4, 2)`` corners of the swept footprints the box must clear.
        """
        p = self.problem
        pose = state.poses[box]
        usable = np.flatnonzero(np.asarray(sides, dtype=bool))
        if not len(usable):
            return None
        # Slides: along each side direction, the heading kept.
        k_slide = np.repeat(usable, len(self.slides))
        psi = push_heading(pose[2], k_slide)
        dist = np.tile(self.slides, len(usable))
        slide_xy = pose[:2] + dist[:, None] * np.column_stack([np.cos(psi), np.sin(psi)])
        # Dubins pushes: every sample from every approachable side.
        k_dub = np.repeat(usable, len(self.samples))
        samples = np.tile(self.samples, (len(usable), 1))
        k = np.concatenate([k_slide, k_dub])
        target = np.concatenate([slide_xy, samples[:, :2]])
        arrival = np.concatenate([psi, wrap_angle(samples[:, 2])])
        n = len(k)
        batch = make_pushes(p, np.full(n, box), k, np.broadcast_to(pose, (n, 3)), target, arrival)
        size = p.sizes[box]
        others = np.array([j for j in range(p.n) if j != box], dtype=np.int64)
        obstacles = Obstacles.from_poses(state.poses[others], p.sizes[others])
        free = footprints_free(batch.box_end, Rect(size[0], size[1]), obstacles, p.bounds, self.collision.box_clearance)
        ends = rect_corners(batch.box_end, size[0], size[1])
        free &= ~overlaps_any(ends, keep_out, self.config.keep_out_clearance)
        goals = [j for j in state.undelivered if j != box]
        on_goal = overlaps_any(ends, rect_corners(p.goals[goals], p.sizes[goals, 0], p.sizes[goals, 1]), 0.0)
        keep = np.flatnonzero(free)
        total = batch.lengths[keep] + self.onward_lengths(box, batch.box_end[keep], obstacles)
        # A buffer with no side to push the box on from is a dead end: dropped.
        keep, total = keep[np.isfinite(total)], total[np.isfinite(total)]
        order = keep[np.lexsort((total, on_goal[keep]))]
        return batch.take(order)

    def onward_lengths(self, box: int, poses: FloatArray, obstacles: Obstacles) -> FloatArray:
        """Shortest Dubins pushing length from box poses ``(B, 3)`` on to the box's goal (``inf``: no way on).

        Over the sides the robot could approach there (its pre-push pose and the approach room behind it clear
        of ``obstacles`` and inside the workspace, as ``WorldState.approachable`` asks) and the arrival headings
        that leave the box at its goal; the other boxes are not checked along the way (a lower bound).
        """
        p = self.problem
        goal = p.goals[box]
        spec = p.spec
        room = np.linspace(0.0, self.approach_room, 3)
        best = np.full(len(poses), np.inf)
        for k in range(4):
            offset = float(p.contact_offset(box, k))
            start = contact_pose(poses, k, offset)
            behind = robot_behind(poses[:, None], start[:, None, 2], float(p.prepush_offset(box, k)) + room[None])
            fits = footprints_free(behind.reshape(-1, 3), spec.footprint, obstacles, p.bounds,
                                   self.collision.robot_clearance).reshape(len(poses), -1).all(axis=1)  # fmt: skip
            for h in arrival_headings(goal[2], k, float(p.symmetry[box])):
                end = np.broadcast_to(robot_behind(goal, float(h), offset), start.shape)
                best = np.where(fits, np.minimum(best, shortest_length(start, end, spec.r_push)), best)
        return best
