"""Planners and policies side by side on the same instances (``relopush evaluate``; docs/design.md 6b).

An *agent* is named by a string:

* a planner name or YAML file (``boss``, ``boss-learned``, ``relopush-b``, ...): the planner plans the instance;
* ``maskable-ppo:PATH``: a task-level policy trained by ``relopush train-rearrange``, choosing the next box in
  ``relopush/Rearrange-v0`` (the planner realises each choice), its most likely action;
* ``maskable-ppo-sample:PATH``: the same policy sampling its action from its masked distribution;
* a shipped checkpoint's name (:func:`agents.learning.checkpoints.shipped_names` of the task level): the most likely
  action of the MaskablePPO policy shipped in the package under that name (``PATH`` above may be a name too);
* ``planner-choice``: the cost order's first choice at every state of ``Rearrange-v0``, the box of the cheapest
  candidate that realises (no backtracking; ``boss``'s goal-conflict charge is not part of it);
* ``conflict-choice``: the same with ``boss``'s goal-conflict charge in every room (2 m per other box whose way
  home sweeps over the box's goal, :func:`agents.learning.task_policy.conflict_charge_m`); ``conflict-choice:M``
  charges ``M`` metres per conflict instead;
* ``random``: a uniform choice among the realisable boxes of ``Rearrange-v0``.

An agent is *stochastic* when its kind draws random numbers (``random``, ``maskable-ppo-sample``): it runs once per
seed of the evaluation, its draws seeded by the seed and the room's name, so that each (room, seed) is reproducible
whatever else runs. The others are deterministic (a planner's search, the planner's choice, a policy's most likely
action) and run once, with no seed.

Each (instance, agent, seed) is one task of the batch runner and one row of ``evaluation.csv`` (success, reason,
decision time, pushing/transit/total length, decisions; with ``physics`` also the executed success and final box
errors, the plan or the macro steps driven by the expert in ``relopush/Push-v0``). Rows carry the digests of
the scenario and of the agent's files, so a rerun resumes only identical work.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from agents.learning.checkpoints import shipped_names
from agents.learning.policies import load_policy, model_digest, model_file
from agents.learning.scorer import scorer_for
from planner.config import PtGraphConfig
from planner.registry import plan, resolve_planner
from planner.validate import validate_plan
from relopush_env.config import config_digest
from relopush_env.errors import ConfigError
from relopush_env.scenario import Scenario

#: Columns of evaluation.csv.
EVALUATION_COLUMNS = (
    "instance",
    "agent",
    "seed",
    "success",
    "reason",
    "decision_time_s",
    "push_length_m",
    "transit_length_m",
    "total_length_m",
    "n_decisions",
    "valid",
    "executed",
    "executed_success",
    "n_at_goal",
    "n_boxes",
    "mean_error_xy_m",
    "max_error_xy_m",
    "wall_time_s",
    "scenario_digest",
    "agent_digest",
)

#: Agent kinds that choose boxes in relopush/Rearrange-v0 without a trained model.
TASK_AGENTS = ("planner-choice", "conflict-choice", "random")
#: The task agents that are the planner's own greedy choice (their decisions take the whole planning).
GREEDY_KINDS = ("planner-choice", "conflict-choice")
#: Agent kinds of a trained MaskablePPO model (``KIND:PATH``).
MODEL_KINDS = ("maskable-ppo", "maskable-ppo-sample")
#: Agent kinds that draw random numbers: they run once per seed.
STOCHASTIC_KINDS = ("random", "maskable-ppo-sample")


def charge_m(name: str, text: str) -> float:
    """The metres per goal conflict of a ``conflict-choice:M`` agent.

    Raises:
        ConfigError: ``M`` is not a finite number of at least 0, named.
    """
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"agent {name!r}: conflict-choice:M takes a charge M in metres per goal conflict, at "
                          f"least 0, got {text!r}")  # fmt: skip
    return value


@dataclass(frozen=True)
class Agent:
    """A parsed agent name.

    Attributes:
        name: As given (the ``agent`` column).
        kind: ``planner``, ``maskable-ppo``, ``maskable-ppo-sample``, ``planner-choice``, ``conflict-choice`` or
            ``random``.
        path: The model of a MaskablePPO agent; the planner name or file of a ``planner`` agent; the charge ``M``
            of ``conflict-choice:M`` (empty: the planner's charge).
    """

    name: str
    kind: str
    path: str

    @classmethod
    def parse(cls, name: str) -> Agent:
        """Parse a planner, ``KIND:PATH``, a checkpoint's name, one of :data:`TASK_AGENTS` or ``conflict-choice:M``.

        Raises:
            ConfigError: An unknown planner, named, a low-level checkpoint or a bad charge ``M``.
            ModelError: A missing model, named.
        """
        kind, _, path = name.partition(":")
        if kind in MODEL_KINDS and path:
            model_file("maskable-ppo", path)
            return cls(name, kind, path)
        if name in TASK_AGENTS:
            return cls(name, name, "")
        if kind == "conflict-choice" and path:
            charge_m(name, path)
            return cls(name, kind, path)
        if name in shipped_names("task"):
            return cls(name, "maskable-ppo", name)
        if name in shipped_names():
            raise ConfigError(f"agent {name!r}: a low-level checkpoint (relopush/PushOne-v0): evaluate it with "
                              "--env relopush/PushOne-v0 or --split push-one")  # fmt: skip
        resolve_planner(name)
        return cls(name, "planner", name)

    def digest(self) -> str:
        """A short hash of what defines the agent (its planner configuration, or its model file)."""
        if self.kind == "planner":
            return config_digest(resolve_planner(self.path))
        if self.kind in MODEL_KINDS:
            return model_digest("maskable-ppo", self.path)
        return self.kind if self.charge_m is None else f"{self.kind}:{self.charge_m!r}"

    @property
    def charge_m(self) -> float | None:
        """The metres per goal conflict of ``conflict-choice:M`` (``None``: any other agent, or no ``M``)."""
        return charge_m(self.name, self.path) if self.kind == "conflict-choice" and self.path else None

    @property
    def stochastic(self) -> bool:
        """Whether the agent draws random numbers (it runs once per seed; module docstring)."""
        return self.kind in STOCHASTIC_KINDS


@dataclass(frozen=True)
class EvalJob:
    """One (instance, agent, seed) evaluation.

    Attributes:
        scenario: The instance.
        agent: The agent.
        physics: Also execute in physics.
        scorer: The learned scorer of ``lazy: learned`` planners (``None``: the shipped one).
        seed: The seed of a stochastic agent (``None`` for a deterministic one).
        inputs: The digest of what else makes the row (:func:`agent_inputs`): the agent's scorer, the settings of the
            task environment, the expert's with ``physics``.
    """

    scenario: Scenario
    agent: Agent
    physics: bool
    scorer: str | None = None
    seed: int | None = None
    inputs: str = ""

    @property
    def key(self) -> tuple[str, str, str]:
        """The (instance, agent, seed) key of the row (the seed empty for a deterministic agent)."""
        return self.scenario.name, self.agent.name, "" if self.seed is None else str(self.seed)

    def draws(self) -> list[int]:
        """The entropy of a stochastic agent's draws on this room: its seed and a hash of the room's name."""
        return [self.seed or 0, int(hashlib.sha256(self.scenario.name.encode()).hexdigest()[:8], 16)]

    def digests(self) -> tuple[str, str]:
        """The scenario's and the agent's digests (with what else makes the row, :attr:`inputs`)."""
        return self.scenario.digest(), self.agent.digest() + self.inputs


def agent_inputs(agent: Agent, physics: bool, scorer_digest: str) -> str:
    """What makes an agent's rows besides the agent itself, as a suffix of its digest (empty when nothing).

    A learned planner's scorer (its files' digest, :func:`agents.learning.scorer.checked_scorer`); for a task-level
    agent the settings of its ``Rearrange-v0`` (``configs/env/rearrange.yaml``) and of their planner; with
    ``physics`` the expert's settings.
    """
    from agents.control.expert import load_expert_config
    from agents.rearrange import load_rearrange_config

    parts = []
    if agent.kind == "planner":
        config = resolve_planner(agent.path)
        if isinstance(config, PtGraphConfig) and config.needs_scorer:
            parts.append(scorer_digest)
    else:
        env = load_rearrange_config()
        parts.append(config_digest(env) + config_digest(resolve_planner(env.planner)))
    if physics:
        parts.append("physics")
        parts.append(config_digest(load_expert_config()))
    return "".join(f":{p}" for p in parts)


def _row(job: EvalJob, **values: Any) -> dict[str, str]:
    row = dict.fromkeys(EVALUATION_COLUMNS, "")
    row["instance"], row["agent"], row["seed"] = job.key
    row["scenario_digest"], row["agent_digest"] = job.digests()
    for k, v in values.items():
        if isinstance(v, bool):
            row[k] = "1" if v else "0"
        elif isinstance(v, float):
            row[k] = "" if math.isnan(v) else f"{v:.4f}"
        else:
            row[k] = str(v)
    return row


def failure_row(job: EvalJob, reason: str) -> dict[str, str]:
    """The row of a task that raised or whose worker died."""
    return _row(job, success=False, reason=reason)


def evaluate_job(job: EvalJob) -> dict[str, str]:
    """Evaluate one agent on one instance (a worker's task)."""
    if job.agent.kind == "planner":
        return _planner_row(job)
    return _task_row(job)


def _planner_row(job: EvalJob) -> dict[str, str]:
    t0 = time.perf_counter()
    config = resolve_planner(job.agent.path)
    result = plan(job.scenario, config, scorer=scorer_for(config, job.scorer))
    m = result.metrics
    values: dict[str, Any] = {
        "success": result.success,
        "reason": result.reason or "",
        "decision_time_s": result.planning_time_s,
        "n_decisions": m.n_expanded,
        "n_boxes": len(job.scenario.objects),
    }
    if result.success:
        values.update(
            push_length_m=m.push_length_m,
            transit_length_m=m.transit_length_m,
            total_length_m=m.total_length_m,
            valid=validate_plan(job.scenario, result).ok,
        )
        if job.physics:
            from agents.control.expert import execute_plan

            report = execute_plan(job.scenario, result)
            errors = [b.error_xy for b in report.boxes]
            values.update(
                executed=True,
                executed_success=report.success,
                n_at_goal=sum(1 for b in report.boxes if b.at_goal),
                mean_error_xy_m=float(np.mean(errors)),
                max_error_xy_m=float(np.max(errors)),
            )
    values["wall_time_s"] = time.perf_counter() - t0
    return _row(job, **values)


def _outcome(scenario: Scenario, poses: np.ndarray) -> dict[str, Any]:
    """Executed success and final errors of box poses in physics (the environment's tolerances)."""
    at = scenario.with_state(poses).at_goals()
    errors = np.hypot(*(poses[:, :2] - scenario.goal_poses()[:, :2]).T)
    return {
        "executed": True,
        "executed_success": bool(at.all()),
        "n_at_goal": int(at.sum()),
        "mean_error_xy_m": float(errors.mean()),
        "max_error_xy_m": float(errors.max()),
    }


#: Box slots of the task environment of the agents that are not a trained policy (any published or generated room).
TASK_SLOTS = 64


@cache
def _task_env(physics: bool, max_boxes: int = TASK_SLOTS) -> Any:
    from agents.rearrange import RearrangeEnv

    return RearrangeEnv(scenario=None, max_boxes=max_boxes, execution="physics" if physics else "analytic")


def policy_slots(model: Any) -> int:
    """The box slots of the environment a MaskablePPO policy was trained on (its observation says)."""
    from planner.features import BOX_FEATURES

    return int(model.observation_space["boxes"].shape[0]) // len(BOX_FEATURES)


@cache
def _model(path: str) -> Any:
    return load_policy("maskable-ppo", path)


def _task_row(job: EvalJob) -> dict[str, str]:
    from agents.learning.task_policy import (
        conflict_chooser,
        model_chooser,
        planner_chooser,
        random_chooser,
        run_episode,
    )

    kind = job.agent.kind
    env = _task_env(job.physics)
    if kind in MODEL_KINDS:
        model = _model(job.agent.path)
        slots = policy_slots(model)
        if len(job.scenario.objects) > slots:
            raise ConfigError(f"{job.agent.name}: trained for at most {slots} boxes, {job.scenario.name} has "
                              f"{len(job.scenario.objects)}")  # fmt: skip
        env = _task_env(job.physics, slots)
        sample = kind == "maskable-ppo-sample"
        if sample:
            # The policy samples with torch's global generator, seeded here for this (room, seed) alone.
            model.set_random_seed(int(np.random.SeedSequence(job.draws()).generate_state(1)[0]))
        choose = model_chooser(model, deterministic=not sample)
    elif kind == "planner-choice":
        choose = planner_chooser(env)
    elif kind == "conflict-choice":
        choose = conflict_chooser(env, job.agent.charge_m)
    else:
        choose = random_chooser(job.draws())
    t0 = time.perf_counter()
    episode = run_episode(env, choose, job.scenario)
    elapsed = time.perf_counter() - t0
    values: dict[str, Any] = {
        "success": episode.success,
        "reason": "" if episode.success else episode.end,
        # A learned or random choice takes the policy's time; the planner's own choice takes the whole planning.
        "decision_time_s": elapsed if kind in GREEDY_KINDS else episode.decision_time_s,
        "n_decisions": episode.steps,
        "n_boxes": len(job.scenario.objects),
    }
    if episode.success:
        values.update(
            push_length_m=episode.push_length_m,
            transit_length_m=episode.transit_length_m,
            total_length_m=episode.push_length_m + episode.transit_length_m,
        )
    poses = env.physical_box_poses()
    if poses is not None:
        values.update(_outcome(job.scenario, poses))
    values["wall_time_s"] = elapsed
    return _row(job, **values)
