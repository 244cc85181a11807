"""Low-level policies side by side on ``relopush/PushOne-v0`` (``relopush evaluate --env``; docs/design.md 6b, 6d).

An agent is named by a string:

* ``expert``: the planner's plan for the episode's box executed by the expert (``configs/agents/push_one_expert.yaml``,
  the settings of the demonstrations);
* ``sac:PATH``: an SB3 SAC model (``model.zip`` of ``relopush train-sac`` or of ``relopush train-bc``, or the
  folder holding it, or a checkpoint folder), deterministic actions;
* a shipped checkpoint's name (``sac-her-pushone``, ``bc-pushone``: :func:`agents.learning.checkpoints.shipped_names`
  of the low level), the same for the checkpoint shipped in the package;
* ``random``, ``straight``, ``steer-to-goal``: the scripted references of :func:`agents.learning.rl.reference_policies`.

Every agent runs the same episodes (a low-level split's seeds, or ``--episodes`` from ``--first-seed``). ``random``
is the one stochastic agent: it runs once per seed of the evaluation, its actions drawn from a generator of the seed
and the episode's seed; the others are deterministic and run once. Each (agent, seed, episode) is one task of the
batch runner and one row of ``low_level.csv``: success, return, length, and the reason of an episode without a plan
(the expert) or of a task that failed; ``low_level.md`` and ``low_level.png`` report them as the task level does
(:mod:`agents.evaluation.protocol`), paired with the reference (``expert`` by default) episode by episode.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from agents.demos import DemoTask, load_push_one_expert_config, record_episode
from agents.evaluation.protocol import Metric, ReportKind
from agents.evaluation.stats import Row
from agents.learning.checkpoints import shipped_names
from agents.learning.policies import load_policy, model_digest, model_file
from agents.learning.rl import evaluate_success, reference_policies
from relopush_env.config import config_digest
from relopush_env.errors import ConfigError

#: The environment of the low-level comparison.
LOW_LEVEL_ENV = "relopush/PushOne-v0"
#: Scripted agents (:func:`agents.learning.rl.reference_policies`).
SCRIPTED = ("random", "straight", "steer-to-goal")
#: Agents that draw random numbers: they run once per seed.
STOCHASTIC = ("random",)

#: Columns of low_level.csv.
LOW_LEVEL_COLUMNS = (
    "agent",
    "seed",
    "episode_seed",
    "success",
    "reason",
    "return",
    "length",
    "wall_time_s",
    "agent_digest",
)

#: The low level's report: episodes, and the length and return compared over the episodes both solved.
LOW_LEVEL_REPORT = ReportKind(
    stem="low_level",
    title=f"Low-level policies on {LOW_LEVEL_ENV}",
    unit="episodes",
    unit_column="episode_seed",
    metrics=(Metric("length", "length [steps]", "mean", 1), Metric("return", "return", "mean", 2, ratio=False)),
    intro=(
        "One row of low_level.csv per episode, agent and seed; every agent runs the same episodes. A run is an",
        "agent (a deterministic one runs once) or one seed of a stochastic agent. Success: the episodes a run",
        "solved, with the Wilson 95 % score interval of its rate (per run). Paired: each run against the reference",
        "on the episodes both ran; length and return over the episodes both solved.",
    ),
    notes=(
        "An episode without a plan (the expert: the box cannot reach its goal from any side) counts as not",
        "solved; its reason is in low_level.csv. An episode whose task failed is left out until a rerun makes it.",
        "Length: steps of the episode; ratio: the agent's over the reference's. std: sample standard deviation of",
        "the runs' success rates, in points.",
    ),
)


@dataclass(frozen=True)
class LowLevelAgent:
    """A parsed low-level agent.

    Attributes:
        name: The agent's name (module docstring).
        digest: What makes its rows: its model's bytes, the expert's settings.
        model: The model's path or shipped name (``None``: the expert or a scripted agent).
    """

    name: str
    digest: str
    model: str | None = None

    @classmethod
    def parse(cls, name: str) -> LowLevelAgent:
        """An agent, checked, and its digest.

        Raises:
            ConfigError: An unknown agent.
            ModelError: A ``sac:`` path that holds no model.
        """
        path = name[4:] if name.startswith("sac:") else name if name in shipped_names("low") else None
        if path is not None:
            found = model_file("sac", path)
            # A model.zip is known by the hash of its bytes (the rows of earlier evaluations keep their digest).
            model: str | None = hashlib.sha256(found.read_bytes()).hexdigest() if found.is_file() else (
                model_digest("sac", path))  # fmt: skip
        elif name == "expert" or name in SCRIPTED:
            model = None
        elif name in shipped_names():
            raise ConfigError(f"agent {name!r}: a task-level checkpoint (relopush/Rearrange-v0): evaluate it on "
                              "rooms, without --env relopush/PushOne-v0")  # fmt: skip
        else:
            choices = ", ".join(("expert", "sac:PATH", *shipped_names("low"), *SCRIPTED))
            raise ConfigError(f"agent {name!r}: not a low-level agent ({choices})")
        content = {
            "agent": name,
            "model": model,
            "expert": config_digest(load_push_one_expert_config()) if name == "expert" else None,
        }
        return cls(name, hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16], path)

    @property
    def stochastic(self) -> bool:
        """Whether the agent draws random numbers (it runs once per seed)."""
        return self.name in STOCHASTIC


@dataclass(frozen=True)
class LowLevelJob:
    """One agent on one episode.

    Attributes:
        agent: The agent.
        episode_seed: The episode's seed (its reset's).
        seed: The seed of a stochastic agent (``None`` for a deterministic one).
    """

    agent: LowLevelAgent
    episode_seed: int
    seed: int | None = None

    @property
    def key(self) -> tuple[str, str, str]:
        """The (agent, seed, episode seed) key of the row (the seed empty for a deterministic agent)."""
        return self.agent.name, "" if self.seed is None else str(self.seed), str(self.episode_seed)

    def row(self, **values: str) -> Row:
        """The job's row: its key and digest, then ``values``."""
        row = dict.fromkeys(LOW_LEVEL_COLUMNS, "")
        row["agent"], row["seed"], row["episode_seed"] = self.key
        row["agent_digest"] = self.agent.digest
        return row | values


