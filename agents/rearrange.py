"""``relopush/Rearrange-v0``: the planner's decision (which box next) as a Gymnasium environment (docs/design.md 6b).

The environment is ReloPush-BOSS seen from its search: a state is a world state of the planner (where every box
is, which are delivered, where the robot is), an action names the box to rearrange next, and the planner realises
it with that box's cheapest candidate that works (prerelocation, blocking boxes cleared, every transit planned).

## Spaces

* **Action** ``Discrete(max_boxes)``: a *slot*. Slots hold the boxes still to deliver, ordered by the length of
  their direct push (ascending, ties by box index), then the delivered boxes, then empty slots; ``info["slots"]``
  names the box of each slot. :meth:`RearrangeEnv.action_masks` marks the slots whose box has a candidate that
  realises (MaskablePPO's convention); an action outside the mask ends the episode as a failure.
* **Observation** ``Dict``: ``boxes`` ``(max_boxes * F,)`` the per-box features of the planner's featuriser
  (:func:`planner.features.box_features`, the features a learned scorer sees) slot after slot, zero in empty
  slots (flat, as SB3 policies expect; :data:`planner.features.BOX_FEATURES` names the ``F`` columns of a slot);
  ``relations`` ``(max_boxes * R,)`` how each box and the others still to deliver stand in each other's way
  (:func:`planner.features.relation_features`: whose way home sweeps over whose goal, from each box's cheapest
  delivery alone in the room; :data:`planner.features.RELATION_FEATURES` names the ``R`` columns), zero for
  delivered boxes and empty slots; ``valid`` ``(max_boxes,)`` 1 for a box; ``realisable`` ``(max_boxes,)`` the
  action mask.

## Rewards and episode end

A step costs ``length_scale * (pushing length + transit_weight * transit length)`` of the realised candidate;
delivering the last box adds ``success_bonus`` and ends the episode (``info["is_success"]``); a state where boxes
are left but none can be realised (a dead end of the search) costs ``dead_end_penalty`` and ends it. Episodes
also end when a macro step cannot be planned within ``time_limit_s``.

## Execution

``execution="analytic"`` (default) applies the realised steps to the planner's world state. ``"physics"`` also
executes them in ``relopush/Push-v0`` with the expert (:class:`agents.control.expert.ExpertPolicy`, open loop per macro
step) and continues from the physical box poses; ``info["physics"]`` holds the steps and the contact losses.

## Planning: ``fresh`` or ``episode``

``planning="fresh"`` (default): each state is planned in a fresh planning context, as one planning call of its
own, and every box's candidates are realised before the agent chooses, so the mask is exact: a slot in it
realises. What the contexts of a scenario compute as pure functions of their keys (swept checks per push and
obstacle pose, clearing estimates and approachable sides per box poses, each box's solo candidates and the goals
its solo delivery crosses per box pose) is kept from state to state, and the
options of every state planned (features, per-box realisations) too: a fixed training pool revisits the same
states, which then cost nothing. All of it lives in one cache per environment bounded in estimated bytes
(``cache_mb``), least recently used first out; what it drops is planned again, with the same result, so
observations, masks and outcomes are those of ``cache_mb=0`` (nothing kept).

``planning="episode"`` (about 2.5 times the steps per second, BENCHMARKS.md "Rearrange-v0 steps"): the states
of an episode are the nodes of one planning call, as the planner's own search sees them. A box's prerelocations
found in an earlier state of the episode are kept while their pushes stay free (``prerelocation.reuse``,
docs/design.md 5.7), and only the chosen box is realised, at the step: the mask marks the boxes that have a
candidate (pushes checked, prerelocations verified), not yet their transits. Should none of the chosen box's
candidates realise, the step leaves the state as it was, with reward 0 and ``info["unrealisable"]``, and that
slot leaves the mask (the episode ends as a dead end if no slot is left). Observations and masks then depend on
the episode's earlier states, not on the state alone; they are still the same for the same seed and actions.
The swept checks go to the environment's cache as in ``fresh``; the options of a state are not kept.

## Vector environments

``gymnasium.make_vec("relopush/Rearrange-v0", n)`` gives :func:`make_vector_env`, copies in worker processes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cache, partial
from typing import Any, Literal, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from planner.cache import ByteCache, CacheTable
from planner.config import PtGraphConfig
from planner.context import PlanningContext
from planner.features import BOX_FEATURES, RELATION_FEATURES, BoxFeatures, BoxRelations, box_features, relation_features
from planner.plans import Plan, PushStep, TransitStep, path_length, path_metrics
from planner.pt_graph import Candidate
from planner.registry import Budget, BudgetExceededError, resolve_planner
from planner.search import Realised, Search
from planner.world import Problem, WorldState
from relopush_env.config import check_fields, check_range, load_config
from relopush_env.envs.push import MAX_BOXES
from relopush_env.errors import ConfigError, EnvArgumentError
from relopush_env.scenario import Scenario, load_scenarios

#: Bound of every feature in the observation space (the featuriser's values are far inside it).
FEATURE_BOUND = 1e3


@dataclass(frozen=True)
class RearrangeConfig:
    """Settings of ``relopush/Rearrange-v0`` (``configs/env/rearrange.yaml``); lengths in metres.

    Attributes:
        scenario: The instance pool: a scenario target (a family, ``family#a:b``, a file); an episode draws one
            instance with the environment's generator (``reset(options={"scenario": ...})`` sets one). ``None``:
            no pool, every reset names its instance.
        max_boxes: Slots of the action and observation.
        planner: The PT-graph planner whose candidates realise the choices (its configuration: prerelocation
            mode, transit settings).
        execution: ``analytic`` or ``physics`` (see the module docstring).
        length_scale: Reward per metre driven.
        transit_weight: Weight of a metre of transit relative to a metre of pushing.
        success_bonus: Reward for delivering the last box.
        dead_end_penalty: Cost of reaching a state where no box left can be realised.
        time_limit_s: Planning budget of one state's options (building and realising every box; ``episode``:
            building them, then realising the chosen box), seconds.
        planning: ``fresh`` (every state planned alone, every box realised: an exact mask) or ``episode`` (the
            states of an episode planned as the nodes of one search, only the chosen box realised; see the
            module docstring).
        cache_mb: Memory for what is kept between states (the swept checks, clearing estimates and approachable
            sides of every scenario met, and the options of the states planned), megabytes (2**20 bytes), least
            recently used first out. 0: nothing is kept (every state planned with fresh caches).
    """

    scenario: str | None = "gen-train-6-8#0:64"
    max_boxes: int = 16
    planner: str = "boss"
    execution: Literal["analytic", "physics"] = "analytic"
    length_scale: float = 0.02
    transit_weight: float = 0.5
    success_bonus: float = 1.0
    dead_end_penalty: float = 1.0
    time_limit_s: float = 60.0
    planning: Literal["fresh", "episode"] = "fresh"
    cache_mb: float = 64.0

    def __post_init__(self) -> None:
        check_range("rearrange", "max_boxes", self.max_boxes, 1, MAX_BOXES, integer=True)
        check_range("rearrange", "cache_mb", self.cache_mb, 0.0)
        check_fields(self, "rearrange", ("length_scale", "transit_weight", "success_bonus", "dead_end_penalty"), 0.0)
        check_range("rearrange", "time_limit_s", self.time_limit_s, 0.0, open_low=True)
        if self.execution not in ("analytic", "physics"):
            raise ConfigError(f"rearrange: execution must be analytic or physics, got {self.execution!r}")


def load_rearrange_config(name_or_path: str = "rearrange", **overrides: Any) -> RearrangeConfig:
    """Load a :class:`RearrangeConfig` from ``configs/env/<name>.yaml`` or a YAML file, with key overrides."""
    return load_config(RearrangeConfig, "env", name_or_path, **overrides)


@dataclass(frozen=True, eq=False)
class Options:
    """What the planner can do in one state.

    Attributes:
        features: The per-box features of the state.
        relations: How the boxes of the state stand in each other's way (zero where the budget ran out first).
        slots: The box of each occupied slot (the slots after them are empty).
        realised: Per box still to deliver, its cheapest candidate that realises, turned into steps (``None``:
            none does). Empty in ``planning="episode"``, which realises at the step.
        costs: Per box with a realisation (``episode``: with a candidate), the cost of that candidate (pushing
            length plus clearing estimates).
        timed_out: Whether the budget ran out before every box was tried (the untried count as unrealisable).
        pending: ``planning="episode"``: per box with candidates, the candidates in the order the step tries to
            realise them (cost order).
    """

    features: BoxFeatures
    relations: BoxRelations
    slots: tuple[int, ...]
    realised: Mapping[int, Realised | None]
    costs: Mapping[int, float]
    timed_out: bool
    pending: Mapping[int, tuple[Candidate, ...]] = field(default_factory=dict)

    def mask(self) -> np.ndarray:
        """Per slot, whether its box can be realised (``episode``: has a candidate to realise)."""
        return np.array(
            [b >= 0 and (self.realised.get(b) is not None or b in self.pending) for b in self.slots], dtype=bool
        )

    def without(self, box: int) -> Options:
        """These options with ``box`` out of the mask (none of its candidates realised)."""
        pending = {b: c for b, c in self.pending.items() if b != box}
        costs = {b: c for b, c in self.costs.items() if b != box}
        return replace(self, realised={**self.realised, box: None}, costs=costs, pending=pending)

    def planner_choice(self, charge_m: float = 0.0) -> int | None:
        """The slot the cost order takes first: the box of the cheapest candidate that realises (cost, then box).

        The plain cost-ordered search (``goal_conflict_m: 0``) tries every candidate in (cost, box) order and
        takes the first that realises; per box its first one is the one kept here, so the first of all is the
        cheapest of these. ``charge_m`` adds that many metres to a box's cost per other box whose way home
        sweeps over its goal (the ``goal_conflicts`` of :attr:`relations`), the charge ``boss`` puts on the
        candidates of dense rooms (docs/design.md 5.7). ``None``: no box realises.
        """
        conflicts = self.relations.column("goal_conflicts")
        ranked = [
            (self.costs[b] + charge_m * conflicts[b], b, slot) for slot, b in enumerate(self.slots) if b in self.costs
        ]
        return min(ranked)[2] if ranked else None


class _Problem:
    """The planning machinery of one state's options: a planning context and the search that realises candidates.

    Fresh for every state planned, as a planning call's is, but its caches are tables of the environment's
    bounded cache (``cache``) named after the scenario: every entry there is a pure function of its key (swept
    checks per push and obstacle pose, transit worlds and queries and prerelocation options per box poses), so
    the work of earlier states (most boxes did not move) is found again and the options are those a fresh context
    plans. What depends on the states seen before (a builder's prerelocations reused per box pose) stays in the
    context and goes with it. ``None``: fresh unbounded caches.
    """

    def __init__(self, scenario: Scenario, planner: PtGraphConfig, cache: CacheTable | None = None) -> None:
        self.scenario = scenario
        self.context = PlanningContext.create(scenario, planner, cache)
        self.search = Search(self.context)

    def release(self) -> None:
        """Untie the search from the context (it is the transit cache's deadline), so that they go at once.

        Otherwise the context and its transit worlds (tens of megabytes per state) wait in a reference cycle
        for a full garbage collection, which a cache of many entries makes rare: 208 MB were waiting after 50
        new states (``relopush microbench rearrange``).
        """
        self.context.transits.deadline = None


class RearrangeEnv(gym.Env[dict[str, np.ndarray], np.int64]):
    """``relopush/Rearrange-v0``; see the module docstring for spaces, rewards and execution.

    Args:
        render_mode: ``rgb_array`` (the world state drawn) or ``None``.
        **kwargs: Keys of :class:`RearrangeConfig` (override ``configs/env/rearrange.yaml``).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.config = load_rearrange_config(**kwargs)
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"Rearrange-v0: render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.pool = load_scenarios(self.config.scenario) if self.config.scenario is not None else []
        too_big = [sc.name for sc in self.pool if len(sc.objects) > self.config.max_boxes]
        if too_big:
            raise ConfigError(
                f"Rearrange-v0: {too_big[0]} has more boxes than max_boxes={self.config.max_boxes} "
                f"(make the environment with gym.make(..., max_boxes=N) or more)"
            )
        n, f, r = self.config.max_boxes, len(BOX_FEATURES), len(RELATION_FEATURES)
        self.action_space = spaces.Discrete(n)
        self.observation_space = spaces.Dict(  # type: ignore[assignment]
            {
                "boxes": spaces.Box(-FEATURE_BOUND, FEATURE_BOUND, (n * f,), np.float32),
                "relations": spaces.Box(-FEATURE_BOUND, FEATURE_BOUND, (n * r,), np.float32),
                "valid": spaces.Box(0.0, 1.0, (n,), np.float32),
                "realisable": spaces.Box(0.0, 1.0, (n,), np.float32),
            }
        )
        mb = self.config.cache_mb
        #: Everything kept between states (``None``: nothing is).
        self.cache: ByteCache | None = ByteCache(int(mb * 2**20)) if mb > 0 else None
        #: States whose options were planned (not found in the cache) since the environment was made.
        self.planned = 0
        planner = resolve_planner(self.config.planner)
        if not isinstance(planner, PtGraphConfig):
            raise ConfigError(
                f"Rearrange-v0: planner {planner.name!r} has no candidates to choose from (algorithm: "
                f"{planner.algorithm}); use a PT-graph planner such as boss"
            )
        self._planner = planner
        # The episode's one planning call (planning="episode"), and its planner: prerelocations reused between
        # the episode's states, as the search reuses them between its nodes (docs/design.md 5.7).
        self._episode: _Problem | None = None
        self._episode_planner = replace(planner, prerelocation=replace(planner.prerelocation, reuse=True))
        self._scenario: Scenario | None = None
        self._state: WorldState | None = None
        self._options: Options | None = None
        self._depth = 0
        self._physics: Any = None
        self._ended = False  # the episode terminated: step() needs a reset first
        self._closed = False

    # ----------------------------------------------------------------------------------------------- gym API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode on an instance of the pool (or ``options["scenario"]``: a target or a scenario dict).

        Raises:
            ConfigError: An unknown option, or a scenario that names no single instance or does not fit.
            gymnasium.error.ClosedEnvironmentError: After :meth:`close`.
        """
        self._check_open()
        unknown = [k for k in options or {} if k != "scenario"]
        if unknown:
            raise ConfigError(f"Rearrange-v0: reset: unknown option {unknown[0]!r} (known options: scenario)")
        super().reset(seed=seed)
        scenario = self._scenario_of(options)
        self._scenario = scenario
        self._state = Problem.from_scenario(scenario).initial_state()
        self._depth = 0
        if self.config.execution == "physics":
            self._start_physics(scenario)
        if self.config.planning == "episode":
            self._options = self._start_episode_planning(scenario, self._state)
        else:
            self._options = self._options_of(self._state)
        self._ended = False
        return self._observation(), self._info()

    def step(self, action: np.int64 | int) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Rearrange the box of slot ``action`` with its cheapest candidate that realises.

        Raises:
            EnvArgumentError: An action that is not an integer slot of the action space (a float, a string, an
                array of one element).
            gymnasium.error.ResetNeeded: Before the first reset, or after the episode terminated.
            gymnasium.error.ClosedEnvironmentError: After :meth:`close`.
        """
        self._check_open()
        if self._scenario is None or self._state is None or self._options is None:
            raise gym.error.ResetNeeded("Rearrange-v0: call reset() before step()")
        if self._ended:
            raise gym.error.ResetNeeded("Rearrange-v0: the episode has terminated; call reset() before step()")
        slot = self._slot(action)
        options = self._options
        box = options.slots[slot] if slot < len(options.slots) else -1
        realised = options.realised.get(box) if box >= 0 else None
        if realised is None and box in options.pending:
            realised = self._realise_first(options.pending[box])
            if realised is None:
                # Inside the mask but unrealisable (planning="episode"): the slot leaves the mask, the state stays.
                self._options = options.without(box)
                dead_end = not self._options.mask().any()
                self._ended = dead_end
                info = self._info(box=box, unrealisable=True, dead_end=dead_end)
                return self._observation(), -self.config.dead_end_penalty if dead_end else 0.0, dead_end, False, info
        if realised is None:
            # Outside the mask: no candidate of that slot's box realises (or the slot is empty or delivered).
            info = self._info(invalid_action=True)
            self._ended = True
            return self._observation(), -self.config.dead_end_penalty, True, False, info
        push = sum(path_length(s.path) for s in realised.steps if isinstance(s, PushStep))
        transit = sum(path_length(s.path[:, :3]) for s in realised.steps if isinstance(s, TransitStep))
        reward = -self.config.length_scale * (push + self.config.transit_weight * transit)
        state = realised.state
        physics: dict[str, Any] = {}
        if self._physics is not None:
            state, physics = self._execute(realised)
        self._state = state
        self._depth += 1
        self._options = self._options_of(state)
        success = state.done
        dead_end = not success and not self._options.mask().any()
        terminated = success or dead_end
        self._ended = terminated
        if success:
            reward += self.config.success_bonus
        elif dead_end:
            reward -= self.config.dead_end_penalty
        info = self._info(box=box, push_length_m=push, transit_length_m=transit, dead_end=dead_end)
        if physics:
            info["physics"] = physics
        return self._observation(), float(reward), terminated, False, info

    def _slot(self, action: Any) -> int:
        """The slot an action names, as ``Discrete.contains`` takes it: an integer or a 0-d integer array."""
        integral = isinstance(action, int | np.integer) and not isinstance(action, bool | np.bool_)
        if isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer):
            integral = True
        if not integral or not 0 <= int(action) < self.config.max_boxes:
            raise EnvArgumentError(
                f"Rearrange-v0: an action is an integer slot in 0..{self.config.max_boxes - 1}, got {action!r}"
            )
        return int(action)

    def _check_open(self) -> None:
        if self._closed:
            raise gym.error.ClosedEnvironmentError("Rearrange-v0: the environment is closed")

    def action_masks(self) -> np.ndarray:
        """Per slot, whether its box has a candidate that realises (MaskablePPO calls this)."""
        if self._options is None:
            raise gym.error.ResetNeeded("Rearrange-v0: call reset() before action_masks()")
        mask = np.zeros(self.config.max_boxes, dtype=bool)
        m = self._options.mask()
        mask[: len(m)] = m
        return mask

    def render(self) -> np.ndarray | None:
        """The world state (``rgb_array``): workspace, goals, boxes, robot."""
        if self.render_mode is None or self._scenario is None or self._state is None:
            return None
        from relopush_env.render import render_frame

        return render_frame(self._scenario, self._state.robot, self._state.poses)

    def physical_box_poses(self) -> np.ndarray | None:
        """The box poses ``(n, 3)`` of the physics world (``execution="physics"``), else ``None``."""
        return None if self._physics is None else np.asarray(self._physics.env.unwrapped.world.box_poses())

    def close(self) -> None:
        """Close the physics environment, if any; the environment takes no reset or step after it."""
        self._closed = True
        self._end_episode_planning()
        if self._physics is not None:
            self._physics.env.close()
            self._physics = None

    # ----------------------------------------------------------------------------------------------- planning

    def _scenario_of(self, options: dict[str, Any] | None) -> Scenario:
        given = (options or {}).get("scenario")
        if given is None:
            if not self.pool:
                raise ConfigError("Rearrange-v0: no instance pool (scenario=None): reset(options={'scenario': ...})")
            return self.pool[int(self.np_random.integers(len(self.pool)))]
        if isinstance(given, Scenario):
            found = [given]
        elif isinstance(given, Mapping):
            found = [Scenario.from_dict(given, where="reset options: scenario")]
        else:
            found = load_scenarios(str(given))
        if len(found) != 1:
            raise ConfigError(f"reset options: scenario {given!r} names {len(found)} scenarios; select one with #i")
        if len(found[0].objects) > self.config.max_boxes:
            raise ConfigError(
                f"reset options: scenario {found[0].name} has {len(found[0].objects)} boxes, more than "
                f"max_boxes={self.config.max_boxes}"
            )
        return found[0]

    @property
    def scenario(self) -> Scenario:
        """The instance of the current episode."""
        if self._scenario is None:
            raise gym.error.ResetNeeded("Rearrange-v0: call reset() first")
        return self._scenario

    @property
    def options(self) -> Options:
        """What the planner can do in the current state (its slots, realisations and mask)."""
        if self._options is None:
            raise gym.error.ResetNeeded("Rearrange-v0: call reset() first")
        return self._options

    def _options_of(self, state: WorldState) -> Options:
        assert self._scenario is not None
        if self._episode is not None:
            self.planned += 1
            # The episode never comes back to a state (each step delivers a box): the transit worlds and
            # queries of the earlier ones (keyed by every box pose) would only hold memory.
            self._episode.context.transits.forget()
            return _plan_options(self._episode, state, self._depth, self.config.time_limit_s, realise=False)
        if self.cache is None:
            return self._plan(state, None)
        digest = self._scenario.digest()
        options = self.cache.table("options", digest)
        key = state.key() + state.robot.tobytes()
        found: Options | None = options.get(key)
        if found is None:
            found = self._plan(state, self.cache.table("planning", digest))
            options[key] = found
        return found

    def _plan(self, state: WorldState, cache: CacheTable | None) -> Options:
        """Plan the options of ``state`` in a fresh context whose lasting caches are ``cache``."""
        assert self._scenario is not None
        self.planned += 1
        problem = _Problem(self._scenario, self._planner, cache)
        try:
            return _plan_options(problem, state, self._depth, self.config.time_limit_s)
        finally:
            problem.release()
            del problem
            _release_freed_memory()

    def _realise_first(self, candidates: tuple[Candidate, ...]) -> Realised | None:
        """The first of the chosen box's candidates that realises in the current state (``planning="episode"``)."""
        assert self._episode is not None
        assert self._state is not None
        search = self._episode.search
        search.budget = Budget(self.config.time_limit_s)
        try:
            for cand in candidates:
                outcome = search.realise(self._state, cand)
                if not isinstance(outcome, str):
                    return outcome
        except BudgetExceededError:
            return None
        return None

    def _start_episode_planning(self, scenario: Scenario, state: WorldState) -> Options:
        """The episode's planning call, and the options of its start (``planning="episode"``).

        The start of an episode is planned as a fresh planning call's root: its options, and the prerelocations
        searched there (which the later states reuse), depend on the scenario alone, so they are kept in the
        environment's cache and an episode that starts there again adopts them: the same episode as planning
        them again.
        """
        self._end_episode_planning()
        digest = scenario.digest()
        table = None if self.cache is None else self.cache.table("planning", digest)
        self._episode = _Problem(scenario, self._episode_planner, table)
        starts = None if self.cache is None else self.cache.table("episode-start", digest)
        known: tuple[Options, Mapping[Any, Any]] | None = None if starts is None else starts.get(b"")
        builder = self._episode.context.builder
        if known is not None:
            builder.adopt_prerelocations(known[1])
            return known[0]
        options = self._options_of(state)
        if starts is not None:
            starts[b""] = (options, builder.found_prerelocations())
        return options

    def _end_episode_planning(self) -> None:
        """Let the episode's planning call go (see :meth:`_Problem.release`)."""
        if self._episode is not None:
            self._episode.release()
            self._episode = None
            _release_freed_memory()

    def _observation(self) -> dict[str, np.ndarray]:
        assert self._options is not None
        n = self.config.max_boxes
        boxes = np.zeros((n, len(BOX_FEATURES)), dtype=np.float32)
        relations = np.zeros((n, len(RELATION_FEATURES)), dtype=np.float32)
        valid = np.zeros(n, dtype=np.float32)
        values, related = self._options.features.values, self._options.relations.values
        for slot, box in enumerate(self._options.slots):
            if box >= 0:
                boxes[slot] = np.clip(values[box], -FEATURE_BOUND, FEATURE_BOUND)
                relations[slot] = np.clip(related[box], -FEATURE_BOUND, FEATURE_BOUND)
                valid[slot] = 1.0
        realisable = self.action_masks().astype(np.float32)
        return {
            "boxes": boxes.reshape(-1),
            "relations": relations.reshape(-1),
            "valid": valid,
            "realisable": realisable,
        }

    def _info(self, **extra: Any) -> dict[str, Any]:
        assert self._scenario is not None
        assert self._state is not None
        assert self._options is not None
        ids = self._scenario.ids
        info: dict[str, Any] = {
            "scenario": self._scenario.name,
            "slots": [ids[b] if b >= 0 else None for b in self._options.slots],
            "boxes_left": len(self._state.undelivered),
            "is_success": self._state.done,
            "timed_out": self._options.timed_out,
        }
        if "box" in extra:
            extra["box"] = ids[extra["box"]]
        info.update(extra)
        return info

    # ----------------------------------------------------------------------------------------------- physics

    def _start_physics(self, scenario: Scenario) -> None:
        from agents.control.expert import ExpertPolicy, load_expert_config, make_expert_env

        if self._physics is None:
            env = make_expert_env(max_boxes=max(16, len(scenario.objects)))
            config = replace(load_expert_config(), replan=False)
            self._physics = _Physics(env, ExpertPolicy(env, config))
        seed = int(self.np_random.integers(2**31))
        self._physics.obs, _ = self._physics.env.reset(seed=seed, options={"scenario": scenario.to_dict()})

    def _execute(self, realised: Realised) -> tuple[WorldState, dict[str, Any]]:
        """Drive the realised steps in physics; the next state starts from the physical poses."""
        assert self._physics is not None
        assert self._scenario is not None
        assert self._state is not None
        run = self._physics
        steps = realised.steps
        metrics = path_metrics(steps, 0, 0)
        plan = Plan(self._scenario.name, self._planner.name, True, None, 0.0, metrics, steps)
        run.policy.reset(plan)
        n = 0
        ended = False
        while not run.policy.finished and not ended:
            action = run.policy.act(run.obs)
            run.obs, _, terminated, truncated, _ = run.env.step(action)
            n += 1
            ended = terminated or truncated
        report = run.policy.finish()
        world = run.env.unwrapped.world
        poses = world.box_poses()
        poses.flags.writeable = False
        robot = world.robot_pose
        robot.flags.writeable = False
        state = WorldState(poses, realised.state.delivered, robot)
        return state, {"env_steps": n, "end": report.end, "contact_losses": report.contact_losses}


@dataclass
class _Physics:
    env: Any
    policy: Any
    obs: Any = None


def _plan_options(
    problem: _Problem, state: WorldState, depth: int, time_limit_s: float, realise: bool = True
) -> Options:
    """Build every box's candidates in ``state`` and realise each box's cheapest one that works.

    ``realise=False`` (``planning="episode"``): keep each box's candidates for the step to realise instead.
    """
    ctx = problem.context
    search = problem.search
    search.budget = Budget(time_limit_s)
    node = ctx.builder.node(state)
    features = box_features(node, depth)
    realised: dict[int, Realised | None] = {}
    costs: dict[int, float] = {}
    pending: dict[int, tuple[Candidate, ...]] = {}
    relations = BoxRelations(np.zeros((ctx.problem.n, len(RELATION_FEATURES))))
    timed_out = False
    try:
        node.build_all()
        if not node.graph().candidates:
            node.thorough()
        relations = relation_features(search.solo, state)
        for box in node.boxes:
            if not realise:
                cands = tuple(node.candidates(box))
                if cands:
                    pending[box] = cands
                    costs[box] = cands[0].cost
                continue
            realised[box] = None
            for cand in node.candidates(box):
                outcome = search.realise(state, cand)
                if not isinstance(outcome, str):
                    realised[box] = outcome
                    costs[box] = cand.cost
                    break
    except BudgetExceededError:
        timed_out = True
    direct = features.column("direct_length")
    left = sorted(state.undelivered, key=lambda b: (direct[b], b))
    done = [b for b in range(ctx.problem.n) if state.delivered[b]]
    return Options(features, relations, tuple(left + done), realised, costs, timed_out, pending)


@cache
def _malloc_trim() -> Callable[[int], int] | None:
    """The C library's ``malloc_trim`` (glibc), or ``None`` (another C library, another system)."""
    try:
        return cast("Callable[[int], int]", ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim)
    except (OSError, AttributeError):
        return None


def _release_freed_memory() -> None:
    """Hand the heap memory freed with a state's planning context back to the system (glibc; elsewhere nothing).

    glibc keeps freed heap memory resident for later allocations: over 50 new states the resident size grew by
    53 MB untrimmed and by 31 MB trimmed, with 45 MB of cache entries (the estimate errs high).
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


def make_vector_env(num_envs: int = 1, **kwargs: Any) -> gym.vector.AsyncVectorEnv:
    """``relopush/Rearrange-v0``'s ``vector_entry_point``: ``num_envs`` copies, each in a worker process.

    A step into a new state is a planner call (0.06-1.7 s on ``gen-eval-6-8`` on the 2-core development machine,
    against 0.1 ms for a cached state), so the copies plan in parallel and a pipe round trip with pickled infos is
    small beside it. :class:`relopush_env.envs.vector.PushVectorEnv` cannot carry it: its shared buffers hold the
    push environments' spaces and infos (a ``(2,)`` action, goal vectors), not slots, features and masks.

    Args:
        num_envs: Number of copies.
        **kwargs: Keyword arguments of ``gymnasium.make`` for every copy (``max_episode_steps`` and the keys of
            :class:`RearrangeConfig`).
    """
    make = partial(gym.make, "relopush/Rearrange-v0", **kwargs)
    return gym.vector.AsyncVectorEnv([make] * num_envs)
