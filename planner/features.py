"""Per-box features of a search node, for learned scoring (docs/design.md section 6b).

One featuriser serves the search traces, the learned scorer inside the search and the task-level environment
``relopush/Rearrange-v0``, so that a model trained on traces sees the same numbers at planning time.

* :func:`box_features`: cheap features of every box of a search node, computable before any prerelocation is
  searched: the box and its goal relative to each other, to the robot and to the walls; the direct Dubins push at
  ``r_push`` (its length and word, whether a collision-free one exists, how many boxes the best one sweeps); what
  the node's checked direct and via edges give (the cost of the box's plain candidate, whether it needs a
  prerelocation, the search's lower bound of its cost); a goal-line estimate of a prerelocation's cost (the
  shortest first push onto the line through the goal along a goal push heading plus the straight final push,
  obstacles ignored); boxes on the straight line to the goal; free space around the box and its goal; the node's
  depth and the boxes left. Delivered boxes are rows too (they are obstacles), flagged, so that a set model sees
  the whole room.
* :func:`candidate_features`: features of built candidates (cost, kind, blockers, legs), the "full" features.
* :func:`relation_features`: how the boxes still to deliver stand in each other's way, from each box's cheapest
  delivery alone in the room (the goal conflicts the search charges in dense rooms, docs/design.md 5.7). A box
  delivered early whose goal lies across the others' ways shuts them out; the per-box features cannot say that.

Lengths are in metres and angles enter as cosine and sine; nothing is normalised by the room, so rooms of other
sizes give values of the same meaning. Every feature is a finite float.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.motion.dubins import WORDS, shortest_length
from planner.motion.push_pose import arrival_headings
from planner.pt_graph import Candidate, NodeGraph
from planner.pushing import PushChecker, make_pushes
from planner.solo import SoloWorlds, conflict_counts
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, BoolArray, FloatArray, rect_corners, rects_overlap, wrap_angle

#: A stand-in for "no such push" in length features, metres (longer than any push in a room of tens of metres).
NO_PUSH_M = 100.0

#: Names of the columns of :attr:`BoxFeatures.values`, in order.
BOX_FEATURES: tuple[str, ...] = (
    "delivered",
    "goal_distance",
    "goal_bearing_cos",
    "goal_bearing_sin",
    "yaw_error_cos",
    "yaw_error_sin",
    "robot_distance",
    "robot_bearing_cos",
    "robot_bearing_sin",
    "robot_goal_distance",
    "box_wall_distance",
    "goal_wall_distance",
    "direct_length",
    "direct_free",
    "direct_easy",
    "direct_free_length",
    "direct_min_hits",
    "direct_wall_only",
    *(f"direct_word_{w}" for w in WORDS),
    "plain_cost",
    "needs_prerelocation",
    "cost_bound",
    "goal_line_estimate",
    "approachable_sides",
    "boxes_on_line",
    "boxes_near_box",
    "boxes_near_goal",
    "goal_occupied",
    "goal_clearance",
    "depth",
    "boxes_left",
)

#: Names of the columns of :func:`candidate_features`, in order.
CANDIDATE_FEATURES: tuple[str, ...] = (
    "cost",
    "cost_over_best",
    "kind_direct",
    "kind_via",
    "kind_prerelocation",
    "n_blockers",
    "n_legs",
    "regrasp",
    "first_leg_length",
    "last_leg_length",
    "rank_in_box",
)

#: Names of the columns of :attr:`BoxRelations.values`, in order.
RELATION_FEATURES: tuple[str, ...] = (
    "goal_conflicts",
    "crossed_goals",
    "solo_cost",
)

#: Radius of the neighbourhood counts around a box and its goal, metres (about a robot length).
NEAR_M = 0.6
#: Least distance of a goal-line seed from the walls in the goal-line estimate, metres.
GOAL_LINE_MARGIN = 0.2


@dataclass(frozen=True, eq=False)
class BoxFeatures:
    """Cheap features of every box at one search node.

    Attributes:
        values: ``(n, len(BOX_FEATURES))`` one row per box of the problem, in box order.
        undelivered: ``(n,)`` which boxes are still to deliver (the boxes a choice may name).
    """

    values: FloatArray
    undelivered: BoolArray

    @property
    def names(self) -> tuple[str, ...]:
        """The column names."""
        return BOX_FEATURES

    def column(self, name: str) -> FloatArray:
        """One feature of every box."""
        return np.asarray(self.values[:, BOX_FEATURES.index(name)])


def _wall_distance(xy: FloatArray, problem: Problem) -> FloatArray:
    b = problem.bounds
    return np.asarray(
        np.minimum.reduce([xy[:, 0] - b.x_min, b.x_max - xy[:, 0], xy[:, 1] - b.y_min, b.y_max - xy[:, 1]])
    )


def _direct_pushes(
    problem: Problem, state: WorldState, checker: PushChecker, boxes: Sequence[int]
) -> dict[str, FloatArray]:
    """Per box: the direct Dubins pushes to its goal from every side and arrival heading, checked (swept).

    The same pushes the PT-graph checks first (DESIGN 5.4), so the checker's cache makes them nearly free.
    """
    n = problem.n
    out = {
        "length": np.full(n, NO_PUSH_M),
        "word": np.zeros(n, dtype=np.int64),
        "free_length": np.full(n, NO_PUSH_M),
        "free": np.zeros(n),
        "easy": np.zeros(n),
        "min_hits": np.zeros(n),
        "wall_only": np.zeros(n),
    }
    rows_box: list[int] = []
    rows_side: list[int] = []
    rows_arrival: list[float] = []
    for i in boxes:
        for k in range(4):
            for h in arrival_headings(problem.goals[i, 2], k, float(problem.symmetry[i])):
                rows_box.append(i)
                rows_side.append(k)
                rows_arrival.append(float(h))
    if not rows_box:
        return out
    b = np.array(rows_box)
    batch = make_pushes(problem, b, rows_side, state.poses[b], problem.goals[b], rows_arrival)
    ignore = np.zeros((len(batch), n), dtype=bool)
    ignore[np.arange(len(batch)), b] = True
    res = checker.check(batch, state.poses, ignore)
    hits = res.hits.sum(axis=1)
    free = ~res.wall & (hits == 0)
    easy = batch.long_path()
    for i in boxes:
        rows = np.flatnonzero(b == i)
        best = rows[np.argmin(batch.lengths[rows])]
        out["length"][i] = batch.lengths[best]
        out["word"][i] = batch.words[best]
        ok = rows[free[rows]]
        if len(ok):
            j = ok[np.argmin(batch.lengths[ok])]
            out["free"][i] = 1.0
            out["free_length"][i] = batch.lengths[j]
            out["easy"][i] = float(easy[j])
        inside = rows[~res.wall[rows]]
        out["min_hits"][i] = float(hits[inside].min()) if len(inside) else float(n)
        out["wall_only"][i] = float(not len(inside))
    return out


def _boxes_on_line(problem: Problem, state: WorldState, box: int, width: float) -> int:
    """Other boxes overlapping the corridor of ``width`` metres from the box's centre to its goal's centre."""
    a, g = state.poses[box, :2], problem.goals[box, :2]
    d = g - a
    length = float(np.hypot(*d))
    if length < 1e-9:
        return 0
    centre = 0.5 * (a + g)
    corridor = rect_corners(np.array([[centre[0], centre[1], math.atan2(d[1], d[0])]]), length, width)
    others = np.array([j for j in range(problem.n) if j != box], dtype=np.int64)
    if not len(others):
        return 0
    boxes = rect_corners(state.poses[others], problem.sizes[others, 0], problem.sizes[others, 1])
    return int(rects_overlap(corridor, boxes).sum())


def _goal_line_estimate(problem: Problem, state: WorldState, boxes: Sequence[int]) -> FloatArray:
    """Per box: the cheapest first push onto a goal line plus the straight final push, obstacles ignored, metres.

    ``NO_PUSH_M`` where no seed fits, 0 for delivered boxes (the goal-line seeds of docs/design.md section 5.5).
    The first push ends with the robot heading along ``h_q = goal_yaw + q pi/2`` with the box ``t`` behind the
    goal on that line, so the final push is the straight ``t``; the box's centre must stay ``GOAL_LINE_MARGIN``
    inside the workspace.
    """
    out = np.zeros(problem.n)
    if not boxes:
        return out
    b = problem.bounds
    t = np.arange(1, 11) * 0.3
    for i in boxes:
        goal, start = problem.goals[i], state.poses[i]
        k = np.arange(4)
        off = problem.contact_offset(np.full(4, i), k)
        psi = start[2] + k * HALF_PI
        r0 = np.column_stack([start[0] - off * np.cos(psi), start[1] - off * np.sin(psi), psi])  # (4 k, 3)
        h = goal[2] + np.arange(4) * HALF_PI  # (4 q,)
        cx = goal[0] - t[None, :] * np.cos(h)[:, None]  # (4 q, T)
        cy = goal[1] - t[None, :] * np.sin(h)[:, None]
        inside = (cx > b.x_min + GOAL_LINE_MARGIN) & (cx < b.x_max - GOAL_LINE_MARGIN)
        inside &= (cy > b.y_min + GOAL_LINE_MARGIN) & (cy < b.y_max - GOAL_LINE_MARGIN)
        # The robot pushing face k at the seed: behind the box by that face's contact offset, heading h_q.
        hq = np.broadcast_to(h[:, None], cx.shape)
        back = off[:, None, None]
        r1 = np.stack(
            [
                cx[None] - back * np.cos(hq)[None],
                cy[None] - back * np.sin(hq)[None],
                np.broadcast_to(hq, (4, *hq.shape)),
            ],
            axis=-1,
        )
        legs = shortest_length(np.broadcast_to(r0[:, None, None, :], r1.shape), r1, problem.spec.r_push)
        total = np.where(inside[None], legs + t[None, None, :], np.inf)
        out[i] = min(float(total.min()), NO_PUSH_M)
    return out


def box_features(node: NodeGraph, depth: int) -> BoxFeatures:
    """The cheap features of every box at a search node.

    Args:
        node: The node's PT-graph (its direct and via edges are checked here if they are not yet; no
            prerelocation is searched).
        depth: Boxes delivered on the way to this node by the search (0 at the root).

    Returns:
        One row per box of the problem (see :data:`BOX_FEATURES`).
    """
    builder = node.builder
    problem, state, checker = builder.problem, node.state, builder.checker
    n = problem.n
    und = state.undelivered
    poses, goals = state.poses, problem.goals
    sym = problem.symmetry
    rel = poses[:, :2] - goals[:, :2]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    bearing = np.arctan2(rel[:, 1], rel[:, 0]) - goals[:, 2]
    # The orientation error modulo the box's symmetry, mapped onto a full turn so that cos/sin are continuous.
    yaw_err = wrap_angle(poses[:, 2] - goals[:, 2]) * (2.0 * math.pi / sym)
    robot = state.robot
    to_box = poses[:, :2] - robot[:2]
    robot_bearing = np.arctan2(to_box[:, 1], to_box[:, 0]) - robot[2]
    to_goal = goals[:, :2] - robot[:2]
    half_diag = 0.5 * np.hypot(problem.sizes[:, 0], problem.sizes[:, 1])
    direct = _direct_pushes(problem, state, checker, und)
    words = np.zeros((n, len(WORDS)))
    words[np.arange(n), direct["word"]] = 1.0
    approachable = np.array([builder.approachable(state, i) for i in range(n)])
    plain = np.zeros(n)
    needs = np.zeros(n)
    bound = np.zeros(n)
    for i in und:
        plain[i] = min(node.plain_cost(i), NO_PUSH_M)
        needs[i] = float(node.needs_prerelocation(i))
        bound[i] = min(node.lower_bound(i), NO_PUSH_M)
    width = problem.spec.width
    on_line = np.array([_boxes_on_line(problem, state, i, width) if i in und else 0 for i in range(n)], dtype=float)
    centres = poses[:, :2]
    pair = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(pair, np.inf)
    to_goals = np.hypot(*(goals[:, None, :2] - centres[None, :, :]).transpose(2, 0, 1))
    to_goals[np.arange(n), np.arange(n)] = np.inf
    goal_corners = rect_corners(goals, problem.sizes[:, 0], problem.sizes[:, 1])
    box_corners = rect_corners(poses, problem.sizes[:, 0], problem.sizes[:, 1])
    occupied = rects_overlap(goal_corners[:, None], box_corners[None, :])
    occupied[np.arange(n), np.arange(n)] = False
    left = len(und)
    columns = [
        np.array([0.0 if i in und else 1.0 for i in range(n)]),
        dist,
        np.cos(bearing),
        np.sin(bearing),
        np.cos(yaw_err),
        np.sin(yaw_err),
        np.hypot(to_box[:, 0], to_box[:, 1]),
        np.cos(robot_bearing),
        np.sin(robot_bearing),
        np.hypot(to_goal[:, 0], to_goal[:, 1]),
        _wall_distance(centres, problem) - half_diag,
        _wall_distance(goals[:, :2], problem) - half_diag,
        direct["length"],
        direct["free"],
        direct["easy"],
        direct["free_length"],
        direct["min_hits"],
        direct["wall_only"],
        *words.T,
        plain,
        needs,
        bound,
        _goal_line_estimate(problem, state, und),
        np.asarray(approachable, dtype=float).sum(axis=1),
        on_line,
        (pair < NEAR_M).sum(axis=1).astype(float),
        (to_goals < NEAR_M).sum(axis=1).astype(float),
        occupied.any(axis=1).astype(float),
        np.minimum(to_goals.min(axis=1, initial=NO_PUSH_M), NO_PUSH_M),
        np.full(n, float(depth)),
        np.full(n, float(left)),
    ]
    values = np.column_stack(columns).astype(np.float64)
    undelivered = np.zeros(n, dtype=bool)
    undelivered[list(und)] = True
    return BoxFeatures(values, undelivered)


def candidate_features(candidates: Sequence[Candidate]) -> FloatArray:
    """Features of built candidates, one row each (see :data:`CANDIDATE_FEATURES`).

    ``cost_over_best`` is the cost minus the cheapest cost among the given candidates; ``rank_in_box`` counts the
    cheaper candidates of the same box among them.
    """
    if not candidates:
        return np.zeros((0, len(CANDIDATE_FEATURES)))
    costs = np.array([c.cost for c in candidates], dtype=float)
    best = float(costs.min())
    rows = []
    for c in candidates:
        rank = sum(1 for o in candidates if o.box == c.box and o.cost < c.cost)
        regrasp = any(leg.approach for leg in c.legs[1:])
        rows.append(
            [
                c.cost,
                c.cost - best,
                float(c.kind == "direct"),
                float(c.kind == "via"),
                float(c.kind == "prerelocation"),
                float(len(c.blockers)),
                float(len(c.legs)),
                float(regrasp),
                c.legs[0].length,
                c.legs[-1].length,
                float(rank),
            ]
        )
    return np.asarray(rows, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class BoxRelations:
    """How the boxes of one state stand in each other's way (see :func:`relation_features`).

    Attributes:
        values: ``(n, len(RELATION_FEATURES))`` one row per box of the problem, in box order (zero for a delivered
            box).
    """

    values: FloatArray

    def column(self, name: str) -> FloatArray:
        """One feature of every box."""
        return np.asarray(self.values[:, RELATION_FEATURES.index(name)])


def relation_features(solo: SoloWorlds, state: WorldState) -> BoxRelations:
    """Per box still to deliver, the other boxes its delivery and theirs get in the way of.

    Each box's cheapest delivery alone in the room (:meth:`planner.solo.SoloWorlds.candidates`) stands for its way
    home: ``goal_conflicts`` counts the other boxes still to deliver whose way sweeps over the box's goal (the
    count the search charges, :func:`planner.solo.conflict_counts`), ``crossed_goals`` the goals of boxes still to
    deliver that the box's own way sweeps over, and ``solo_cost`` is that way's cost in metres (``NO_PUSH_M`` if
    the box cannot be delivered even alone).

    Raises:
        BudgetExceededError: The solo worlds' deadline passed while a box's candidates were built.
    """
    values = np.zeros((len(state.delivered), len(RELATION_FEATURES)))
    und = state.undelivered
    left = set(und)
    for box, count in conflict_counts(solo, state, und).items():
        pose = state.poses[box]
        found = solo.candidates(box, pose)
        values[box] = (
            count,
            len(solo.crossed_goals(box, pose) & left),
            min(found[0].cost, NO_PUSH_M) if found else NO_PUSH_M,
        )
    return BoxRelations(values)
