"""Witnesses: goals made by executing random valid pushes with the planner's motion model (docs/design.md 3.7).

:func:`generate_witnessed` draws an instance of a witnessed family: box starts and a robot start as a generated
family draws them (``FamilyConfig.draw``), then a random sequence of pushes executed from the start state with the
motion model the planner itself uses: Dubins pushes (straight slides among them) at ``r_push`` from a contact pose
of a side the robot can approach (:meth:`planner.world.WorldState.approachable`), swept-checked with the
planner's clearances (:class:`planner.pushing.PushChecker`), each preceded by a transit to its pre-push pose that
the planner's transit search finds (:class:`planner.transit_cache.TransitCache`). Each box's goal is where the
sequence leaves it, so the sequence is a plan that solves the instance: the *witness*.

:func:`witness_plan` rebuilds the full plan from the compact witness of a shipped instance
(:class:`relopush_env.witnessed.WitnessPush`): the pushes follow from their rows, the transits are planned again by
the same deterministic transit search. Both go through one executor, so a rebuilt plan is the generated one.

In a witness every box's last push is its ``delivery`` and its earlier pushes are ``prerelocation`` steps; after
its delivery a box never moves again, as after a delivery in the planner's search.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from planner.motion.collision import CollisionConfig, Obstacles, push_attachments, sweep_paths
from planner.motion.dubins import IntArray
from planner.motion.push_pose import box_from_robot
from planner.motion.transit import TransitConfig
from planner.plans import Plan, PushRole, PushStep, Step, TransitStep, path_metrics
from planner.pt_graph import GraphConfig
from planner.pushing import Push, PushBatch, PushChecker, batch_of, make_pushes
from planner.transit_cache import Approach, TransitCache
from planner.validate import validate_plan
from planner.world import Problem, WorldState
from relopush_env.errors import ScenarioError
from relopush_env.families import FamilyConfig
from relopush_env.geometry import HALF_PI, BoolArray, FloatArray, Pose, rect_corners, rects_overlap, wrap_angle
from relopush_env.scenario import Box, Goal, RobotStart, Scenario
from relopush_env.witnessed import DRAWN_DECIMALS, GOAL_DECIMALS, WitnessConfig, WitnessedInstance, WitnessPush

#: The planner name of witness plans.
WITNESS = "witness"
#: Draws of one instance before its generation gives up.
MAX_DRAWS = 40
#: Expansion budget factor of a second transit search when a rebuilt approach fails with the default budget.
REBUILD_BUDGET_FACTOR = 8
#: Spacing of the systematic straight slides drawn for a box whose earlier attempt failed, metres.
SLIDE_STEP = 0.05
#: Wall-clock safety net of one transit search, seconds. The planner's 30 s would bind on a machine busy enough to
#: give a search a few percent of a core, and a search it ends would change the instance drawn; far above what the
#: expansion budget takes, it leaves that budget alone to decide, so generation is deterministic (DESIGN 5.3).
TRANSIT_TIME_LIMIT_S = 3600.0
#: The shipped families were generated with the transit search from the start alone (before DESIGN 5.3's search
#: from both ends): whether a drawn push's transit is found decides the instance, so the generator keeps that
#: search, its whole budget (the rebuild's larger one included) to the search from the start, and the shipped
#: instances stay what it makes.
WITNESS_TRANSIT = TransitConfig(
    time_limit_s=TRANSIT_TIME_LIMIT_S, forward_expansions=TransitConfig().max_expansions * REBUILD_BUDGET_FACTOR
)


@dataclass(frozen=True, eq=False)
class GeneratedWitness:
    """A generated instance and its full witness plan.

    Attributes:
        instance: The instance with its compact witness.
        plan: The witness as a plan (validated).
    """

    instance: WitnessedInstance
    plan: Plan


@dataclass(frozen=True, eq=False)
class WitnessReplay:
    """A witness rebuilt from its compact form.

    Attributes:
        plan: The plan.
        enabled: Per push, whether it passes where another box stood before it moved (recomputed).
    """

    plan: Plan
    enabled: tuple[bool, ...]


def _at_starts(scenario: Scenario) -> Scenario:
    """The scenario with every goal at its box's start: the witness's goals are what the pushes make.

    Generation and rebuilding both plan in this problem, so that they ask the transit search the same questions.
    """
    return replace(scenario, goals=tuple(Goal(b.id, b.pose) for b in scenario.objects))


class _Executor:
    """Pushes executed one after the other from a scenario's start: the world, the plan steps, the box poses so far."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.problem = Problem.from_scenario(_at_starts(scenario))
        self.collision = CollisionConfig()
        self.transit = WITNESS_TRANSIT
        self.checker = PushChecker(self.problem, self.collision)
        self.transits = TransitCache(self.problem, self.transit)
        self.graph = GraphConfig()
        n = self.problem.n
        self.state = WorldState(self.problem.scenario.box_poses(), (False,) * n, np.asarray(scenario.robot.pose))
        self.history: list[list[FloatArray]] = [[self.state.poses[i].copy()] for i in range(n)]
        self.steps: list[Step] = []
        self.pushed: list[int] = []
        self.pushes: list[WitnessPush] = []

    def approachable(self, box: int, state: WorldState | None = None) -> BoolArray:
        """The sides of ``box`` the planner would start a push from (0.4 m of room behind the pre-push pose)."""
        s = self.state if state is None else state
        return s.approachable(self.problem, box, self.graph.approach_room, self.collision.robot_clearance)

    def former(self, box: int) -> FloatArray:
        """Poses ``(m, 3)`` other boxes had before their latest move (the places they have left)."""
        rows = [p for j, h in enumerate(self.history) if j != box for p in h[:-1]]
        return np.array(rows).reshape(-1, 3)

    def enabled(self, push: Push) -> bool:
        """Whether the push's swept robot and box pass where another box stood before it moved."""
        box = push.box
        owners = [j for j, h in enumerate(self.history) if j != box for _ in h[:-1]]
        if not owners:
            return False
        former = Obstacles.from_poses(self.former(box), self.problem.sizes[owners])
        batch = batch_of([push])
        attached = push_attachments(self.problem.spec, self.problem.sizes[[box]], batch.side, self.collision)
        hits = sweep_paths(batch.paths, attached, former, self.problem.bounds, self.collision).hits
        return bool(hits.any())

    def approach(self, push: Push, fallback: bool = False) -> Approach | str:
        """The robot's transit from where it stands to the push's contact pose (the planner's transit search).

        With ``fallback``, a failure is asked again with :data:`REBUILD_BUDGET_FACTOR` times the expansion budget.
        """
        found = self.transits.approach(self.state, self.state.robot, push)
        if isinstance(found, str) and fallback:
            wide = replace(self.transit, max_expansions=self.transit.max_expansions * REBUILD_BUDGET_FACTOR)
            found = TransitCache(self.problem, wide).approach(self.state, self.state.robot, push)
        return found

    def apply(self, push: Push, approach: Approach, target: FloatArray, heading: float) -> None:
        """Append the approach and the push to the plan and move the box."""
        box = push.box
        path = push.robot_path(self.collision.sample_step)
        end = box_from_robot(path[-1], push.side, push.offset)
        start = self.state.poses[box]
        enabled = self.enabled(push)
        self.steps.append(TransitStep(approach.path))
        # The role is known once the sequence is complete (:meth:`plan`); a placeholder until then.
        self.steps.append(PushStep(self.scenario.objects[box].id, "delivery", path, Pose(*start), Pose(*end)))
        self.pushed.append(box)
        self.pushes.append(WitnessPush(box, push.side, float(target[0]), float(target[1]), heading, enabled))
        self.state = self.state.moved(box, end, path[-1])
        self.history[box].append(self.state.poses[box].copy())

    def plan(self, scenario: Scenario, seconds: float) -> Plan:
        """The executed pushes as a plan of ``scenario``: each box's last push delivers it, earlier ones prerelocate."""
        last = {box: k for k, box in enumerate(self.pushed)}
        steps: list[Step] = []
        k = 0
        for step in self.steps:
            if isinstance(step, PushStep):
                role: PushRole = "delivery" if last[self.pushed[k]] == k else "prerelocation"
                step = replace(step, role=role)
                k += 1
            steps.append(step)
        return Plan(scenario.name, WITNESS, True, None, seconds, path_metrics(steps), tuple(steps))


