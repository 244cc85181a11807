"""Speed of the push environments in environment steps per second (``relopush microbench env``).

* **Random actions**: one process steps one environment; episode ends reset inside the timed loop (with
  ``relopush/Push-v0`` a random policy soon drives into a wall, which ends the episode), so the figures include
  resets as a random policy meets them. Then two copies in parallel: ``gymnasium.vector.AsyncVectorEnv`` and
  :class:`relopush_env.envs.vector.PushVectorEnv` (one worker process; total steps per second of both copies).
* **Expert episode**: a plan of the ReloPush-BOSS planner executed by :func:`agents.expert.execute_plan` (pushing
  and driving, as demonstrations are made), replanning off; environment steps over the wall time of the
  execution (planning excluded).
* **gym-pusht**: ``gym_pusht/PushT-v0`` with state observations and random actions, in a separate Python whose
  environment has gym-pusht (it pins Pymunk 6, so it cannot share the project's environment), run as a
  subprocess in the same session so that its figure and ours see the same machine load.

Wall time by ``time.perf_counter`` and CPU time by ``time.process_time`` (their gap is time spent waiting for a
shared CPU); single-process figures are the best of ``repeat`` rounds, the rounds of the three kinds interleaved.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from scripts.benchmarks import tables

#: The gym-pusht measurement, run by the other Python: ``-c PUSHT_SCRIPT steps seed``; prints one JSON line.
PUSHT_SCRIPT = """
import json, sys, time
from importlib.metadata import version
import gymnasium as gym
import gym_pusht  # noqa: F401  (registers gym_pusht/PushT-v0)

steps, seed = int(sys.argv[1]), int(sys.argv[2])
env = gym.make("gym_pusht/PushT-v0", obs_type="state")
env.reset(seed=seed)
env.action_space.seed(seed)
actions = [env.action_space.sample() for _ in range(steps)]
resets = 0
wall, cpu = time.perf_counter(), time.process_time()
for a in actions:
    _, _, terminated, truncated, _ = env.step(a)
    if terminated or truncated:
        env.reset()
        resets += 1
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
print(json.dumps({"steps_per_s": steps / wall, "cpu_steps_per_s": steps / cpu, "resets": resets,
                  "pymunk": version("pymunk"), "gym_pusht": version("gym-pusht")}))
