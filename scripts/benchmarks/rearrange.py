"""Speed and memory of ``relopush/Rearrange-v0`` with random masked actions (``relopush microbench rearrange``).

Every step takes a slot drawn uniformly from the action mask; an episode that ends is reset inside the timing
(instances drawn from the pool by the environment's own generator). A step into a state not planned before is a
planner call (its options: every box's candidates, the cheapest that realises per box); the figures say how many
steps were such new states, how large the environment's cache grew and what the process's resident memory did.
"""

from __future__ import annotations

import cProfile
import os
import resource
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from relopush_env.errors import RelopushError
from scripts.benchmarks.machine import machine_line


@dataclass(frozen=True)
class RearrangeBenchResult:
    """Figures of one run (times in seconds, memory in megabytes of 2**20 bytes).

    Attributes:
        scenario: The instance pool.
        seed: Seed of the first reset and of the actions.
        cache_mb: The environment's cache budget (0: nothing kept between states).
        planning: The environment's ``planning`` (``fresh`` or ``episode``).
        steps: Steps taken.
        episodes: Episodes ended (and reset) during the steps.
        unrealisable: Steps whose slot was in the mask but did not realise (``planning="episode"`` only).
        planned: States whose options were planned (the others came from the cache).
        wall_s: Wall time of the steps.
        cpu_s: CPU time of the steps (this process).
        cache_used_mb: Estimated size of the cache's entries at the end.
        cache_entries: Entries in the cache at the end.
        evictions: Entries the cache dropped to stay within its budget.
        rss_start_mb: Resident memory after the first reset.
        rss_end_mb: Resident memory after the last step.
        rss_peak_mb: The process's peak resident memory.
        load: The one-minute load average at the end.
    """

    scenario: str
    seed: int
    cache_mb: float
    planning: str
    steps: int
    episodes: int
    unrealisable: int
    planned: int
    wall_s: float
    cpu_s: float
    cache_used_mb: float
    cache_entries: int
    evictions: int
    rss_start_mb: float
    rss_end_mb: float
    rss_peak_mb: float
    load: float

    def lines(self) -> list[str]:
        """The report, one line per figure."""
        return [
            f"machine: {machine_line(numpy=np.__version__)}, load average {self.load:.2f} "
            "(wall times include waiting for the cpu; cpu times do not)",
            f"pool: {self.scenario}, seed {self.seed}, random masked actions, cache_mb {self.cache_mb:g}, "
            f"planning {self.planning}",
            f"steps: {self.steps} in {self.episodes} ended episodes, {self.planned} new states planned, "
            f"{self.unrealisable} masked slots that did not realise",
            f"speed: {self.steps / self.wall_s:.2f} steps/s wall ({self.wall_s:.1f} s), "
            f"{self.steps / max(self.cpu_s, 1e-9):.2f} steps/s cpu ({self.cpu_s:.1f} s)",
            f"cache: {self.cache_used_mb:.1f} MB in {self.cache_entries} entries, {self.evictions} evicted",
            f"rss: {self.rss_start_mb:.0f} MB at start, {self.rss_end_mb:.0f} MB at end "
            f"({self.rss_end_mb - self.rss_start_mb:+.0f} MB), peak {self.rss_peak_mb:.0f} MB",
        ]


def rss_mb() -> float:
    """Resident memory of this process now, megabytes (Linux ``/proc``; elsewhere the peak so far)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            pages = int(fh.read().split()[1])
    except OSError:
        return _peak_rss_mb()
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kilobytes on Linux


def _reset_to_a_choice(env: Any) -> None:
    """Reset until the start has a box to choose (a start can be a dead end, or out of time, already)."""
    for _ in range(100):
        env.reset()
        if env.action_masks().any():
            return
    raise RelopushError("microbench rearrange: 100 resets in a row had no box that can be realised")


def bench_rearrange(
    steps: int,
    scenario: str,
    cache_mb: float,
    seed: int = 0,
    profile: str | None = None,
    planning: str = "fresh",
) -> RearrangeBenchResult:
    """Take ``steps`` random masked steps in ``relopush/Rearrange-v0`` on the pool ``scenario``.

    Args:
        steps: Steps to take.
        scenario: The instance pool (a scenario target, e.g. ``gen-train-6-8#0:64``).
        cache_mb: The environment's cache budget, megabytes (0: nothing kept between states).
        seed: Seed of the first reset and of the action draw.
        profile: Write a cProfile of the steps to this file (pstats format).
        planning: The environment's ``planning``: ``fresh`` or ``episode``.
    """
    from agents.rearrange import RearrangeEnv

    env = RearrangeEnv(scenario=scenario, cache_mb=cache_mb, planning=planning)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    if not env.action_masks().any():
        _reset_to_a_choice(env)
    start_planned = env.planned
    rss_start = rss_mb()
    profiler = cProfile.Profile() if profile else None
    episodes = unrealisable = 0
    wall, cpu = time.perf_counter(), time.process_time()
    if profiler is not None:
        profiler.enable()
    for _ in range(steps):
        action = int(rng.choice(np.flatnonzero(env.action_masks())))
        _, _, terminated, truncated, info = env.step(action)
        unrealisable += bool(info.get("unrealisable"))
        if terminated or truncated:
            episodes += 1
            _reset_to_a_choice(env)
    if profiler is not None and profile is not None:
        profiler.disable()
        profiler.dump_stats(profile)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    cache = env.cache
    return RearrangeBenchResult(
        scenario=scenario,
        seed=seed,
        cache_mb=cache_mb,
        planning=planning,
        steps=steps,
        episodes=episodes,
        unrealisable=unrealisable,
        planned=env.planned - start_planned,
        wall_s=wall,
        cpu_s=cpu,
        cache_used_mb=cache.nbytes / 2**20 if cache is not None else 0.0,
        cache_entries=len(cache) if cache is not None else 0,
        evictions=cache.evictions if cache is not None else 0,
        rss_start_mb=rss_start,
        rss_end_mb=rss_mb(),
        rss_peak_mb=_peak_rss_mb(),
        load=os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"),
    )
