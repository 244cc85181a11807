"""Low-level policies side by side on ``relopush/PushOne-v0`` (``relopush evaluate --env``; docs/design.md 6b).

An agent is named by a string:

* ``expert``: the planner's plan for the episode's box executed by the expert (``configs/agents/push_one_expert.yaml``,
  the settings of the demonstrations);
* ``sac:PATH``: an SB3 SAC model (``model.zip`` of ``relopush train-sac`` or of ``relopush train-bc``, or the
  folder holding it), deterministic actions;
* ``random``, ``straight``, ``steer-to-goal``: the scripted references of :func:`agents.learning.rl.reference_policies`.

Every agent runs the same episodes (seeds ``first_seed, first_seed + 1, ...``); one agent is one task of the batch
runner and one row: success rate, mean return and length, and for the expert the episodes it found no plan for.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.demos import DemoTask, load_push_one_expert_config, record_episode
from agents.evaluation.stats import Row
from agents.learning.policies import load_policy, model_file
from agents.learning.rl import evaluate_success, reference_policies
from relopush_env.config import config_digest
from relopush_env.errors import ConfigError

#: The environment of the low-level comparison.
LOW_LEVEL_ENV = "relopush/PushOne-v0"
#: Scripted agents (:func:`agents.learning.rl.reference_policies`).
SCRIPTED = ("random", "straight", "steer-to-goal")

#: Columns of low_level.csv.
LOW_LEVEL_COLUMNS = (
    "agent",
    "reason",
    "episodes",
    "first_seed",
    "success_rate",
    "mean_return",
    "mean_length",
    "no_plan",
    "wall_time_s",
    "agent_digest",
)


@dataclass(frozen=True)
class LowLevelJob:
    """One agent on the episodes of the comparison.

    Attributes:
        agent: The agent's name (module docstring).
        episodes: Episodes.
        first_seed: Seed of the first episode.
    """

    agent: str
    episodes: int
    first_seed: int

    @classmethod
    def parse(cls, agent: str, episodes: int, first_seed: int) -> LowLevelJob:
        """A job, its agent checked.

        Raises:
            ConfigError: An unknown agent.
            ModelError: A ``sac:`` path that holds no model.
        """
        if agent.startswith("sac:"):
            model_file("sac", agent[4:])
        elif agent != "expert" and agent not in SCRIPTED:
            choices = ", ".join(("expert", "sac:PATH", *SCRIPTED))
            raise ConfigError(f"agent {agent!r}: not a low-level agent ({choices})")
        return cls(agent, episodes, first_seed)

    @property
    def model_file(self) -> Path | None:
        """The model of a ``sac:`` agent."""
        return model_file("sac", self.agent[4:]) if self.agent.startswith("sac:") else None

    def digest(self) -> str:
        """What makes the row: the agent (its model's bytes, the expert's settings) and the episodes."""
        model = self.model_file
        content = {
            "agent": self.agent,
            "episodes": self.episodes,
            "first_seed": self.first_seed,
            "model": hashlib.sha256(model.read_bytes()).hexdigest() if model is not None else None,
            "expert": config_digest(load_push_one_expert_config()) if self.agent == "expert" else None,
        }
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


def _expert(job: LowLevelJob) -> tuple[float, float, float, int]:
    """Success rate, mean return and length (over the episodes with a plan) and the episodes without a plan."""
    cfg = load_push_one_expert_config()
    successes = no_plan = 0
    returns: list[float] = []
    lengths: list[int] = []
    for seed in range(job.first_seed, job.first_seed + job.episodes):
        task = DemoTask(f"seed-{seed:07d}", LOW_LEVEL_ENV, {}, seed, None, f"push-one@{seed}", "", cfg.expert,
                        cfg.planner, cfg.time_limit_s, cfg)  # fmt: skip
        episode = record_episode(task).episode
        if episode is None:
            no_plan += 1
            continue
        successes += bool(episode.meta["success"])
        returns.append(float(episode.rewards.sum()))
        lengths.append(len(episode.actions))
    return successes / job.episodes, _mean(returns), _mean(lengths), no_plan


def _mean(values: list[float] | list[int]) -> float:
    return sum(values) / len(values) if values else float("nan")


def _model_policy(path: Path) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
    model = load_policy("sac", path, LOW_LEVEL_ENV, {})

    def act(obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.asarray(model.predict(obs, deterministic=True)[0])

    return act


def evaluate_low_level(job: LowLevelJob) -> Row:
    """Run one agent on the job's episodes (a worker's task) and return its row."""
    t0 = time.perf_counter()
    if job.agent == "expert":
        rate, ret, length, no_plan = _expert(job)
    else:
        policy = _model_policy(job.model_file) if job.model_file is not None else reference_policies(0)[job.agent]
        e = evaluate_success(policy, LOW_LEVEL_ENV, {}, job.episodes, job.first_seed)
        rate, ret, length, no_plan = e.success_rate, e.mean_return, e.mean_length, 0
    return {
        "agent": job.agent,
        "reason": "",
        "episodes": str(job.episodes),
        "first_seed": str(job.first_seed),
        "success_rate": f"{rate:.4f}",
        "mean_return": f"{ret:.3f}",
        "mean_length": f"{length:.2f}",
        "no_plan": str(no_plan),
        "wall_time_s": f"{time.perf_counter() - t0:.1f}",
        "agent_digest": job.digest(),
    }


def failed_row(job: LowLevelJob, reason: str) -> Row:
    """The row of an agent whose task failed: its reason, no figures (a rerun runs it again)."""
    row = dict.fromkeys(LOW_LEVEL_COLUMNS, "")
    return row | {"agent": job.agent, "reason": reason, "episodes": str(job.episodes),
                  "first_seed": str(job.first_seed)}  # fmt: skip


def low_level_markdown(rows: Sequence[Row]) -> str:
    """low_level.md: one line per agent."""
    lines = [
        f"# Low-level policies on {LOW_LEVEL_ENV}",
        "",
        "| agent | episodes | success | mean return | mean length | no plan | wall |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if not r["success_rate"]:
            lines.append(f"| {r['agent']} | {r['episodes']} | failed: {r['reason']} | | | | |")
            continue
        lines.append(
            f"| {r['agent']} | {r['episodes']} | {100 * float(r['success_rate']):.1f} % | {r['mean_return']} | "
            f"{r['mean_length']} | {r['no_plan']} | {float(r['wall_time_s']):.0f} s |"
        )
    lines += ["", "Seeds from the first_seed of each row on; the expert's return and length are over the episodes it "
              "had a plan for.", ""]  # fmt: skip
    return "\n".join(lines)