class _Sequence:
    """One draw of a push sequence (see :class:`relopush_env.witnessed.WitnessConfig` for the rules)."""

    def __init__(self, start: Scenario, settings: WitnessConfig, rng: np.random.Generator) -> None:
        self.ex = _Executor(start)
        self.settings = settings
        self.rng = rng
        n = self.ex.problem.n
        moves = np.ones(n, dtype=np.int64)
        moves[rng.choice(n, round(settings.twice * n), replace=False)] = 2
        self.queue: deque[int] = deque(int(b) for b in rng.permutation(np.repeat(np.arange(n), moves)))
        self.failures = [0] * n

    def run(self) -> bool:
        """Execute the moves; whether every box moved and the sequence has the required properties."""
        s = self.settings
        while self.queue:
            box = self.queue.popleft()
            blockers = self._move(box)
            if blockers is None:
                continue
            self.failures[box] += 1
            if self.failures[box] > s.deferrals:
                if len(self.ex.history[box]) > 1:
                    continue  # the box has moved: it keeps the moves it made
                return False
            helper = self._helper(box, blockers) if self.failures[box] >= 2 else None
            if helper is None:
                self.queue.append(box)
            else:
                self.queue.extendleft((box, helper))
        moves = [len(h) - 1 for h in self.ex.history]
        twice = s.twice == 0.0 or max(moves) > 1
        return twice and sum(p.enabled for p in self.ex.pushes) >= s.min_enabled

    def _moves_of(self, box: int) -> int:
        return len(self.ex.history[box]) - 1 + sum(1 for b in self.queue if b == box)

    def _helper(self, box: int, blockers: FloatArray) -> int | None:
        """The box most often alone in the way of ``box``'s pushes that may still take an extra move."""
        for j in np.argsort(-blockers, kind="stable").tolist():
            if blockers[j] <= 0:
                return None
            if j != box and self._moves_of(j) < self.settings.max_moves:
                return int(j)
        return None

    def _candidates(self, box: int, sides: IntArray) -> tuple[PushBatch, FloatArray, FloatArray]:
        """Drawn pushes of ``box`` (batch, rounded targets ``(K, 2)``, rounded end headings ``(K,)``)."""
        s, rng, ex = self.settings, self.rng, self.ex
        pose = ex.state.poses[box]
        K = s.candidates
        side = rng.choice(sides, K)
        psi = pose[2] + side * HALF_PI
        dist = rng.uniform(s.push_length[0], s.push_length[1], K)
        straight = rng.random(K) < s.straight
        bearing = np.where(straight, psi, psi + rng.uniform(-s.bearing_spread, s.bearing_spread, K))
        target = pose[:2] + dist[:, None] * np.column_stack([np.cos(bearing), np.sin(bearing)])
        vacated = ex.former(box)
        aim = ~straight & (rng.random(K) < s.vacated) & (len(vacated) > 0)
        pick = rng.integers(max(1, len(vacated)), size=K)
        jitter = rng.normal(0.0, s.vacated_jitter, (K, 2))
        if aim.any():
            target[aim] = vacated[pick[aim], :2] + jitter[aim]
        line = np.arctan2(target[:, 1] - pose[1], target[:, 0] - pose[0])
        heading = np.where(straight, psi, line + rng.uniform(-s.heading_spread, s.heading_spread, K))
        if self.failures[box]:
            # A box that failed before also gets every straight slide of its sides, short ones included.
            lengths = np.arange(s.push_length[0], s.push_length[1] + 1e-9, SLIDE_STEP)
            more = np.repeat(sides, len(lengths))
            along = pose[2] + more * HALF_PI
            reach = np.tile(lengths, len(sides))[:, None] * np.column_stack([np.cos(along), np.sin(along)])
            side = np.concatenate([side, more])
            target = np.concatenate([target, pose[:2] + reach])
            heading = np.concatenate([heading, along])
        target = np.round(target, DRAWN_DECIMALS)
        heading = np.round(wrap_angle(heading), DRAWN_DECIMALS)
        n = len(side)
        batch = make_pushes(ex.problem, np.full(n, box), side, np.repeat(pose[None], n, 0), target, heading)
        return batch, target, heading

    def _kept(self, box: int, batch: PushBatch) -> BoolArray:
        """Pushes of an acceptable length that end away from the box's start and from every other box."""
        s, ex = self.settings, self.ex
        start = ex.history[box][0]
        far = np.hypot(batch.box_end[:, 0] - start[0], batch.box_end[:, 1] - start[1]) >= s.min_displacement
        others = np.array([j for j in range(ex.problem.n) if j != box], dtype=np.int64)
        sizes = ex.problem.sizes
        ends = rect_corners(batch.box_end, sizes[box, 0], sizes[box, 1])
        near = np.zeros(len(batch), dtype=bool)
        if len(others):
            around = rect_corners(ex.state.poses[others], sizes[others, 0], sizes[others, 1])
            near = np.asarray(rects_overlap(ends[:, None], around[None], s.goal_gap).any(axis=1))
        length_ok = (batch.lengths >= s.push_length[0] - 1e-9) & (batch.lengths <= s.max_push_length)
        return np.asarray(far & ~near & length_ok)

    def _shuts_out(self, push: Push, pending: list[int], open_before: dict[int, bool]) -> bool:
        """Whether a box's last push leaves a box still to move with no side the robot can approach."""
        ex = self.ex
        after = ex.state.moved(push.box, push.box_end, push.robot_end)
        return any(open_before[j] and not ex.approachable(j, after).any() for j in pending)

    def _move(self, box: int) -> FloatArray | None:
        """Try one move of ``box``: ``None`` if it moved, else per box how often it alone was in the way."""
        ex, s = self.ex, self.settings
        n = ex.problem.n
        blockers = np.zeros(n)
        sides = np.flatnonzero(ex.approachable(box))
        if not len(sides):
            return blockers
        batch, target, heading = self._candidates(box, sides)
        kept = self._kept(box, batch)
        ignore = np.zeros((len(batch), n), dtype=bool)
        ignore[:, box] = True
        swept = ex.checker.check(batch, ex.state.poses, ignore)
        alone = kept & ~swept.wall & (swept.hits.sum(axis=1) == 1)
        blockers += swept.hits[alone].sum(axis=0)
        last = box not in self.queue
        pending = sorted({b for b in self.queue if b != box}) if last else []
        open_before = {j: bool(ex.approachable(j).any()) for j in pending}
        tried = 0
        for r in np.flatnonzero(kept & swept.free()).tolist():
            if tried >= s.transits:
                break
            push = batch.push(r)
            if last and self._shuts_out(push, pending, open_before):
                continue
            tried += 1
            approach = ex.approach(push)
            if isinstance(approach, str):
                continue
            ex.apply(push, approach, target[r], float(heading[r]))
            return None
        return blockers