"""


@dataclass(frozen=True)
class Rate:
    """Steps per second of one measurement.

    Attributes:
        wall: Per second of wall time.
        cpu: Per second of this process's CPU time (0 where not measured: vector envs, whose work is in other
            processes too).
        resets: Episode ends met.
    """

    wall: float
    cpu: float = 0.0
    resets: int = 0


@dataclass(frozen=True)
class EnvSpeed:
    """Measured speed of one setting.

    Attributes:
        label: What was stepped (``8 boxes (boss-8)``).
        env_kwargs: Keyword arguments of ``gymnasium.make``.
        steps: Environment steps per environment copy.
        single: One environment in this process (best round).
        async2: ``AsyncVectorEnv`` of 2 (both copies), or ``None`` when not measured.
        pushvec2: ``PushVectorEnv`` of 2 with one worker (both copies), or ``None``.
    """

    label: str
    env_kwargs: dict[str, Any]
    steps: int
    single: Rate
    async2: Rate | None
    pushvec2: Rate | None


def setting_for(n_boxes: int) -> tuple[str, dict[str, Any]]:
    """The environment setting of a box count: a BOSS family when one has that many boxes, else generated boxes."""
    if n_boxes in (8, 10, 12, 13):
        return f"{n_boxes} boxes (boss-{n_boxes})", {"scenario": f"boss-{n_boxes}"}
    noun = "box" if n_boxes == 1 else "boxes"
    return f"{n_boxes} {noun} (generated)", {"scenario": None, "generator": {"n_boxes": n_boxes}}


def _make(env_id: str, kwargs: dict[str, Any]) -> Any:
    import gymnasium as gym

    import relopush_env  # noqa: F401  (registers the environments in worker processes)

    return gym.make(env_id, **kwargs)


def time_single(n_boxes: int, steps: int, seed: int = 0, env_id: str = "relopush/Push-v0") -> Rate:
    """Time ``steps`` random-action steps of one environment in this process."""
    _, kwargs = setting_for(n_boxes)
    env = _make(env_id, {"max_boxes": max(16, n_boxes), **kwargs})
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = np.stack([env.action_space.sample() for _ in range(steps)])
    resets = 0
    wall, cpu = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
            resets += 1
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    env.close()
    return Rate(steps / wall, steps / cpu, resets)


def time_vector(n_boxes: int, steps: int, seed: int = 0, kind: str = "async", env_id: str = "relopush/Push-v0") -> Rate:
    """Time ``steps`` random-action steps of two copies in parallel; the total of both copies.

    ``kind`` is ``async`` (``AsyncVectorEnv``) or ``push`` (``PushVectorEnv`` with one worker).
    """
    import gymnasium as gym

    from relopush_env.envs.vector import PushVectorEnv

    _, kwargs = setting_for(n_boxes)
    kwargs = {"max_boxes": max(16, n_boxes), **kwargs}
    if kind == "async":
        # A module-level maker: worker processes import this module, which registers the environments.
        make = partial(_make, env_id, kwargs)
        vec: Any = gym.vector.AsyncVectorEnv([make, make])
    else:
        vec = PushVectorEnv(env_id, 2, workers=1, **kwargs)
    vec.reset(seed=seed)
    vec.action_space.seed(seed)
    batch = np.stack([vec.action_space.sample() for _ in range(steps)])
    wall = time.perf_counter()
    for a in batch:
        vec.step(a)  # vector envs reset finished copies on the next step
    wall = time.perf_counter() - wall
    vec.close()
    return Rate(2 * steps / wall)


def bench_env(n_boxes: int, steps: int, seed: int = 0, repeat: int = 1, vector: bool = True) -> EnvSpeed:
    """One setting: the single environment (best of ``repeat`` rounds), then the two vector envs."""
    label, kwargs = setting_for(n_boxes)
    single = max((time_single(n_boxes, steps, seed) for _ in range(repeat)), key=lambda r: r.wall)
    async2 = time_vector(n_boxes, steps, seed, "async") if vector else None
    pushvec2 = time_vector(n_boxes, steps, seed, "push") if vector else None
    return EnvSpeed(label, kwargs, steps, single, async2, pushvec2)


@dataclass(frozen=True)
class ExpertSpeed:
    """An expert episode: environment steps over the wall time of executing a plan.

    Attributes:
        target: The instance.
        actions: Environment steps of the execution.
        success: Whether the execution succeeded.
        rate: Steps per second (wall and CPU of the execution).
        plan_s: Planning time, seconds (not in the rate).
    """

    target: str
    actions: int
    success: bool
    rate: Rate
    plan_s: float


def bench_expert(target: str = "boss-8#0", seed: int = 0, time_limit_s: float = 120.0) -> ExpertSpeed:
    """Plan ``target`` with ReloPush-BOSS and time its execution by the expert (replanning off)."""
    from agents.expert import execute_plan, load_expert_config
    from planner import plan
    from relopush_env.errors import RelopushError
    from relopush_env.scenario import load_scenario

    scenario = load_scenario(target)
    start = time.perf_counter()
    result = plan(scenario, "boss", time_limit_s)
    plan_s = time.perf_counter() - start
    if not result.success:
        raise RelopushError(f"microbench env: planning {target} failed ({result.reason}); pick another --expert")
    wall, cpu = time.perf_counter(), time.process_time()
    report = execute_plan(scenario, result, load_expert_config(replan=False), seed=seed)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return ExpertSpeed(target, report.n_actions, report.success,
                       Rate(report.n_actions / wall, report.n_actions / cpu), plan_s)  # fmt: skip


@dataclass(frozen=True)
class PushTSpeed:
    """gym-pusht's speed, measured by the other Python.

    Attributes:
        rate: Best round.
        versions: ``pymunk`` and ``gym_pusht`` versions of that Python.
    """

    rate: Rate
    versions: dict[str, str]


def time_pusht(python: str, steps: int, seed: int = 0) -> PushTSpeed:
    """Run the gym-pusht measurement in ``python`` (a Python with gym-pusht installed).

    Raises:
        RelopushError: The Python cannot be run or the measurement failed (its error output is quoted).
    """
    from relopush_env.errors import RelopushError

    try:
        out = subprocess.run([python, "-c", PUSHT_SCRIPT, str(steps), str(seed)], capture_output=True, text=True,
                             check=False, timeout=600)  # fmt: skip
    except OSError as exc:
        raise RelopushError(f"microbench env: cannot run --pusht-python {python!r}: {exc.strerror or exc}") from None
    if out.returncode != 0:
        tail = "\n".join(out.stderr.strip().splitlines()[-5:])
        raise RelopushError(f"microbench env: the gym-pusht measurement failed in {python}:\n{tail}")
    data = json.loads(out.stdout.strip().splitlines()[-1])
    rate = Rate(float(data["steps_per_s"]), float(data["cpu_steps_per_s"]), int(data["resets"]))
    return PushTSpeed(rate, {"pymunk": str(data["pymunk"]), "gym_pusht": str(data["gym_pusht"])})


def load_average() -> str:
    """The 1-minute load average, or ``unknown``."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except OSError:
        return "unknown"


def machine_line() -> str:
    """One line naming the processor, the core count and the Python, Pymunk and Gymnasium versions."""
    from importlib.metadata import version

    return tables.machine_line(pymunk=version("pymunk"), gymnasium=version("gymnasium"))
