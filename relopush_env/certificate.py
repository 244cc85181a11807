"""A cheap certificate that an instance cannot be solved by any valid plan (docs/design.md 3.8).

The certificate is *sound*: it never calls a solvable instance unsolvable. It uses only what every plan the
validator accepts must do (DESIGN 3.2, 3.3), whatever planner made it and however many pushes it makes:

* a box moves only while it is pushed, rigidly on the bumper, and every push starts at a contact pose of the box
  at its current pose (the bumper on one of its four faces);
* so a box that is not at its goal is pushed at least once; its first push starts at a contact pose at its start
  pose and its last push ends at a contact pose at its goal pose;
* at every sample the robot footprint is inside the workspace and overlaps no box but the one it pushes.

A set of boxes each of whose four contact poses at its start has the footprint outside the workspace or on
another box of the set is never pushed: no box of the set can be the first of them to move, so all of them stay
where they are for the whole plan, obstacles for every footprint. The union of such sets is such a set, the
*immovable* boxes: the greatest fixed point, found by starting from every box and dropping, until none is
dropped, each box with a contact pose clear of the workspace boundary and of the boxes not dropped yet. The
instance is unsolvable when

1. an immovable box is not at its goal;
2. a box that must move has no contact pose at its goal whose footprint is inside the workspace and clear of the
   immovable boxes: its last push cannot end there.

(A goal on an immovable box needs no rule of its own: that box is at its goal, or rule 1 applies, and two goals
that overlap make the scenario invalid.)

Everything else (room to manoeuvre, order, other boxes in the way) can change with the pushes of a plan and is
not used. Goal poses are reached within the validator's goal tolerance, not exactly, so a footprint counts as
blocked only when it penetrates by more than :data:`GOAL_MARGIN`, more than those tolerances let it move.
"""

from __future__ import annotations

import numpy as np

from relopush_env.geometry import HALF_PI, BoolArray, FloatArray, outside_depth, overlap_depth, rect_corners
from relopush_env.scenario.model import Scenario, at_goal

#: A box within this distance (m) and angle (rad, modulo its symmetry) of its goal needs no push. It is the
#: validator's goal tolerance (DESIGN 3.3).
AT_GOAL_TOL = 1e-3
#: Penetration (m) a footprint at a start contact pose may have and still count as fitting. Contact poses are
#: exact to the validator's 1e-6 m and rad, far below this.
START_MARGIN = 1e-5
#: Penetration (m) a footprint at a goal contact pose may have and still count as fitting. A box ends within
#: 1e-3 m and 1e-3 rad of its goal, which moves a footprint corner by at most 1e-3 m + 1e-3 rad x the corner's
#: distance from the box centre (under 1 m for every robot and box we ship): under 2e-3 m.
GOAL_MARGIN = 5e-3


def contact_footprints(scenario: Scenario, poses: FloatArray) -> FloatArray:
    """Corners ``(n, 4, 4, 2)`` of the robot footprint at the four contact poses of each box at ``poses``.

    Side ``k`` of box ``i`` at heading ``theta`` is pushed in direction ``psi = theta + k pi/2`` with the rear axle
    ``front_overhang + h_k`` behind the box centre (DESIGN 2), ``h_k`` the half extent along ``psi``.
    """
    spec = scenario.robot_spec
    sizes = scenario.box_sizes()
    n = len(poses)
    sides = np.arange(4)
    psi = poses[:, 2:3] + sides * HALF_PI
    half = 0.5 * sizes[np.arange(n)[:, None], sides % 2]
    offset = spec.front_overhang + half
    robot = np.stack([poses[:, :1] - offset * np.cos(psi), poses[:, 1:2] - offset * np.sin(psi), psi], axis=-1)
    return spec.footprint.corners(robot)


def _fits(scenario: Scenario, footprints: FloatArray, obstacles: BoolArray, margin: float) -> BoolArray:
    """Which footprints ``(n, 4, 4, 2)`` stay inside the workspace and clear of the marked boxes (at their starts)."""
    inside = outside_depth(footprints, scenario.workspace.bounds) <= margin
    if not obstacles.any():
        return np.asarray(inside)
    sizes = scenario.box_sizes()[obstacles]
    blocks = rect_corners(scenario.box_poses()[obstacles], sizes[:, 0], sizes[:, 1])
    depth = overlap_depth(footprints[:, :, None], blocks[None, None])
    return np.asarray(inside & ~(depth > margin).any(axis=-1))


def immovable_boxes(scenario: Scenario) -> BoolArray:
    """Boxes that no valid plan can ever push, in object order (the greatest fixed point of the module docstring)."""
    at_start = contact_footprints(scenario, scenario.box_poses())
    immovable = np.ones(len(scenario.objects), dtype=bool)
    while True:
        fits = np.stack(
            [_fits(scenario, at_start[i : i + 1], immovable & (np.arange(len(immovable)) != i), START_MARGIN)[0]
             for i in range(len(immovable))]
        )  # fmt: skip
        now = np.asarray(immovable & ~fits.any(axis=1))
        if (now == immovable).all():
            return immovable
        immovable = now


def certify_unsolvable(scenario: Scenario) -> tuple[str, ...]:
    """Reasons why no valid plan can solve ``scenario`` (empty: the certificate proves nothing).

    A non-empty answer is a proof (module docstring); an empty one says nothing about solvability.
    """
    ids = scenario.ids
    sym = np.array([b.symmetry for b in scenario.objects])
    must_move = ~at_goal(scenario.box_poses(), scenario.goal_poses(), sym, AT_GOAL_TOL, AT_GOAL_TOL)
    immovable = immovable_boxes(scenario)
    out = [
        f"{ids[i]} can never be pushed (no contact pose at its start has the robot inside the workspace and clear"
        " of the boxes that can never move), but it is not at its goal"
        for i in np.flatnonzero(immovable & must_move)
    ]
    at_goal_fp = contact_footprints(scenario, scenario.goal_poses())
    fits = np.stack(
        [_fits(scenario, at_goal_fp[i : i + 1], immovable & (np.arange(len(ids)) != i), GOAL_MARGIN)[0]
         for i in range(len(ids))]
    )  # fmt: skip
    for i in np.flatnonzero(must_move & ~immovable & ~fits.any(axis=1)):
        out.append(
            f"{ids[i]} cannot end a push at its goal: every contact pose there has the robot outside the workspace"
            " or on a box that can never move"
        )
    return tuple(out)