def _start(family: FamilyConfig, rng: np.random.Generator, index: int) -> Scenario:
    """A drawn start (boxes and robot) rounded to :data:`DRAWN_DECIMALS`, goals at the starts."""
    drawn = family.draw(rng, index)

    def rounded(p: Pose) -> Pose:
        return Pose(*(round(v, DRAWN_DECIMALS) for v in p))

    objects = tuple(Box(b.id, rounded(b.pose), b.size) for b in drawn.objects)
    robot = RobotStart(rounded(drawn.robot.pose), drawn.robot.spec)
    return _at_starts(replace(drawn, objects=objects, robot=robot)).require_valid()


def _with_goals(start: Scenario, poses: FloatArray) -> Scenario:
    """The instance: goals where the witness left the boxes."""
    goals = tuple(
        Goal(b.id, Pose(*(round(float(v), GOAL_DECIMALS) for v in p)))
        for b, p in zip(start.objects, poses, strict=True)
    )
    return replace(start, goals=goals).require_valid()


def generate_witnessed(family: FamilyConfig, index: int) -> GeneratedWitness:
    """Instance ``index`` of a witnessed family, with its witness (deterministic in the family's seed and index).

    Draw ``d`` uses ``numpy.random.default_rng([seed, index, d])`` for the start and then for the pushes; the
    first draw whose sequence completes (every box moved, some twice, at least ``min_enabled`` pushes made
    possible by earlier moves) is the instance. Its witness plan is checked by the validator.

    Raises:
        ScenarioError: The family is not witnessed, the index is outside it, or no draw completes within
            :data:`MAX_DRAWS`.
    """
    settings = family.witness
    if settings is None:
        raise ScenarioError(f"{family.name}: not a witnessed family (it has no witness settings)")
    if not 0 <= index < family.size:
        raise ScenarioError(f"{family.name}: no instance #{index} ({family.name} has {family.size}, numbered from 0)")
    t0 = time.perf_counter()
    for draw in range(MAX_DRAWS):
        rng = np.random.default_rng([family.seed, index, draw])
        try:
            start = _start(family, rng, index)
        except ScenarioError:
            continue
        sequence = _Sequence(start, settings, rng)
        if not sequence.run():
            continue
        ex = sequence.ex
        scenario = _with_goals(start, ex.state.poses)
        seconds = time.perf_counter() - t0
        plan = ex.plan(scenario, seconds)
        report = validate_plan(scenario, plan)
        if not report.ok:
            # The executor uses only checked motions: a rejected witness is a bug, never a draw to skip.
            raise RuntimeError(f"{scenario.name}: the witness does not validate: {report.details(5)}")
        return GeneratedWitness(WitnessedInstance(scenario, tuple(ex.pushes), draw, seconds), plan)
    raise ScenarioError(f"{family.name}#{index}: no complete push sequence in {MAX_DRAWS} draws")