def low_level_jobs(agents: Sequence[LowLevelAgent], episode_seeds: Sequence[int],
                   seeds: Sequence[int]) -> list[LowLevelJob]:  # fmt: skip
    """Every job: each agent on each episode, a stochastic agent once per seed."""
    return [LowLevelJob(a, e, s) for a in agents for s in (seeds if a.stochastic else [None]) for e in episode_seeds]


def row_order(row: Row) -> tuple[str, int, int]:
    """Sort key of low_level.csv: agent, seed (none first), episode seed."""
    return row["agent"], int(row["seed"]) if row["seed"] else -1, int(row["episode_seed"])


def _expert(job: LowLevelJob) -> dict[str, str]:
    cfg = load_push_one_expert_config()
    seed = job.episode_seed
    task = DemoTask(f"seed-{seed:07d}", LOW_LEVEL_ENV, {}, seed, None, f"push-one@{seed}", "", cfg.expert,
                    cfg.planner, cfg.time_limit_s, cfg)  # fmt: skip
    result = record_episode(task)
    episode = result.episode
    if episode is None:
        return {"success": "0", "reason": result.reason}
    return {
        "success": "1" if episode.meta["success"] else "0",
        "return": f"{float(episode.rewards.sum()):.3f}",
        "length": str(len(episode.actions)),
    }


@cache
def _model_policy(path: str) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
    """A SAC model's deterministic policy, loaded once per worker."""
    model = load_policy("sac", path, LOW_LEVEL_ENV, {})

    def act(obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.asarray(model.predict(obs, deterministic=True)[0])

    return act


def _policy(job: LowLevelJob) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
    name = job.agent.name
    if job.agent.model is not None:
        return _model_policy(job.agent.model)
    # The random agent's draws come from its seed and the episode's, so that each (episode, seed) stands alone.
    draws = int(np.random.SeedSequence([job.seed or 0, job.episode_seed]).generate_state(1)[0])
    return reference_policies(draws)[name]


def evaluate_low_level(job: LowLevelJob) -> Row:
    """Run one agent on one episode (a worker's task) and return its row."""
    t0 = time.perf_counter()
    if job.agent.name == "expert":
        values = _expert(job)
    else:
        e = evaluate_success(_policy(job), LOW_LEVEL_ENV, {}, 1, job.episode_seed)
        values = {"success": "1" if e.success_rate == 1.0 else "0", "return": f"{e.mean_return:.3f}",
                  "length": f"{e.mean_length:.0f}"}  # fmt: skip
    return job.row(**values, wall_time_s=f"{time.perf_counter() - t0:.2f}")


def failed_row(job: LowLevelJob, reason: str) -> Row:
    """The row of an episode whose task failed: its reason, no outcome (a rerun runs it again)."""
    return job.row(reason=reason)
