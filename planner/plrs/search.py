"""plRS-Push: depth-first search over box orders, blocking boxes moved to buffers (DESIGN 5.8).

Krontiris and Bekris' non-monotone rearrangement search plRS (RSS 2015), the literature baseline of the
ReloPush-BOSS paper, adapted to a car that pushes:

* A node is a world state. Each child delivers one undelivered box *directly*: one Dubins push at ``r_push``
  from a side the robot can approach to the goal (any arrival heading that leaves the box at its goal modulo its
  symmetry), preceded by the transit to the push's contact pose. There are no prerelocations.
* Boxes are tried in order: those with a free push first (the monotone moves of mRS), then those whose push is
  blocked only by undelivered boxes, each by its best push (fewest blockers, then shortest); ties to the lower
  index. A box whose every push leaves the workspace or hits a delivered box has no child at this node.
* A blocked push clears its way (plRS's non-monotone step): the first box in its way is pushed to a *buffer*
  (:mod:`planner.plrs.buffers`: a free pose off the blocked path, reached by a straight or a Dubins push); a
  buffer push that is blocked itself clears its own first blocker the same way, up to ``max_depth`` levels. The
  push is then checked again, up to ``max_clears`` times. Buffer pushes are ``relocation`` steps.
* Delivered boxes are static obstacles and never move again; neither do the box being delivered and the boxes
  whose clearing is under way.
* When a subtree fails its delivery is undone and the next box is tried (backtracking). A box configuration
  found dead is not expanded again, whatever the robot's pose (the robot can drive almost anywhere in these
  worlds; the pruning keeps the search from enumerating the orders of the same deliveries).

The search ends at success, when the root is exhausted (``no feasible rearrangement found (...)``) or at the
time budget (``time limit of 120 s reached``), checked inside every loop; it is deterministic (the buffers come
from a seeded generator, every order has a stable tie-break).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from planner.motion.push_pose import arrival_headings, box_from_robot
from planner.plans import Plan, PushRole, PushStep, Step, TransitStep
from planner.plrs.buffers import BufferSampler, first_in_way, swept_corners
from planner.plrs.config import PlrsPushConfig
from planner.pushing import Push, PushBatch, PushChecker, batch_of, make_pushes
from planner.registry import Algorithm, Budget, Failure, PlanningCall
from planner.transit_cache import TransitCache
from planner.world import Problem, WorldState
from relopush_env.geometry import BoolArray, FloatArray, Pose
from relopush_env.scenario import Scenario


@dataclass(frozen=True, eq=False)
class Moves:
    """Steps that move boxes, and the world after them.

    Attributes:
        steps: Transits and pushes in order.
        state: The world after the last step.
    """

    steps: tuple[Step, ...]
    state: WorldState


@dataclass(frozen=True, eq=False)
class Option:
    """A direct push of a box to its goal at a search node.

    Attributes:
        push: The push.
        blockers: Undelivered boxes in its way (cleared to buffers before it).
    """

    push: Push
    blockers: tuple[int, ...]


def _pose(a: FloatArray) -> Pose:
    return Pose(float(a[0]), float(a[1]), float(a[2]))


class PlrsSearch(PlanningCall):
    """One planning call of plRS-Push."""

    config: PlrsPushConfig

    def __init__(self, scenario: Scenario, config: PlrsPushConfig, budget: Budget | None = None) -> None:
        """A search of ``scenario`` with fresh caches (its push checks and transits)."""
        super().__init__(scenario, config, budget)
        self.problem = Problem.from_scenario(scenario)
        self.checker = PushChecker(self.problem, config.collision)
        self.transits = TransitCache(self.problem, config.transit)
        self.transits.deadline = self.budget.check
        self.buffers = BufferSampler(self.problem, config.collision, config, config.approach_room)
        self.last_failure = "no box left to deliver"
        self._dead: set[bytes] = set()

    def search(self) -> list[Step] | Failure:
        """The steps of a plan, or why the search found none (the skeleton is :meth:`PlanningCall.run`)."""
        steps: list[Step] = []
        if self._dfs(self.problem.initial_state(), steps):
            return steps
        return Failure(f"no feasible rearrangement found ({self.n_expanded} nodes expanded; last: {self.last_failure})")

    def _id(self, box: int) -> str:
        return self.scenario.objects[box].id

    # ----------------------------------------------------------------------------------------------- search

    def _dfs(self, state: WorldState, steps: list[Step]) -> bool:
        """Search from ``state``, appending the steps of a solution to ``steps``; whether one was found."""
        if state.done:
            return True
        key = state.key()
        if key in self._dead:
            return False
        self.budget.check()
        self.n_expanded += 1
        for box, options in self._order(state):
            moves = self._deliver(state, box, options)
            if isinstance(moves, str):
                self.last_failure = f"{self._id(box)}: {moves}"
                continue
            steps.extend(moves.steps)
            if self._dfs(moves.state, steps):
                return True
            del steps[len(steps) - len(moves.steps) :]
            self.n_backtracks += 1
        self._dead.add(key)
        return False

    def options(self, state: WorldState, box: int) -> list[Option]:
        """The direct pushes of ``box`` to its goal that hit no wall and no delivered box, best first.

        Fewest blockers first, then shortest; ties keep the construction order (lower side, then arrival).
        """
        p = self.problem
        sides = np.flatnonzero(self._approachable(state, box))
        rows = [(int(k), float(h)) for k in sides for h in arrival_headings(p.goals[box, 2], int(k), p.symmetry[box])]
        if not rows:
            return []
        n = len(rows)
        sides_of = np.array([r[0] for r in rows])
        arrivals = np.array([r[1] for r in rows])
        start = np.broadcast_to(state.poses[box], (n, 3))
        batch = make_pushes(p, np.full(n, box), sides_of, start, np.broadcast_to(p.goals[box], (n, 3)), arrivals)
        usable, blockers = self._classify(state, batch, frozenset({box}))
        found = [Option(batch.push(i), blockers[i]) for i in range(n) if usable[i]]
        return sorted(found, key=lambda o: (len(o.blockers), o.push.length))

    def _order(self, state: WorldState) -> list[tuple[int, list[Option]]]:
        """The undelivered boxes in the order tried, each with its direct pushes (best first).

        Boxes with a free push first, then those blocked only by undelivered boxes, each by its best push
        (fewest blockers, then shortest); boxes with no direct push at all last; ties to the lower index.
        """
        ranked = []
        for box in state.undelivered:
            self.budget.check()
            found = self.options(state, box)
            key = (2, 0.0, box) if not found else (int(bool(found[0].blockers)), found[0].push.length, box)
            ranked.append((key, box, found))
        ranked.sort(key=lambda r: r[0])
        return [(box, found) for _, box, found in ranked]

    def _deliver(self, state: WorldState, box: int, options: list[Option]) -> Moves | str:
        """Deliver ``box`` by one of its best direct pushes, clearing the boxes in its way first.

        A box with no direct push at all (every one leaves the workspace or hits a delivered box) is first
        pushed to a buffer of its own from which it has one (a ``prerelocation`` step), as plRS moves an object
        that cannot reach its goal to an intermediate place.
        """
        if options:
            return self._push_to_goal(state, box, options)
        last = "no direct push to its goal, and no buffer from which there is one"
        for push in self._buffers(state, box, np.zeros((0, 4, 2)), frozenset({box}), 0):
            first = self._execute(state, push, "prerelocation", np.zeros((0, 4, 2)), frozenset({box}), 0)
            if isinstance(first, str):
                last = f"to a buffer: {first}"
                continue
            then = self._push_to_goal(first.state, box, self.options(first.state, box))
            if isinstance(then, str):
                last = f"from its buffer: {then}"
                continue
            return Moves((*first.steps, *then.steps), then.state)
        return last

    def _push_to_goal(self, state: WorldState, box: int, options: list[Option]) -> Moves | str:
        """The first of the best ``pushes_per_box`` direct pushes that can be carried out."""
        last = "every push to its goal leaves the workspace or hits a delivered box"
        for option in options[: self.config.pushes_per_box]:
            moves = self._execute(state, option.push, "delivery", np.zeros((0, 4, 2)), frozenset({box}), 0)
            if not isinstance(moves, str):
                return moves
            last = moves
        return last

    # ----------------------------------------------------------------------------------------------- moves

    def _approachable(self, state: WorldState, box: int) -> BoolArray:
        """Sides of ``box`` the robot can approach (the PT-graph's approach room, DESIGN 5.4)."""
        cfg = self.config
        return state.approachable(self.problem, box, cfg.approach_room, cfg.collision.robot_clearance)

    def _classify(
        self, state: WorldState, batch: PushBatch, protected: frozenset[int]
    ) -> tuple[BoolArray, list[tuple[int, ...]]]:
        """Which pushes are usable (no wall, no delivered or protected box hit) and the boxes each would clear."""
        n = len(batch)
        ignore = np.zeros((n, self.problem.n), dtype=bool)
        ignore[np.arange(n), batch.box] = True
        res = self.checker.check(batch, state.poses, ignore)
        fixed = np.array(state.delivered)
        fixed[list(protected)] = True
        usable = ~res.wall & ~(res.hits & fixed[None, :]).any(axis=1)
        return usable, [tuple(int(j) for j in np.flatnonzero(row)) for row in res.hits]

    def _execute(
        self, state: WorldState, push: Push, role: PushRole, keep_out: FloatArray, protected: frozenset[int], depth: int
    ) -> Moves | str:
        """Carry out one push: clear the boxes in its way (first one first), then the transit and the push.

        Args:
            state: The world.
            push: The push.
            role: ``delivery``, ``prerelocation`` (a box to its own buffer) or ``relocation`` (a blocker to one).
            keep_out: Corners of the swept footprints the boxes cleared on the way must keep clear of (the pushes
                this one makes way for).
            protected: Boxes that must not move (the pushed box and those whose clearing is under way).
            depth: Blocker levels above this push (its blockers are cleared at ``depth + 1``).
        """
        cfg = self.config
        steps: list[Step] = []
        s = state
        single = batch_of([push])
        for attempt in range(cfg.max_clears + 1):
            self.budget.check()
            usable, hits = self._classify(s, single, protected)
            if not usable[0]:
                return "the push leaves the workspace or hits a box that may not move"
            blockers = hits[0]
            if not blockers:
                appr = self.transits.approach(s, s.robot, push)
                if isinstance(appr, str):
                    return appr
                step, after = self._push_step(s, push, role)
                return Moves((*steps, TransitStep(appr.path), step), after)
            names = ", ".join(self._id(b) for b in blockers)
            if depth >= cfg.max_depth:
                return f"blocked by {names} ({cfg.max_depth} levels of blockers cleared already)"
            if attempt == cfg.max_clears:
                return f"still blocked by {names} after {cfg.max_clears} clearings"
            first = first_in_way(self.problem, push, blockers, s.poses, self.config.collision.sample_step)
            zone = np.concatenate([keep_out, swept_corners(self.problem, push, self.config.collision.sample_step)])
            cleared = self._clear(s, first, zone, protected, depth + 1)
            if isinstance(cleared, str):
                return f"blocker {self._id(first)}: {cleared}"
            steps.extend(cleared.steps)
            s = cleared.state
        raise AssertionError("unreachable: the loop returns on its last attempt")

    def _clear(
        self, state: WorldState, box: int, keep_out: FloatArray, protected: frozenset[int], depth: int
    ) -> Moves | str:
        """Push ``box`` to a buffer clear of ``keep_out`` (clearing its own blockers when ``depth`` allows)."""
        guard = protected | {box}
        last = "no free buffer off the path from which it could be delivered"
        for push in self._buffers(state, box, keep_out, guard, depth):
            moves = self._execute(state, push, "relocation", keep_out, guard, depth)
            if not isinstance(moves, str):
                return moves
            last = moves
        return last

    def _buffers(
        self, state: WorldState, box: int, keep_out: FloatArray, guard: frozenset[int], depth: int
    ) -> Iterator[Push]:
        """The buffer pushes of ``box`` worth trying, at most ``buffers_per_blocker`` of them.

        In the order of :meth:`BufferSampler.candidates`, ``check_chunk`` at a time; within a chunk the free
        pushes before those that need a blocker cleared (only when ``depth`` allows it). A push that leaves the
        workspace or hits a delivered or guarded box is skipped, and so is a buffer from which the box has no
        direct push to its goal (it would be a dead end).
        """
        cfg = self.config
        batch = self.buffers.candidates(state, box, self._approachable(state, box), keep_out)
        if batch is None:
            return
        tried = 0
        for lo in range(0, len(batch), cfg.check_chunk):
            self.budget.check()
            part = batch.take(np.arange(lo, min(len(batch), lo + cfg.check_chunk)))
            usable, hits = self._classify(state, part, guard)
            free = [i for i in range(len(part)) if usable[i] and not hits[i]]
            blocked = [i for i in range(len(part)) if usable[i] and hits[i]] if depth < cfg.max_depth else []
            for i in free + blocked:
                push = part.push(i)
                if not self._onward(state, push):
                    continue
                yield push
                tried += 1
                if tried >= cfg.buffers_per_blocker:
                    return

    def _onward(self, state: WorldState, push: Push) -> bool:
        """Whether the box, once in its buffer, still has a direct push to its goal.

        A box left where it cannot be delivered from would make its buffer a dead end.
        """
        there = state.moved(push.box, push.box_end, push.robot_end)
        return bool(self.options(there, push.box))

    def _push_step(self, state: WorldState, push: Push, role: PushRole) -> tuple[PushStep, WorldState]:
        """A plan step for a push, and the world after it."""
        path = push.robot_path(self.config.collision.sample_step)
        end = box_from_robot(path[-1], push.side, push.offset)
        step = PushStep(self._id(push.box), role, path, _pose(state.poses[push.box]), _pose(end))
        return step, state.moved(push.box, end, path[-1], delivered=(role == "delivery"))


@dataclass(frozen=True)
class PlrsPlanner:
    """plRS-Push as a :class:`~planner.registry.Planner`: one :class:`PlrsSearch` per scenario."""

    config: PlrsPushConfig

    def plan(self, scenario: Scenario, budget: Budget) -> Plan:
        """Plan ``scenario`` within ``budget``."""
        return PlrsSearch(scenario, self.config, budget).run()


ALGORITHM = Algorithm(
    "plrs", PlrsPushConfig, PlrsPlanner, (), "plRS-Push: DFS over box orders, direct pushes, blockers to buffers"
)