def witness_push_length(instance: WitnessedInstance) -> float:
    """Pushing length of an instance's witness plan, metres: its pushes replayed without their transits.

    The same number as the rebuilt plan's ``push_length_m`` (:func:`witness_plan`), in a fraction of its time:
    a push's path depends only on where its box stands, not on how the robot got there.
    """
    problem = Problem.from_scenario(_at_starts(instance.scenario))
    poses = problem.scenario.box_poses().copy()
    step = CollisionConfig().sample_step
    total = 0.0
    for wp in instance.pushes:
        push = make_pushes(problem, [wp.box], [wp.side], poses[wp.box][None], np.array([[wp.x, wp.y]]),
                           [wp.heading]).push(0)  # fmt: skip
        total += push.length
        poses[wp.box] = box_from_robot(push.robot_path(step)[-1], push.side, push.offset)
    return total


def witness_plan(instance: WitnessedInstance) -> WitnessReplay:
    """Rebuild the witness plan of an instance from its compact pushes (transits planned again).

    Raises:
        ScenarioError: A push's approach cannot be planned again (with the default budget and then
            :data:`REBUILD_BUDGET_FACTOR` times it), naming the instance and the push.
    """
    t0 = time.perf_counter()
    scenario = instance.scenario
    ex = _Executor(scenario)
    flags = []
    for k, wp in enumerate(instance.pushes):
        pose = ex.state.poses[wp.box]
        target = np.array([wp.x, wp.y])
        push = make_pushes(ex.problem, [wp.box], [wp.side], pose[None], target[None], [wp.heading]).push(0)
        approach = ex.approach(push, fallback=True)
        if isinstance(approach, str):
            box = scenario.objects[wp.box].id
            raise ScenarioError(f"{scenario.name}: witness push {k} ({box}): {approach}")
        flags.append(ex.enabled(push))
        ex.apply(push, approach, target, wp.heading)
    return WitnessReplay(ex.plan(scenario, time.perf_counter() - t0), tuple(flags))
