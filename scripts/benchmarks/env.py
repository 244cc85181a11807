"""Speed of the push environments: environment steps per second with random actions (``relopush microbench env``).

One process steps one environment; then ``gymnasium.vector.AsyncVectorEnv`` steps two copies in two worker
processes. Episode ends reset inside the timed loop (with ``relopush/Push-v0`` a random policy soon drives into a
wall, which ends the episode), so the figures include resets as a random policy meets them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from scripts.benchmarks import tables


@dataclass(frozen=True)
class EnvSpeed:
    """Measured speed of one setting.

    Attributes:
        label: What was stepped (``8 boxes (boss-8)``).
        env_kwargs: Keyword arguments of ``gymnasium.make``.
        steps: Environment steps per environment copy.
        single_steps_per_s: Steps per second of one environment in this process.
        single_resets: Episode ends met in the single-process run.
        async2_steps_per_s: Total steps per second (both copies) of an ``AsyncVectorEnv`` of 2.
    """

    label: str
    env_kwargs: dict[str, Any]
    steps: int
    single_steps_per_s: float
    single_resets: int
    async2_steps_per_s: float


def setting_for(n_boxes: int) -> tuple[str, dict[str, Any]]:
    """The environment setting of a box count: a BOSS family when one has that many boxes, else generated boxes."""
    if n_boxes in (8, 10, 12, 13):
        return f"{n_boxes} boxes (boss-{n_boxes})", {"scenario": f"boss-{n_boxes}"}
    noun = "box" if n_boxes == 1 else "boxes"
    return f"{n_boxes} {noun} (generated)", {"scenario": None, "generator": {"n_boxes": n_boxes}}


def bench_env(n_boxes: int, steps: int, seed: int = 0, env_id: str = "relopush/Push-v0") -> EnvSpeed:
    """Time ``steps`` random-action steps of one environment, then of an ``AsyncVectorEnv`` of 2.

    Args:
        n_boxes: Box count (see :func:`setting_for`).
        steps: Steps per environment copy.
        seed: Seed of the resets and of the random actions.
        env_id: Registered environment id.
    """
    import gymnasium as gym

    import relopush_env  # noqa: F401  (registers the environments)

    label, kwargs = setting_for(n_boxes)
    env = gym.make(env_id, max_boxes=max(16, n_boxes), **kwargs)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = np.stack([env.action_space.sample() for _ in range(steps)])
    resets = 0
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
            resets += 1
    single = steps / (time.perf_counter() - start)
    env.close()

    # A module-level maker: worker processes import this module, which registers the environments.
    make = partial(_make, env_id, {"max_boxes": max(16, n_boxes), **kwargs})
    vec = gym.vector.AsyncVectorEnv([make, make])
    vec.reset(seed=seed)
    vec.action_space.seed(seed)
    batch = np.stack([vec.action_space.sample() for _ in range(steps)])
    start = time.perf_counter()
    for a in batch:
        vec.step(a)  # vector envs reset finished copies on the next step
    async2 = 2 * steps / (time.perf_counter() - start)
    vec.close()
    return EnvSpeed(label, kwargs, steps, single, resets, async2)


def _make(env_id: str, kwargs: dict[str, Any]) -> Any:
    import gymnasium as gym

    return gym.make(env_id, **kwargs)


def machine_line() -> str:
    """One line naming the processor, the core count and the Python, Pymunk and Gymnasium versions."""
    from importlib.metadata import version

    return tables.machine_line(pymunk=version("pymunk"), gymnasium=version("gymnasium"))
