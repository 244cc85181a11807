"""Cost-ordered depth-first search with backtracking over which box to rearrange next (DESIGN 5.7).

At each depth the PT-graph of the current state lists every box's best candidate, sorted by cost (stable: ties go
to the lower box index). A candidate is realised by relocating its blockers (DESIGN 5.6) and planning every
transit (robot to each pre-push pose); if all of that succeeds the candidate is applied (the delivered box
becomes a static obstacle, relocated boxes stay where they were pushed) and the search recurses; if the recursion
fails, the candidate is undone and the next one tried; none left: backtrack. Greedy mode (ReloPush) commits to the
first candidate that realises and never backtracks. The search stops at success, exhaustion or the time budget
and returns a :class:`~planner.plans.Plan` (with a reason on failure).

An optional ``ordering`` callable reorders the candidate list at each depth (a learned scorer plugs in here); the
default keeps cost order.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from planner.blocking import find_relocations
from planner.config import PlannerConfig
from planner.motion.push_pose import box_from_robot
from planner.plans import Plan, PushStep, Step, TransitStep, failed_plan, path_metrics, refusal
from planner.prerelocation import PrerelocationPlanner
from planner.pt_graph import Candidate, PTGraphBuilder
from planner.pushing import Push, PushChecker, batch_of
from planner.transit_cache import Approach, TransitCache
from planner.world import Problem, WorldState
from relopush_env.geometry import HALF_PI, FloatArray, Pose, rect_corners, wrap_angle
from relopush_env.scenario import Scenario

#: Reorders the candidates of a search node: ``ordering(state, candidates) -> candidates`` (same objects).
CandidateOrdering = Callable[[WorldState, Sequence[Candidate]], Sequence[Candidate]]

#: Robot poses closer than this (metres, radians) are the same pose: the robot continues without a transit.
SAME_POSE = 1e-9


class _RestartError(Exception):
    """A search pass spent its backtracking budget (internal: the search restarts with learned priorities)."""


class BudgetExceededError(Exception):
    """The search ran out of its time budget (internal; becomes a failed plan)."""


@dataclass(frozen=True, eq=False)
class Realised:
    """A candidate turned into plan steps.

    Attributes:
        steps: Transits and pushes in order.
        state: The world after them.
    """

    steps: tuple[Step, ...]
    state: WorldState


def _pose(a: FloatArray) -> Pose:
    return Pose(float(a[0]), float(a[1]), float(a[2]))


class Search:
    """One planning call of the PT-graph planners (``boss``, ``relopush``, ``relopush-b``, ``relopush-bo``)."""

    def __init__(self, scenario: Scenario, config: PlannerConfig, ordering: CandidateOrdering | None = None) -> None:
        """Prepare the caches of one planning call."""
        self.scenario = scenario
        self.config = config
        self.ordering = ordering
        self.problem = Problem.from_scenario(scenario)
        self.checker = PushChecker(self.problem, config.collision)
        self.transits = TransitCache(self.problem, config.transit)
        self.prerelocations = PrerelocationPlanner(self.problem, self.checker, self.transits, config.prerelocation)
        self.builder = PTGraphBuilder(self.problem, self.checker, self.prerelocations, config.graph, config.blockers)
        self.n_expanded = 0
        self.n_backtracks = 0
        self.n_restarts = 0
        #: Boxes promoted by restarts, tried first at every node.
        self.promoted: list[int] = []
        self._dead_ends: Counter[int] = Counter()
        self._pass_backtracks = 0
        self._pass_budget: int | None = None
        self._hopeless_cache: dict[tuple[int, bytes], bool] = {}
        self.last_failure = "no candidate"
        self._deadline = math.inf

    # ----------------------------------------------------------------------------------------------- entry

    def run(self) -> Plan:
        """Plan, within the configured time budget; never raises for an infeasible or timed-out instance."""
        t0 = time.perf_counter()
        self._deadline = t0 + self.config.time_limit_s
        name = self.config.name
        refused = refusal(self.scenario, name)
        if refused is not None:
            return refused
        steps: list[Step] = []
        try:
            ok = self._search_with_restarts(steps)
        except BudgetExceededError:
            reason = f"time limit of {self.config.time_limit_s:g} s reached"
            return failed_plan(
                self.scenario, name, reason, time.perf_counter() - t0, self.n_backtracks, self.n_expanded
            )
        elapsed = time.perf_counter() - t0
        if not ok:
            reason = f"no feasible rearrangement found ({self.n_expanded} nodes expanded; last: {self.last_failure})"
            return failed_plan(self.scenario, name, reason, elapsed, self.n_backtracks, self.n_expanded)
        metrics = path_metrics(steps, self.n_backtracks, self.n_expanded)
        return Plan(self.scenario.name, name, True, None, elapsed, metrics, tuple(steps))

    def _search_with_restarts(self, steps: list[Step]) -> bool:
        """Depth-first search, restarted with learned priorities when a pass spends its backtracking budget.

        A pass that backtracks more than its budget (``restart_backtracks``, doubled at every restart) stops; the
        box most often found unreachable at its dead ends is promoted (tried before the others at every node,
        cost order otherwise) and the search starts again. With the budget at 0 the search is the plain DFS of
        DESIGN 5.7; either way it is complete: the budget grows without bound.
        """
        budget = self.config.restart_backtracks
        while True:
            del steps[:]
            self._pass_backtracks = 0
            self._pass_budget = budget if budget > 0 else None
            self._dead_ends.clear()
            try:
                return self._dfs(self.problem.initial_state(), steps) is None
            except _RestartError:
                fresh = [b for b, _ in self._dead_ends.most_common() if b not in self.promoted]
                if fresh:
                    self.promoted.append(fresh[0])
                budget *= 2
                self.n_restarts += 1

    def _hopeless(self, box: int, pose: FloatArray) -> bool:
        """Whether a box at ``pose`` has no candidate even with every other box removed (cached per pose)."""
        key = (box, pose.tobytes())
        known = self._hopeless_cache.get(key)
        if known is None:
            alone = self.scenario.objects[box].at(pose)
            sc = replace(self.scenario, name=f"{self.scenario.name}:{alone.id}", objects=(alone,),
                         goals=(self.scenario.goal_of(alone.id),))  # fmt: skip
            solo = Search(sc, self.config)
            known = not solo.builder.build(solo.problem.initial_state(), deadline=self.check_time).candidates
            self._hopeless_cache[key] = known
        return known

    def _order(self, candidates: Sequence[Candidate]) -> list[Candidate]:
        """Promoted boxes first (in promotion order), cost order otherwise (stable)."""
        if not self.promoted:
            return list(candidates)
        rank = {b: i for i, b in enumerate(self.promoted)}
        return sorted(candidates, key=lambda c: rank.get(c.box, len(rank)))

    def check_time(self) -> None:
        """Raise :class:`BudgetExceededError` when the budget is spent."""
        if time.perf_counter() > self._deadline:
            raise BudgetExceededError

    # ----------------------------------------------------------------------------------------------- search

    def _dfs(self, state: WorldState, steps: list[Step]) -> set[int] | None:
        """Search from ``state``, appending the steps of a solution to ``steps``.

        Returns:
            ``None`` when solved; otherwise the boxes that could not be rearranged below this node (the dead ends'
            unreachable boxes and the candidates that could not be realised), which the caller moves to the front
            of its remaining candidates: conflict-directed ordering, so that a box shut out by the deliveries
            before it is tried earlier instead of after every permutation of the others.
        """
        if state.done:
            return None
        self.check_time()
        self.n_expanded += 1
        graph = self.builder.build(state, deadline=self.check_time)
        culprits = set(graph.unreachable)
        hopeless = [b for b in graph.unreachable if self._hopeless(b, state.poses[b])]
        if hopeless:
            # More boxes only take options away: a box with no candidate even alone can never be delivered.
            self.last_failure = f"{self._ids(hopeless)} cannot be pushed to its goal even with every other box removed"
            self._dead_ends.update(hopeless)
            return culprits
        if not graph.candidates:
            self.last_failure = f"no pushing path for {self._ids(graph.unreachable)}"
            self._dead_ends.update(graph.unreachable)
            return culprits
        ordered = self._order(graph.candidates)
        pending = list(ordered if self.ordering is None else self.ordering(state, ordered))
        while pending:
            cand = pending.pop(0)
            self.check_time()
            outcome = self.realise(state, cand)
            if isinstance(outcome, str):
                self.last_failure = f"{self.scenario.objects[cand.box].id}: {outcome}"
                culprits.add(cand.box)
                continue
            steps.extend(outcome.steps)
            below = self._dfs(outcome.state, steps)
            if below is None:
                return None
            del steps[len(steps) - len(outcome.steps) :]
            self.n_backtracks += 1
            self._pass_backtracks += 1
            if self._pass_budget is not None and self._pass_backtracks > self._pass_budget:
                raise _RestartError
            culprits |= below
            if self.config.search == "greedy":
                return culprits
            if below:
                pending.sort(key=lambda c: c.box not in below)  # stable: cost order within both groups
        return culprits

    def _ids(self, boxes: Sequence[int]) -> str:
        return ", ".join(self.scenario.objects[b].id for b in boxes) or "any box"

    # ----------------------------------------------------------------------------------------------- realisation

    def _keep_out(self, cand: Candidate) -> FloatArray:
        """Swept robot and box footprints of a candidate's pushes, which relocated blockers must avoid."""
        spec = self.problem.spec
        shapes = []
        size = self.problem.sizes[cand.box]
        for leg in cand.legs:
            for push in leg.pushes:
                poses = push.robot_path(self.config.collision.sample_step)
                shapes.append(spec.footprint.corners(poses))
                boxes = box_from_robot(poses, push.side, push.offset)
                shapes.append(rect_corners(boxes, size[0], size[1]))
        return np.concatenate(shapes, axis=0)

    def _push_step(self, state: WorldState, pushes: Sequence[Push], role: str) -> tuple[PushStep, WorldState]:
        """A plan step for consecutive pushes of one box, with its exact pose bookkeeping, and the state after."""
        box = pushes[0].box
        start = state.poses[box]
        paths = [p.robot_path(self.config.collision.sample_step) for p in pushes]
        path = np.concatenate([paths[0], *(q[1:] for q in paths[1:])], axis=0)
        # The pushed face keeps its index relative to the box's actual heading (DESIGN 2).
        side = int(np.round(wrap_angle(path[0, 2] - start[2]) / HALF_PI)) % 4
        end = box_from_robot(path[-1], side, pushes[0].offset)
        step = PushStep(self.scenario.objects[box].id, role, path, _pose(start), _pose(end))  # type: ignore[arg-type]
        new = state.moved(box, end, path[-1], delivered=(role == "delivery"))
        return step, new

    def _approach(self, state: WorldState, push: Push) -> Approach | str:
        return self.transits.approach(state, state.robot, push)

    def realise(self, state: WorldState, cand: Candidate) -> Realised | str:
        """Turn a candidate into steps: relocate its blockers, then every leg with its transits.

        Returns:
            The steps and the state after them, or the reason the candidate cannot be realised.
        """
        steps: list[Step] = []
        s = state
        if cand.blockers:
            keep_out = self._keep_out(cand)
            for b in cand.blockers:
                self.check_time()
                name = self.scenario.objects[b].id
                sides = self.builder.approachable(s, b)
                relocs = find_relocations(self.problem, s, b, keep_out, self.checker, self.config.blockers, sides)
                if not relocs:
                    return f"no relocation clears blocker {name}"
                found: tuple[Push, Approach] | str = f"blocker {name}: no side reachable"
                for reloc in relocs:
                    appr = self._approach(s, reloc)
                    if not isinstance(appr, str):
                        found = (reloc, appr)
                        break
                    found = f"blocker {name}: {appr}"
                if isinstance(found, str):
                    return found
                steps.append(TransitStep(found[1].path))
                step, s = self._push_step(s, [found[0]], "relocation")
                steps.append(step)
            if not self._legs_free(s, cand):
                return "the relocated blockers obstruct the pushes"
        for leg in cand.legs:
            self.check_time()
            first = leg.pushes[0]
            at_contact = np.abs(s.robot - first.robot_start).max() < SAME_POSE
            if leg.approach or not at_contact:
                if leg.transit is not None and np.abs(leg.transit[0, :3] - s.robot).max() < SAME_POSE:
                    appr = self.transits.approach_along(s, leg.transit, first)
                else:
                    appr = self._approach(s, first)
                if isinstance(appr, str):
                    return appr
                steps.append(TransitStep(appr.path))
            step, s = self._push_step(s, leg.pushes, leg.role)
            steps.append(step)
        return Realised(tuple(steps), s)

    def _legs_free(self, state: WorldState, cand: Candidate) -> bool:
        batch = batch_of([p for leg in cand.legs for p in leg.pushes])
        ignore = np.zeros((len(batch), self.problem.n), dtype=bool)
        ignore[:, cand.box] = True
        return bool(self.checker.check(batch, state.poses, ignore).free().all())


def plan_with_search(
    scenario: Scenario, config: PlannerConfig, ordering: CandidateOrdering | None = None
) -> tuple[Plan, Search]:
    """Plan a scenario with a PT-graph planner configuration; also returns the search (for its statistics)."""
    search = Search(scenario, config, ordering)
    return search.run(), search
