"""The MP-only baseline (DESIGN 5.8): no PT-graph, no prerelocation; every push planned by hybrid A*.

Greedy: at each step the undelivered boxes are tried nearest-to-goal first (straight-line distance, ties to the
lower index), and the first box that can be pushed to its goal is. A push is planned by the transit planner's
hybrid A* with the robot and the box on its bumper as one footprint (the body extended to the box's far face), at
the pushing radius ``r_push``, forward only (Dubins shots instead of Reeds-Shepp), from a contact pose of one of the
box's sides to the contact pose at its goal with one of the arrival headings; the (side, arrival) pairs are tried in
order of their obstacle-free Dubins length, at most :data:`MP_TRIES` of them per box (a module constant, not a
setting). The robot reaches each contact pose with an ordinary transit.

The time budget holds inside every search and every world construction (their ``deadline``), and a push's world
covers the planning region of the push (the workspace near the boxes, the goal and the robot), not the whole room.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from planner.config import PlannerConfig
from planner.motion.dubins import shortest_length
from planner.motion.push_pose import arrival_headings, box_from_robot, contact_pose, robot_behind
from planner.motion.transit import TransitConfig, TransitWorld, plan_transit, planning_region
from planner.plans import Plan, PushStep, Step, TransitStep
from planner.registry import Algorithm, Budget, Failure, PlanningCall
from planner.transit_cache import TransitCache
from planner.world import Problem, WorldState
from relopush_env.geometry import FloatArray, Pose
from relopush_env.robot import RobotSpec
from relopush_env.scenario import Scenario

#: (side, arrival) pairs tried per box, shortest obstacle-free Dubins length first.
MP_TRIES = 4


@dataclass(frozen=True)
class MPOnlyConfig(PlannerConfig):
    """The MP-only baseline (``algorithm: mp-only``).

    Attributes:
        transit: Hybrid A* settings of both kinds of motion: transits as they are, pushes forward only at
            ``r_push`` with the box on the bumper.
    """

    algorithm: str = "mp-only"
    transit: TransitConfig = field(default_factory=TransitConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_algorithm("mp-only")


def pushing_spec(spec: RobotSpec, box_size: FloatArray, side: int) -> RobotSpec:
    """The robot and a box on its bumper as one car: body extended to the box's far face, pushing steering limit."""
    along = float(box_size[side % 2])
    across = float(box_size[(side + 1) % 2])
    front = spec.front_overhang + along
    return replace(
        spec,
        name=f"{spec.name}+box",
        front_overhang=front,
        width=max(spec.width, across),
        steer_limit_free=spec.steer_limit_push,
        prepush_distance=front + spec.nominal_box_half + spec.prepush_gap,
    )


class MPOnly(PlanningCall):
    """One planning call of the MP-only baseline."""

    config: MPOnlyConfig

    def __init__(self, scenario: Scenario, config: MPOnlyConfig, budget: Budget | None = None) -> None:
        """Bind the scenario and the configuration (its ``transit`` settings serve both kinds of motion)."""
        super().__init__(scenario, config, budget)
        self.problem = Problem.from_scenario(scenario)
        self.transits = TransitCache(self.problem, config.transit)
        self.transits.deadline = self.budget.check
        self.push_config = replace(config.transit, reverse=False)

    def search(self) -> list[Step] | Failure:
        """Deliver the boxes greedily (the skeleton is :meth:`PlanningCall.run`)."""
        state = self.problem.initial_state()
        steps: list[Step] = []
        while not state.done:
            self.budget.check()
            moved = self._deliver_one(state)
            if isinstance(moved, str):
                return Failure(f"no box can be pushed to its goal ({moved})")
            new_steps, state = moved
            steps.extend(new_steps)
        return steps

    def _order(self, state: WorldState) -> list[int]:
        und = state.undelivered
        dist = [float(np.hypot(*(state.poses[i, :2] - self.problem.goals[i, :2]))) for i in und]
        return [i for _, i in sorted(zip(dist, und, strict=True))]

    def _deliver_one(self, state: WorldState) -> tuple[list[Step], WorldState] | str:
        last = "no box left"
        for i in self._order(state):
            result = self._push_box(state, i)
            if isinstance(result, str):
                last = f"{self.scenario.objects[i].id}: {result}"
                continue
            return result
        return last

    def _push_box(self, state: WorldState, box: int) -> tuple[list[Step], WorldState] | str:
        p = self.problem
        pose, goal = state.poses[box], p.goals[box]
        rows = []
        for k in range(4):
            offset = float(p.contact_offset(box, k))
            start = contact_pose(pose, k, offset)
            for h in arrival_headings(goal[2], k, float(p.symmetry[box])):
                rows.append((k, offset, start, robot_behind(goal, float(h), offset)))
        lengths = shortest_length(np.array([r[2] for r in rows]), np.array([r[3] for r in rows]), p.spec.r_push)
        others = [j for j in range(p.n) if j != box]
        obstacles = state.obstacles(p).corners[others]
        reason = "no collision-free push"
        for idx in np.argsort(lengths, kind="stable")[:MP_TRIES]:
            self.budget.check()
            k, offset, start, end = rows[int(idx)]
            anchors = np.concatenate([state.poses[:, :2], np.array([goal[:2], start[:2], end[:2]])])
            region = planning_region(p.bounds, anchors, self.push_config.region_margin)
            spec = pushing_spec(p.spec, p.sizes[box], k)
            world = TransitWorld(p.bounds, obstacles, spec, self.push_config, region=region, deadline=self.budget.check)
            push = plan_transit(world, start, end, deadline=self.budget.check)
            self.n_expanded += push.n_expanded
            if push.path is None:
                reason = f"push search: {push.reason}"
                continue
            appr = self.transits.approach_contact(state, state.robot, start)
            if isinstance(appr, str):
                reason = appr
                continue
            path = push.path[:, :3]
            end_box = box_from_robot(path[-1], k, offset)
            step = PushStep(self.scenario.objects[box].id, "delivery", path, Pose(*map(float, pose)),
                            Pose(*map(float, end_box)))  # fmt: skip
            return [TransitStep(appr.path), step], state.moved(box, end_box, path[-1], delivered=True)
        return reason


@dataclass(frozen=True)
class MPOnlyPlanner:
    """The MP-only baseline as a :class:`~planner.registry.Planner`."""

    config: MPOnlyConfig

    def plan(self, scenario: Scenario, budget: Budget) -> Plan:
        """Plan ``scenario`` within ``budget``."""
        return MPOnly(scenario, self.config, budget).run()


ALGORITHM = Algorithm("mp-only", MPOnlyConfig, MPOnlyPlanner, (), "greedy, every push planned by hybrid A* at r_push")
