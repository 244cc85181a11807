"""Blocking boxes: pushing a box out of the way of a chosen rearrangement (DESIGN section 5.6).

As in ReloPush, a blocker is pushed straight, from one of its sides, to the nearest spot that is clear of the
chosen pushes' swept footprints (with a clearance for the robot) and reachable by a collision-free straight push.
The same straight pushes give the clearing-cost estimate that the PT-graph adds to edges that need a box moved
(DESIGN 5.4), before the chosen pushes are known. In a crowded room a blocker may have no such push because one
more box stands in its way or where the robot would stand behind it: :func:`chain_partners` names those boxes,
which the search moves first (a chain of two relocations, docs/design.md 5.6).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planner.motion.push_pose import SIDES, box_from_robot, push_heading, robot_behind
from planner.pushing import Push, PushBatch, PushChecker, make_pushes
from planner.world import Problem, WorldState
from relopush_env.config import check_fields
from relopush_env.errors import ConfigError
from relopush_env.geometry import BoolArray, FloatArray, rect_corners, rects_overlap


@dataclass(frozen=True)
class BlockerConfig:
    """Straight relocation pushes of blocking boxes (metres).

    Attributes:
        step: Spacing of the tried push distances.
        max_distance: Longest relocation push.
        min_clear_distance: Push distance assumed for the clearing-cost estimate (a box must leave a corridor
            about as wide as the robot).
        keep_out_clearance: Gap between a relocated box and the swept footprints it must clear.
        per_side: Relocation pushes offered per side of a blocker, shortest first (the longer ones for when the
            search finds the shorter ones leave the blocker where it could not be delivered even alone).
        deliverable: Skip relocation spots from which the blocker could not be pushed to its goal even with every
            other box removed (the search would find the state a dead end at once).
        chain: When a blocker has no relocation of its own, how many of the nearest other boxes are tried as the
            one to move out of its way first (0: none, the blocker's candidate is unrealisable, as in ReloPush).
    """

    step: float = 0.05
    max_distance: float = 1.5
    min_clear_distance: float = 0.35
    keep_out_clearance: float = 0.05
    per_side: int = 3
    deliverable: bool = True
    chain: int = 0

    def __post_init__(self) -> None:
        check_fields(self, "blocker", ("step", "max_distance"), 0.0, open_low=True)
        check_fields(self, "blocker", ("per_side",), 1, integer=True)
        check_fields(self, "blocker", ("chain",), 0, integer=True)
        check_fields(self, "blocker", ("min_clear_distance", "keep_out_clearance"), 0.0)
        for key in ("step", "min_clear_distance"):
            if getattr(self, key) > self.max_distance:
                raise ConfigError(
                    f"blocker: {key} must be <= max_distance ({self.max_distance:g}), got {getattr(self, key)!r}"
                )


def straight_pushes(problem: Problem, state: WorldState, box: int, distances: ArrayLike) -> PushBatch:
    """Straight pushes of one box from each of its sides over the given distances (sides vary slowest)."""
    d = np.asarray(distances, dtype=float).reshape(-1)
    sides = np.repeat(np.asarray(SIDES), len(d))
    dist = np.tile(d, len(SIDES))
    pose = state.poses[box]
    psi = push_heading(pose[2], sides)
    target = np.column_stack([pose[0] + dist * np.cos(psi), pose[1] + dist * np.sin(psi)])
    n = len(sides)
    return make_pushes(problem, np.full(n, box), sides, np.broadcast_to(pose, (n, 3)), target, psi)


def _free(checker: PushChecker, batch: PushBatch, state: WorldState, passable: Sequence[int] = ()) -> BoolArray:
    ignore = np.zeros((len(batch), len(state.poses)), dtype=bool)
    ignore[np.arange(len(batch)), batch.box] = True
    ignore[:, list(passable)] = True
    return checker.check(batch, state.poses, ignore).free()


def clear_estimate(problem: Problem, state: WorldState, box: int, checker: PushChecker, config: BlockerConfig) -> float:
    """Estimate the pushing length that clears a box out of the way.

    Returns:
        ``min_clear_distance`` if a straight push of that length is free from some side, else the shortest longer
        free straight push, else ``inf`` (the box cannot be cleared by a straight push).
    """
    distances = np.arange(config.min_clear_distance, config.max_distance + 1e-9, 4 * config.step)
    batch = straight_pushes(problem, state, box, distances)
    free = _free(checker, batch, state)
    return float(batch.lengths[free].min()) if free.any() else float("inf")


def find_relocations(
    problem: Problem,
    state: WorldState,
    box: int,
    keep_out: ArrayLike,
    checker: PushChecker,
    config: BlockerConfig,
    approachable: ArrayLike | None = None,
    passable: Sequence[int] = (),
) -> list[Push]:
    """Straight pushes that move ``box`` clear of the ``keep_out`` footprints, shortest first.

    At most ``config.per_side`` pushes per side: the shortest that works from each side first (by length), so
    that a caller whose transit to one side fails can try the next, then the second shortest of each side, and
    so on, for a caller whose spot is no good.

    Args:
        problem: The planning problem.
        state: The current world.
        box: The blocking box.
        keep_out: ``(K, 4, 2)`` corners the relocated box must stay ``keep_out_clearance`` away from (the
            chosen pushes' swept robot and box footprints).
        checker: Swept checks (walls, other boxes).
        config: Distances and clearances.
        approachable: ``(4,)`` sides the robot can approach (default: all).
        passable: Other boxes the pushes may pass through (as if they were moved away first).

    Returns:
        The relocation pushes, by rank within their side, then length, then side; empty if no tried distance
        works.
    """
    distances = np.arange(config.step, config.max_distance + 1e-9, config.step)
    batch = straight_pushes(problem, state, box, distances)
    free = _free(checker, batch, state, passable)
    if approachable is not None:
        free &= np.asarray(approachable, dtype=bool)[batch.side]
    size = problem.sizes[box]
    ends = rect_corners(batch.box_end, size[0], size[1])
    zone = np.asarray(keep_out, dtype=float).reshape(-1, 4, 2)
    if len(zone):
        blocked = rects_overlap(ends[:, None], zone[None], config.keep_out_clearance).any(axis=1)
        free &= ~blocked
    ranked: list[tuple[int, float, int, int]] = []
    per_side = [0] * len(SIDES)
    for i in np.lexsort((batch.side, batch.lengths)):
        k = int(batch.side[i])
        if free[i] and per_side[k] < config.per_side:
            ranked.append((per_side[k], float(batch.lengths[i]), k, int(i)))
            per_side[k] += 1
    return [batch.push(i) for *_, i in sorted(ranked)]


def chain_partners(
    problem: Problem,
    state: WorldState,
    box: int,
    keep_out: ArrayLike,
    checker: PushChecker,
    config: BlockerConfig,
    movable: Sequence[int],
    approachable: Callable[[int, tuple[int, ...]], ArrayLike],
) -> list[tuple[int, list[Push]]]:
    """The boxes whose moving away first would let ``box`` be relocated, nearest first.

    Args:
        problem: The planning problem.
        state: The current world, where ``box`` has no relocation of its own (:func:`find_relocations`).
        box: The blocking box.
        keep_out: As :func:`find_relocations`.
        checker: Swept checks.
        config: Distances and clearances; at most ``config.chain`` of the nearest ``movable`` boxes are tried.
        movable: Boxes that may be moved first (undelivered, neither ``box`` nor the box being delivered).
        approachable: ``(box, ignored)`` -> the ``(4,)`` sides of ``box`` the robot can approach with the
            ``ignored`` boxes left out.

    Returns:
        ``(other, relocations)`` per box that frees ``box``: its relocations with ``other`` left out (the
        pushes the first move must leave room for), in order of centre distance from ``box``.
    """
    centre = state.poses[box, :2]
    near = sorted(movable, key=lambda j: (float(np.hypot(*(state.poses[j, :2] - centre))), j))
    found = []
    for other in near[: config.chain]:
        sides = approachable(box, (other,))
        relocs = find_relocations(problem, state, box, keep_out, checker, config, sides, (other,))
        if relocs:
            found.append((other, relocs))
    return found


def push_footprints(problem: Problem, push: Push, room: float, sample_step: float) -> FloatArray:
    """The robot's and the box's footprints along a push, then the robot's ``room`` metres straight behind its start.

    Returns:
        ``(k, 4, 2)`` corners, metres: what another box must stay clear of for the push to be made.
    """
    poses = push.robot_path(sample_step)
    length, width = problem.sizes[push.box]
    parts = [
        problem.spec.footprint.corners(poses),
        rect_corners(box_from_robot(poses, push.side, push.offset), length, width),
    ]
    if room > 0.0:
        back = np.linspace(0.0, room, int(np.ceil(room / sample_step)) + 1)
        behind = robot_behind(push.robot_start, np.full(len(back), push.robot_start[2]), back)
        parts.append(problem.spec.footprint.corners(behind))
    return np.concatenate(parts, axis=0)
