"""Depth-first search with backtracking over which box to rearrange next (DESIGN 5.7).

Each node is a world state. Its PT-graph (:mod:`planner.pt_graph`) gives every box still to deliver up to
``candidates_per_box`` candidates (its shortest direct or via path and its prerelocations); the search tries them
in precedence order (:mod:`planner.agenda`): conflict-directed moves first, then restart promotions, then cost
(or a scorer's score), then box index. A candidate is realised by relocating its blockers (DESIGN 5.6) and
planning every transit (robot to each pre-push pose); if all of that succeeds the candidate is applied (the
delivered box becomes a static obstacle, relocated boxes stay where they were pushed) and the search recurses; if
the recursion fails, the candidate is undone and the next one tried; none left: backtrack. Greedy mode (ReloPush)
commits to the first candidate that realises and never backtracks. The search stops at success, exhaustion or the
time budget and returns a :class:`~planner.plans.Plan` (with a reason on failure).

Candidates are built lazily when the configuration asks (``lazy: bounds`` or ``learned``): a box's expensive
prerelocation search runs only when the box comes up in the precedence order. A :class:`~planner.scoring.
CandidateScorer` may order boxes and candidates (``lazy: learned`` needs one), and a trace callback receives a
:class:`~planner.trace.NodeRecord` of every expanded node when the search ends.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from planner.agenda import Agenda, ScoreCandidates, box_bound_free, waves
from planner.blocking import chain_partners, find_relocations, push_footprints
from planner.config import PtGraphConfig
from planner.conflicts import Nogood, NogoodStore, establishing_depth, smallest_prefix
from planner.context import PlanningContext
from planner.features import box_features, candidate_features
from planner.motion.push_pose import box_from_robot
from planner.plans import Plan, PushStep, Step, TransitStep, path_length
from planner.pt_graph import Candidate, NodeGraph
from planner.pushing import Push, batch_of
from planner.registry import Algorithm, Budget, Failure, PlanningCall
from planner.scoring import CandidateScorer, SearchNode, checked_scores
from planner.solo import SoloWorlds, conflict_counts, swept_footprints, world_of
from planner.trace import CandidateRecord, NodeRecord, Outcome
from planner.transit_cache import Approach
from planner.world import WorldState
from relopush_env.errors import ConfigError
from relopush_env.geometry import HALF_PI, BoolArray, FloatArray, Pose, wrap_angle
from relopush_env.scenario import Scenario

#: Receives the record of every expanded node when a search ends, in expansion order.
TraceCallback = Callable[[NodeRecord], None]

#: Robot poses closer than this (metres, radians) are the same pose: the robot continues without a transit.
SAME_POSE = 1e-9


def _note(record: NodeRecord | None, agenda: Agenda, cand: Candidate, outcome: Outcome) -> None:
    if record is not None:
        record.tried.append((agenda.built.index(cand), outcome))


class _HopelessError(Exception):
    """A box built at a learned node has no candidate even alone: the node is a dead end (internal)."""

    def __init__(self, box: int) -> None:
        super().__init__(box)
        self.box = box


class _RestartError(Exception):
    """A search pass spent its backtracking budget (internal: the search restarts with learned priorities)."""


@dataclass(frozen=True)
class _Fail:
    """Why a subtree failed (internal).

    Attributes:
        culprits: The boxes that could not be rearranged below it (moved ahead at the node that tries again).
        jump: The depth of the node that tries its next candidate; the nodes below it give up at once, since the
            facts that failed were in place before their choices (conflict-directed backjumping; ``depth - 1``
            is chronological backtracking).
    """

    culprits: frozenset[int]
    jump: int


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


def _moved(before: WorldState, after: WorldState) -> frozenset[int]:
    """The boxes whose pose or delivered flag differs between two states."""
    poses = np.flatnonzero((before.poses != after.poses).any(axis=1)).tolist()
    flags = [b for b, (x, y) in enumerate(zip(before.delivered, after.delivered, strict=True)) if x != y]
    return frozenset(poses + flags)


class Search(PlanningCall):
    """One planning call of the PT-graph planners (``boss``, ``relopush``, ``relopush-b``, ``relopush-bo``)."""

    config: PtGraphConfig

    def __init__(
        self,
        context: PlanningContext,
        scorer: CandidateScorer | None = None,
        trace: TraceCallback | None = None,
        budget: Budget | None = None,
    ) -> None:
        """Search with the caches of ``context`` (one planning call).

        Args:
            context: The problem and its cached collaborators.
            scorer: Orders boxes and candidates (lower scores first); required by ``lazy: learned``.
            trace: Receives a record of every expanded node when the search ends.
            budget: The time budget (default: the configuration's, from now); a caller that asks the search
                for pieces (:meth:`realise`) may replace ``self.budget`` before each question.

        Raises:
            ConfigError: ``lazy: learned`` without a scorer, or a scorer with ``lazy: bounds`` (whose order must
                stay the cost order) or with ``goal_conflict_m`` (a charge in metres).
        """
        config = context.config
        if config.lazy == "learned" and scorer is None:
            raise ConfigError(
                f"planner {config.name!r} (lazy: learned) ranks boxes with a learned scorer: pass one "
                "(agents.learning.policies.load_policy('scorer'), or `relopush plan --scorer PATH`)"
            )
        if config.lazy == "bounds" and scorer is not None:
            raise ConfigError(f"planner {config.name!r} (lazy: bounds) keeps the cost order: it takes no scorer")
        if config.goal_conflict_m > 0.0 and scorer is not None:
            raise ConfigError(
                f"planner {config.name!r} charges goal conflicts in metres (goal_conflict_m = "
                f"{config.goal_conflict_m}) and a scorer's scores are not metres: set goal_conflict_m: 0 to use one"
            )
        super().__init__(context.scenario, config, budget)
        self.context = context
        self.scorer = scorer
        self.trace = trace
        self._records: list[NodeRecord] = []
        self._built: dict[int, list[Candidate]] = {}
        self.problem = context.problem
        self.checker = context.checker
        self.transits = context.transits
        self.builder = context.builder
        #: Boxes promoted by restarts, tried first at every node.
        self.promoted: list[int] = []
        self._dead_ends: Counter[int] = Counter()
        self._pass_backtracks = 0
        self._pass_budget: int | None = None
        self.solo = SoloWorlds(self.problem, config, self.check_time, context.lasting)
        self.last_failure = "no candidate"
        #: Per decision on the current path (index = the depth of its node): the boxes it moved.
        self._moves: list[frozenset[int]] = []
        #: Per decision on the current path: the box it delivered.
        self._delivers: list[int] = []
        #: Box configurations whose subtree failed, and the boxes it could not rearrange (the robot pose aside).
        self._dead: dict[bytes, frozenset[int]] = {}
        self.nogoods = NogoodStore()
        self._backjump = config.backjump and config.search == "dfs"
        self._reduced: dict[tuple[int, ...], PlanningContext] = {}
        # Transit worlds and searches check the budget inside their builds (a large room must not outlast it).
        self.transits.deadline = self.check_time

    @classmethod
    def create(
        cls,
        scenario: Scenario,
        config: PtGraphConfig,
        scorer: CandidateScorer | None = None,
        trace: TraceCallback | None = None,
        budget: Budget | None = None,
    ) -> Search:
        """A search of ``scenario`` with fresh caches (see :meth:`__init__`)."""
        return cls(PlanningContext.create(scenario, config), scorer, trace, budget)

    # ----------------------------------------------------------------------------------------------- entry

    def search(self) -> list[Step] | Failure:
        """The steps of a plan, or why the search found none (the skeleton is :meth:`PlanningCall.run`)."""
        steps: list[Step] = []
        if self._search_with_restarts(steps):
            return steps
        return Failure(f"no feasible rearrangement found ({self.n_expanded} nodes expanded; last: {self.last_failure})")

    def finish(self, plan: Plan) -> None:
        """Hand the trace over once the plan is known."""
        self._emit_trace(plan)

    def _emit_trace(self, result: Plan) -> None:
        """Hand every node record to the trace callback, with the cost-to-go of the nodes on the plan's path."""
        if self.trace is None:
            return
        pushes = [path_length(s.path) if isinstance(s, PushStep) else 0.0 for s in result.steps]
        for record in self._records:
            built = self._built.get(record.index, [])
            rows = candidate_features(built)
            record.candidates = [
                CandidateRecord(c.box, c.cost, c.kind, c.blockers, tuple(leg.length for leg in c.legs), tuple(row))
                for c, row in zip(built, rows.tolist(), strict=True)
            ]
            record.solved = any(outcome == "solved" for _, outcome in record.tried)
            if result.success and record.solved:
                record.cost_to_go = float(sum(pushes[record.steps_before :]))
            self.trace(record)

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
            del self._moves[:], self._delivers[:]
            try:
                return self._dfs(self.problem.initial_state(), steps) is None
            except _RestartError:
                fresh = [b for b, _ in self._dead_ends.most_common() if b not in self.promoted]
                if fresh:
                    self.promoted.append(fresh[0])
                budget *= 2

    def check_time(self) -> None:
        """Raise :class:`~planner.registry.BudgetExceededError` when the budget is spent."""
        self.budget.check()

    # ----------------------------------------------------------------------------------------------- search

    def _dfs(self, state: WorldState, steps: list[Step], depth: int = 0) -> _Fail | None:
        """Search from ``state``, appending the steps of a solution to ``steps``.

        Returns:
            ``None`` when solved; otherwise why not (:class:`_Fail`): the boxes that could not be rearranged below
            this node (the dead ends' unreachable boxes and the candidates that could not be realised), which the
            node that tries again moves to the front of its remaining candidates (conflict-directed ordering, so
            that a box shut out by the deliveries before it is tried earlier instead of after every permutation
            of the others), and the depth of that node.
        """
        if state.done:
            return None
        self.check_time()
        known = self._known_dead(state, depth)
        if known is not None:
            return known
        self.n_expanded += 1
        lazy = self.config.lazy
        node = self.builder.node(state, deadline=self.check_time)
        view = self._view(node, depth)
        record = self._record(state, depth, view, len(steps))
        # A node in bounds mode first asks whether some box has no candidate even alone (cached per pose): such a
        # node is a dead end, found by building every box as a full build would. With every box built, the same
        # test runs on the unreachable boxes; more boxes only take options away, so both find the same dead ends.
        # The learned mode makes no such promise and asks only of the boxes it builds (see _agenda).
        if lazy == "off" or (lazy == "bounds" and any(self.solo.hopeless(b, state.poses[b]) for b in node.boxes)):
            self._build_node(node)
            dead = self._dead_end(node, depth)
            if dead is not None:
                if record is not None:
                    self._built[record.index] = list(node.graph().candidates)
                return dead
        agenda = self._agenda(node, view)
        if record is not None:
            self._built[record.index] = agenda.built
        culprits: set[int] = set()
        while True:
            try:
                cand = agenda.pop()
            except _HopelessError as hopeless:
                self.last_failure = (
                    f"{self._ids([hopeless.box])} cannot be pushed to its goal even with every other box removed"
                )
                self._dead_ends[hopeless.box] += 1
                stuck = culprits | set(node.graph().unreachable) | {hopeless.box}
                return self._learn(state, [hopeless.box], [], frozenset(stuck), depth)
            if cand is None:
                if agenda.built or node.thorough_done:
                    break
                # Every box is built and none has a candidate: the thorough look a full build takes.
                agenda.add([c for cands in node.thorough().values() for c in cands])
                dead = self._dead_end(node, depth)
                if dead is not None:
                    return dead
                continue
            self.check_time()
            outcome = self.realise(state, cand)
            if isinstance(outcome, str):
                self.last_failure = f"{self.scenario.objects[cand.box].id}: {outcome}"
                culprits.add(cand.box)
                _note(record, agenda, cand, "unrealisable")
                continue
            steps.extend(outcome.steps)
            self._moves[depth:] = [_moved(state, outcome.state)]
            self._delivers[depth:] = [cand.box]
            below = self._dfs(outcome.state, steps, depth + 1)
            del self._moves[depth:], self._delivers[depth:]
            if below is None:
                _note(record, agenda, cand, "solved")
                return None
            _note(record, agenda, cand, "failed")
            del steps[len(steps) - len(outcome.steps) :]
            self.n_backtracks += 1
            culprits |= below.culprits
            self._pass_backtracks += 1
            if self._pass_budget is not None and self._pass_backtracks > self._pass_budget:
                raise _RestartError
            if below.jump < depth:
                # What failed below was in place before this node chose: its other candidates fail the same way.
                return _Fail(frozenset(culprits), below.jump)
            if self.config.search == "greedy":
                break
            agenda.move_to_front(set(below.culprits))
        # The node gives up: its culprits include every unreachable box, whatever was built lazily.
        node.build_all()
        failed = frozenset(culprits | set(node.graph().unreachable))
        if self.config.search == "dfs":
            self._dead[state.key()] = failed
        return _Fail(failed, depth - 1)

    def _known_dead(self, state: WorldState, depth: int) -> _Fail | None:
        """A state whose configuration failed before, or that holds a learned nogood (``None``: neither)."""
        failed = self._dead.get(state.key())
        if failed is not None:
            return _Fail(failed, depth - 1)
        if not self._backjump:
            return None
        nogood = self.nogoods.match(state)
        if nogood is None:
            return None
        self.last_failure = f"no pushing path for {self._ids(sorted(b for b, _ in nogood.poses))} (learned)"
        return _Fail(frozenset(b for b, _ in nogood.poses), establishing_depth(sorted(nogood.boxes), self._moved_at))

    def _moved_at(self, box: int) -> int:
        """The depth of the last decision on the current path that moved ``box`` (-1: none)."""
        return max((d for d, moved in enumerate(self._moves) if box in moved), default=-1)

    def _build_node(self, node: NodeGraph) -> None:
        """Build every box, and take the thorough look when no box has a candidate (a full PT-graph build)."""
        node.build_all()
        if not node.graph().candidates:
            node.thorough()

    def _dead_end(self, node: NodeGraph, depth: int) -> _Fail | None:
        """Why a fully built node is a dead end (``None``: it is not)."""
        graph = node.graph()
        unreachable = graph.unreachable
        hopeless = [b for b in unreachable if self.solo.hopeless(b, node.state.poses[b])]
        if hopeless:
            # More boxes only take options away: a box with no candidate even alone can never be delivered.
            self.last_failure = f"{self._ids(hopeless)} cannot be pushed to its goal even with every other box removed"
            self._dead_ends.update(hopeless)
            # The box moved last the longest ago explains the dead end the farthest back.
            first = min(hopeless, key=self._moved_at)
            return self._learn(node.state, [first], [], frozenset(unreachable), depth)
        if not graph.candidates:
            self.last_failure = f"no pushing path for {self._ids(unreachable)}"
            self._dead_ends.update(unreachable)
            return self._explain(node.state, list(unreachable), depth)
        return None

    def _learn(
        self, state: WorldState, boxes: Sequence[int], delivered: Sequence[int], culprits: frozenset[int], depth: int
    ) -> _Fail:
        """A dead end explained by ``boxes`` (undelivered, at their poses) and ``delivered``: remember and jump."""
        if self.config.search == "dfs":
            self._dead[state.key()] = culprits
        if not self._backjump:
            return _Fail(culprits, depth - 1)
        poses = tuple((b, state.poses[b].tobytes()) for b in boxes)
        self.nogoods.add(Nogood(poses, frozenset(delivered)))
        return _Fail(culprits, establishing_depth([*boxes, *delivered], self._moved_at))

    def _explain(self, state: WorldState, stuck: list[int], depth: int) -> _Fail:
        """Explain a node where no box has a candidate by the fewest boxes delivered first on the path.

        The stuck boxes are put in worlds of their own with the boxes delivered before them on the path, in the
        order they were delivered (and any box at its goal from the start): the smallest such prefix in which
        none of them has a candidate is the nogood (:func:`planner.conflicts.smallest_prefix`), so the search
        resumes at the decision that delivered its last box, or that last moved a stuck box if that came later.
        """
        culprits = frozenset(stuck)
        if not self._backjump:
            return self._learn(state, stuck, [], culprits, depth)
        order = list(self._delivers)
        fixed = [b for b in range(self.problem.n) if state.delivered[b] and b not in order]
        j = smallest_prefix(len(order), lambda k: self._stuck(state, stuck, [*fixed, *order[:k]]))
        return self._learn(state, stuck, order[:j], culprits, depth)

    def _stuck(self, state: WorldState, boxes: Sequence[int], delivered: Sequence[int]) -> bool:
        """Whether none of ``boxes`` has a candidate in a world of only them and the ``delivered`` boxes.

        The world is a planning problem of its own (those boxes of the scenario), in ``state``'s poses; its
        context is kept for the other questions about the same boxes.
        """
        keep = tuple(sorted({*boxes, *delivered}))
        context = self._reduced.get(keep)
        if context is None:
            context = self._reduced[keep] = world_of(self.problem, keep, self.config, self.check_time, "reduced")
        done = set(delivered)
        reduced = WorldState(state.poses[list(keep)], tuple(b in done for b in keep), state.robot)
        return not context.builder.build(reduced, deadline=self.check_time).candidates

    def _view(self, node: NodeGraph, depth: int) -> SearchNode | None:
        """The node as a scorer and the trace see it (``None`` when neither is there)."""
        if self.scorer is None and self.trace is None:
            return None
        return SearchNode(self.problem, node.state, depth, node.boxes, box_features(node, depth), ())

    def _record(self, state: WorldState, depth: int, view: SearchNode | None, steps_before: int) -> NodeRecord | None:
        if self.trace is None or view is None:
            return None
        record = NodeRecord(
            len(self._records), depth, view.boxes_left, np.array(state.poses), np.array(state.robot),
            view.features.values, steps_before=steps_before,
        )  # fmt: skip
        self._records.append(record)
        return record

    def _agenda(self, node: NodeGraph, view: SearchNode | None) -> Agenda:
        """The precedence order of the node's candidates, by the configured laziness and scorer."""
        score: ScoreCandidates | None = None
        scorer = self.scorer
        if scorer is not None and view is not None:
            built: list[Candidate] = []

            def score(candidates: Sequence[Candidate]) -> FloatArray:
                at = replace(view, candidates=(*built, *candidates))
                built.extend(candidates)
                return checked_scores(scorer.score_candidates(at, candidates), len(candidates), "candidate")

        lazy = self.config.lazy
        if lazy != "learned":
            return self._cost_agenda(node, score)
        assert scorer is not None
        assert view is not None
        ranks = checked_scores(scorer.score_boxes(view), len(node.boxes), "box")
        order = [node.boxes[i] for i in np.argsort(ranks, kind="stable")]
        # A box that needs no prerelocation search is cheap to build (its direct and via edges are checked
        # already): every such box is in the first wave; the scorer decides which expensive boxes join it.
        expensive = [b for b in order if node.needs_prerelocation(b)]
        groups = {b: 0 for b in node.boxes} | waves(expensive, self.config.learned_top_k)

        def dead_end(box: int, candidates: Sequence[Candidate]) -> None:
            if not candidates and self.solo.hopeless(box, node.state.poses[box]):
                raise _HopelessError(box)

        return Agenda(node.boxes, node.candidates, box_bound_free, score, groups, self.promoted, dead_end)

    def _cost_agenda(self, node: NodeGraph, score: ScoreCandidates | None) -> Agenda:
        """The agenda of the cost-ordered modes (``off``, ``bounds``), goal conflicts charged when configured.

        With ``goal_conflict_m``, in a room of at least ``goal_conflict_min_boxes`` boxes, every candidate of a box
        costs that many metres more per other box whose cheapest solo delivery sweeps over the box's goal
        (:func:`planner.solo.conflict_counts`, DESIGN 5.7): a box whose goal lies across the others' ways is
        delivered after them. The charge is the same for every candidate of a box, so a box's cost bound plus its
        charge still bounds its candidates' values, and ``bounds`` keeps the order of ``off``.
        """
        config = self.config
        bound = None if config.lazy == "off" or node.is_complete() else node.lower_bound
        charge = config.goal_conflict_m
        if charge <= 0.0 or self.problem.n < config.goal_conflict_min_boxes:
            return Agenda(node.boxes, node.candidates, bound, score, promoted=self.promoted)
        extra = {b: charge * n for b, n in conflict_counts(self.solo, node.state, node.boxes).items()}

        def charged(candidates: Sequence[Candidate]) -> FloatArray:
            base = np.array([c.cost for c in candidates]) if score is None else score(candidates)
            return np.asarray(base + np.array([extra[c.box] for c in candidates]), dtype=float)

        def charged_bound(box: int) -> float:
            assert bound is not None
            return bound(box) + extra[box]

        return Agenda(
            node.boxes, node.candidates, None if bound is None else charged_bound, charged, promoted=self.promoted
        )

    def _ids(self, boxes: Sequence[int]) -> str:
        return ", ".join(self.scenario.objects[b].id for b in boxes) or "any box"

    # ----------------------------------------------------------------------------------------------- realisation

    def _keep_out(self, cand: Candidate) -> FloatArray:
        """Swept robot and box footprints of a candidate's pushes, which relocated blockers must avoid."""
        return swept_footprints(self.problem, cand, self.config.collision.sample_step)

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
                cleared = self._clear(s, b, keep_out, cand.box)
                if isinstance(cleared, str):
                    return cleared
                steps.extend(cleared.steps)
                s = cleared.state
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

    def _clear(self, state: WorldState, box: int, keep_out: FloatArray, delivering: int) -> Realised | str:
        """Relocate blocker ``box`` clear of ``keep_out``, first moving one box in its way if it has to be.

        A blocker with no straight relocation of its own may have one once another box is moved: one in its
        pushes' way or where the robot would stand behind it (DESIGN 5.6, chains of two; ``blockers.chain``).
        That box is relocated clear of ``keep_out`` and of the blocker's relocation, then the blocker.
        """
        self.check_time()
        relocs = self._relocations(state, box, keep_out)
        config = self.config.blockers
        if relocs or config.chain == 0:
            return self._relocate(state, box, relocs)
        movable = [j for j in range(self.problem.n) if j not in (box, delivering) and not state.delivered[j]]

        def approachable(b: int, ignored: tuple[int, ...]) -> BoolArray:
            return self.builder.approachable(state, b, ignored)

        partners = chain_partners(self.problem, state, box, keep_out, self.checker, config, movable, approachable)
        for other, planned in partners:
            self.check_time()
            push = planned[0]
            room = (
                float(self.problem.prepush_offset(push.box, push.side)) - push.offset + self.config.graph.approach_room
            )
            around = np.concatenate(
                [keep_out, push_footprints(self.problem, push, room, self.config.collision.sample_step)]
            )
            first = self._relocate(state, other, self._relocations(state, other, around))
            if isinstance(first, str):
                continue
            then = self._relocate(first.state, box, self._relocations(first.state, box, keep_out))
            if not isinstance(then, str):
                return Realised(first.steps + then.steps, then.state)
        return self._relocate(state, box, relocs)

    def _relocations(self, state: WorldState, box: int, keep_out: FloatArray) -> list[Push]:
        sides = self.builder.approachable(state, box)
        return find_relocations(self.problem, state, box, keep_out, self.checker, self.config.blockers, sides)

    def _relocate(self, state: WorldState, box: int, relocs: Sequence[Push]) -> Realised | str:
        """The first of ``relocs`` whose spot the box could be delivered from and whose approach is found."""
        name = self.scenario.objects[box].id
        if not relocs:
            return f"no relocation clears blocker {name}"
        found: tuple[Push, Approach] | str = f"blocker {name}: no side reachable"
        for reloc in relocs:
            if self.config.blockers.deliverable and self.solo.hopeless(box, reloc.box_end):
                found = f"blocker {name}: no spot it could be delivered from"
                continue
            appr = self._approach(state, reloc)
            if not isinstance(appr, str):
                found = (reloc, appr)
                break
            found = f"blocker {name}: {appr}"
        if isinstance(found, str):
            return found
        step, after = self._push_step(state, [found[0]], "relocation")
        return Realised((TransitStep(found[1].path), step), after)

    def _legs_free(self, state: WorldState, cand: Candidate) -> bool:
        batch = batch_of([p for leg in cand.legs for p in leg.pushes])
        ignore = np.zeros((len(batch), self.problem.n), dtype=bool)
        ignore[:, cand.box] = True
        return bool(self.checker.check(batch, state.poses, ignore).free().all())


@dataclass(frozen=True)
class PtGraphPlanner:
    """The PT-graph planners as a :class:`~planner.registry.Planner`: one :class:`Search` per scenario.

    Attributes:
        config: The planner's settings.
        scorer: Orders boxes and candidates (required by ``lazy: learned``, refused by ``lazy: bounds``).
        trace: Receives a record of every expanded node when each planning call ends.
    """

    config: PtGraphConfig
    scorer: CandidateScorer | None = None
    trace: TraceCallback | None = None

    def plan(self, scenario: Scenario, budget: Budget) -> Plan:
        """Plan ``scenario`` within ``budget``."""
        return Search.create(scenario, self.config, self.scorer, self.trace, budget).run()


ALGORITHM = Algorithm(
    "pt-graph", PtGraphConfig, PtGraphPlanner, ("scorer", "trace"),
    "cost-ordered DFS over PT-graph candidates (ReloPush-BOSS, ReloPush and the ablations)",
)  # fmt: skip
