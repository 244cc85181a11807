"""The planning problem (what does not change while planning) and world states (what does).

A :class:`Problem` holds the scenario's fixed data as arrays: box sizes, goals, symmetries, the robot
specification and the workspace. A :class:`WorldState` is one node of the search (DESIGN section 5.7): where every
box is, which boxes are delivered (static obstacles at their goals, DESIGN section 5.4) and where the robot is.
States are immutable; applying a push returns a new state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Self

import numpy as np
from numpy.typing import ArrayLike

from planner.motion.collision import Obstacles, footprints_free
from planner.motion.push_pose import robot_behind
from relopush_env.geometry import HALF_PI, BoolArray, Bounds, FloatArray, wrap_angle
from relopush_env.robot import RobotSpec
from relopush_env.scenario import Scenario, at_goal

#: A box within this distance (metres) and angle (radians) of its goal at the start is already delivered.
AT_GOAL_EPS = 1e-6


def _frozen(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Problem:
    """Fixed data of one planning problem.

    Attributes:
        scenario: The scenario being planned.
        spec: Robot specification (turning radii, footprint, contact offsets).
        sizes: ``(n, 2)`` box sizes, metres.
        goals: ``(n, 3)`` goal poses.
        symmetry: ``(n,)`` rotation mapping each box onto itself (pi/2 squares, pi rectangles), radians.
        bounds: The workspace.
    """

    scenario: Scenario
    spec: RobotSpec
    sizes: FloatArray
    goals: FloatArray
    symmetry: FloatArray
    bounds: Bounds

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Self:
        """The problem of a scenario (loads its robot specification)."""
        return cls(
            scenario,
            scenario.robot_spec,
            _frozen(scenario.box_sizes()),
            _frozen(scenario.goal_poses()),
            _frozen([b.symmetry for b in scenario.objects]),
            scenario.workspace.bounds,
        )

    @property
    def n(self) -> int:
        """Number of boxes."""
        return len(self.sizes)

    def half_extent(self, box: ArrayLike, side: ArrayLike) -> FloatArray:
        """Half extent of boxes along the push direction of ``side``, metres."""
        b = np.asarray(box)
        k = np.asarray(side) % 2
        return np.asarray(0.5 * self.sizes[b, k])

    def contact_offset(self, box: ArrayLike, side: ArrayLike) -> FloatArray:
        """Box centre to rear axle in contact with ``side`` of each box, metres."""
        return self.spec.front_overhang + self.half_extent(box, side)

    def prepush_offset(self, box: ArrayLike, side: ArrayLike) -> FloatArray:
        """Box centre to rear axle at the pre-push pose of ``side`` of each box, metres."""
        return self.contact_offset(box, side) + self.spec.prepush_gap

    def initial_state(self) -> WorldState:
        """The scenario's start: every box at its start pose, the robot at its start.

        A box that starts exactly at its goal (to ``AT_GOAL_EPS``, modulo its symmetry) is delivered already: a
        static obstacle that needs no push (scenarios use such boxes as fixed furniture).
        """
        sc = self.scenario
        poses = sc.box_poses()
        placed = at_goal(poses, self.goals, self.symmetry, AT_GOAL_EPS, AT_GOAL_EPS)
        return WorldState(_frozen(poses), tuple(bool(v) for v in placed), _frozen(sc.robot.pose))


@dataclass(frozen=True, eq=False)
class WorldState:
    """One state of the world while planning.

    Attributes:
        poses: ``(n, 3)`` box poses (read-only).
        delivered: Per box, whether it is delivered (at its goal, a static obstacle from then on).
        robot: Robot rear-axle pose ``(3,)``.
    """

    poses: FloatArray
    delivered: tuple[bool, ...]
    robot: FloatArray

    @property
    def undelivered(self) -> tuple[int, ...]:
        """Indices of the boxes still to deliver, in order."""
        return tuple(i for i, d in enumerate(self.delivered) if not d)

    @property
    def done(self) -> bool:
        """Whether every box is delivered."""
        return all(self.delivered)

    def key(self) -> bytes:
        """Hashable identity of the box configuration (poses and delivered flags), for caches."""
        return self.poses.tobytes() + bytes(self.delivered)

    def obstacles(self, problem: Problem) -> Obstacles:
        """Every box as an obstacle at its current pose (callers mask out the ones a motion may touch)."""
        return Obstacles.from_poses(self.poses, problem.sizes)

    def moved(self, box: int, pose: ArrayLike, robot: ArrayLike, delivered: bool = False) -> WorldState:
        """The state after box ``box`` was pushed to ``pose`` with the robot ending at ``robot``."""
        poses = np.array(self.poses)
        p = np.asarray(pose, dtype=float)
        poses[box] = (p[0], p[1], float(wrap_angle(p[2])))
        flags = list(self.delivered)
        flags[box] = flags[box] or delivered
        return WorldState(_frozen(poses), tuple(flags), _frozen(robot))

    def approachable(
        self, problem: Problem, box: int, room: float, clearance: float, ignore: Sequence[int] = ()
    ) -> BoolArray:
        """Per side of ``box``: whether the robot fits at its pre-push pose and ``room`` metres straight behind it.

        Reaching a pre-push pose ends with a nearly straight run in (DESIGN 5.3: the last centimetres are the
        straight approach); a side with no room behind it is (nearly) impossible to approach, and testing this
        costs a footprint check where a failing transit search costs its whole budget.

        Args:
            problem: The planning problem.
            box: The box.
            room: Distance behind the pre-push pose that must be free, metres (0: only the pre-push pose).
            clearance: Gap from the other boxes and the walls, metres.
            ignore: Other boxes left out (as if they were moved away first).
        """
        sides = np.arange(4)
        heading = self.poses[box, 2] + sides * HALF_PI
        offsets = problem.prepush_offset(np.full(4, box), sides)
        backs = np.linspace(0.0, room, 3) if room > 0.0 else np.zeros(1)
        poses = robot_behind(self.poses[box], heading[:, None], offsets[:, None] + backs[None, :])
        others = np.array([j for j in range(problem.n) if j != box and j not in ignore], dtype=np.int64)
        obstacles = Obstacles.from_poses(self.poses[others], problem.sizes[others])
        free = footprints_free(poses.reshape(-1, 3), problem.spec.footprint, obstacles, problem.bounds, clearance)
        return np.asarray(free.reshape(4, -1).all(axis=1))
