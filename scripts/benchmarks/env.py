"""Speed of the push environments in environment steps per second (``relopush microbench env``).

* **Random actions**: one process steps one environment; episode ends reset inside the timed loop (with
  ``relopush/Push-v0`` a random policy soon drives into a wall, which ends the episode), so the figures include
  resets as a random policy meets them. Then two copies on the same work (total steps per second of both), in
  the ways of :data:`VECTOR_KINDS`: one at a time, ``gymnasium.vector.AsyncVectorEnv``,
  :class:`relopush_env.envs.vector.PushVectorEnv` with one worker process, and two lone processes at once.
* **Expert episode**: a plan of the ReloPush-BOSS planner executed by :func:`agents.control.expert.execute_plan`
  (pushing and driving, as demonstrations are made), replanning off; environment steps over the wall time of the
  execution (planning excluded).
* **gym-pusht**: ``gym_pusht/PushT-v0`` with state observations and random actions, in a separate Python whose
  environment has gym-pusht (it pins Pymunk 6, so it cannot share the project's environment), run as a
  subprocess in the same session so that its figure and ours see the same machine load.

Wall time by ``time.perf_counter`` and CPU time by ``time.process_time`` (their gap is time spent waiting for a
shared CPU); single-process figures are the best of ``repeat`` rounds; a vector env's figure is the median of
blocks of 250 steps, and its speed-up the median of its ratios to the copies stepped one at a time on the same
block.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import time
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from scripts.benchmarks import machine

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
    """Time ``steps`` random-action steps of one environment in this process, resetting it at episode ends."""
    _, kwargs = setting_for(n_boxes)
    return time_env(env_id, {"max_boxes": max(16, n_boxes), **kwargs}, steps, seed)


#: The observation types of the pixel measurement, the state first (the baseline).
OBS_TYPES = ("state", "pixels", "pixels_agent_pos")


def time_observations(steps: int, seed: int = 0, size: int = 96, repeat: int = 1,
                      env_id: str = "relopush/PushOne-v0") -> dict[str, Rate]:  # fmt: skip
    """Time one environment per observation type (:data:`OBS_TYPES`, images ``size`` x ``size``) on the same work.

    Each type steps the same random actions from the same seed (the observation changes nothing else, so the
    trajectories are the same), resets inside the timing; the types take turns in each of ``repeat`` rounds.

    Returns:
        The best round of each type.
    """
    rounds: dict[str, list[Rate]] = {t: [] for t in OBS_TYPES}
    for _ in range(repeat):
        for obs_type in OBS_TYPES:
            kwargs = {"obs_type": obs_type, "observation_width": size, "observation_height": size}
            rounds[obs_type].append(time_env(env_id, kwargs, steps, seed))
    return {t: max(r, key=lambda rate: rate.wall) for t, r in rounds.items()}


def time_env(env_id: str, kwargs: dict[str, Any], steps: int, seed: int = 0) -> Rate:
    """Time ``steps`` random-action steps of ``gymnasium.make(env_id, **kwargs)`` in this process.

    Episode ends reset the environment inside the timing.
    """
    env = _make(env_id, kwargs)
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


#: The ways of stepping two copies in the benchmark: ``alone`` (one copy at a time, each in a process of its own
#: that steps while the other waits: one env's speed on the work of two, the baseline of the speed-ups),
#: ``async`` (``gymnasium.vector.AsyncVectorEnv``), ``push`` (``PushVectorEnv`` with one worker process) and
#: ``together`` (the two processes of ``alone`` stepping at once, each on its own: what two processes can make on
#: the machine at the time, the ceiling of any two-process vector env).
VECTOR_KINDS = ("alone", "async", "push", "together")


def _step_alone(env_id: str, kwargs: dict[str, Any], seed: int, conn: Any) -> None:
    """One copy in a process of its own: steps each block of actions it receives, until ``None``.

    Replies with the block's start and end times; resets at the step after an episode's end, as the vector envs.
    """
    env = _make(env_id, kwargs)
    env.reset(seed=seed)
    ended = False
    with contextlib.suppress(KeyboardInterrupt, EOFError):  # Ctrl-C reaches the caller too, which reports it
        while (actions := conn.recv()) is not None:
            start = time.perf_counter()
            for a in actions:
                if ended:
                    env.reset()
                    ended = False
                else:
                    _, _, terminated, truncated, _ = env.step(a)
                    ended = bool(terminated or truncated)
            conn.send((start, time.perf_counter()))
    env.close()


class _LonePair:
    """Two copies in two processes of their own (copy ``k`` reset with ``seed + k``, as in a vector env)."""

    def __init__(self, env_id: str, kwargs: dict[str, Any], seed: int, together: bool) -> None:
        import multiprocessing as mp

        self.together = together
        self.pipes, self.processes = [], []
        for k in range(2):
            parent, child = mp.Pipe()
            self.processes.append(mp.Process(target=_step_alone, args=(env_id, kwargs, seed + k, child)))
            self.processes[-1].start()
            self.pipes.append(parent)

    def run(self, actions: np.ndarray) -> float:
        """Step copy ``k`` through ``actions[:, k]``; wall seconds (summed over the copies when they take turns)."""
        if not self.together:
            spans = []
            for k, pipe in enumerate(self.pipes):
                pipe.send(actions[:, k])
                spans.append(pipe.recv())
            return float(sum(end - start for start, end in spans))
        for k, pipe in enumerate(self.pipes):
            pipe.send(actions[:, k])
        spans = [pipe.recv() for pipe in self.pipes]
        return float(max(end for _, end in spans) - min(start for start, _ in spans))

    def close(self) -> None:
        """Stop the two processes."""
        for pipe, process in zip(self.pipes, self.processes, strict=True):
            with contextlib.suppress(BrokenPipeError, OSError):
                pipe.send(None)
            process.join(timeout=5)
            if process.is_alive():
                process.terminate()


def _two_copies(kind: str, n_boxes: int, seed: int, env_id: str) -> Any:
    import gymnasium as gym

    from relopush_env.envs.vector import PushVectorEnv

    _, kwargs = setting_for(n_boxes)
    kwargs = {"max_boxes": max(16, n_boxes), **kwargs}
    if kind in ("alone", "together"):
        return _LonePair(env_id, kwargs, seed, together=kind == "together")
    if kind == "push":
        vec: Any = PushVectorEnv(env_id, 2, workers=1, **kwargs)
    else:  # a module-level maker: worker processes import this module, which registers the environments
        vec = gym.vector.AsyncVectorEnv([partial(_make, env_id, kwargs)] * 2)
    vec.reset(seed=seed)
    return vec


def _run_vector(vec: Any, actions: np.ndarray) -> float:
    wall = time.perf_counter()
    for a in actions:
        vec.step(a)  # vector envs reset finished copies on their next step
    return time.perf_counter() - wall


def time_vectors(n_boxes: int, steps: int, seed: int = 0, repeat: int = 1, block: int = 250,
                 env_id: str = "relopush/Push-v0") -> dict[str, list[Rate]]:  # fmt: skip
    """Time the ways of stepping two copies (:data:`VECTOR_KINDS`) on the same work, a block of steps at a time.

    Every kind resets its copies with the same seeds and steps them through the same random actions, so they
    follow the same trajectories (the vector envs give the results of the copies alone) and each block is equal
    work for all kinds: a step's cost depends much on whether the car is pushing. The kinds take turns block by
    block, so that a shared machine's drifting speed falls on all of them alike. ``repeat`` rounds of ``steps``
    steps per copy.

    Returns:
        Steps per second of both copies, per kind, one entry per block of ``block`` steps (the last block of a
        round may be shorter).
    """
    copies = {kind: _two_copies(kind, n_boxes, seed, env_id) for kind in VECTOR_KINDS}
    rates: dict[str, list[Rate]] = {kind: [] for kind in VECTOR_KINDS}
    space = copies["push"].action_space
    space.seed(seed)
    try:
        for _ in range(repeat):
            for start in range(0, steps, block):
                actions = np.stack([space.sample() for _ in range(min(block, steps - start))])
                for kind, two in copies.items():
                    wall = two.run(actions) if isinstance(two, _LonePair) else _run_vector(two, actions)
                    rates[kind].append(Rate(2 * len(actions) / wall))
    finally:
        for two in copies.values():
            with contextlib.suppress(OSError):  # after Ctrl-C the workers may be gone: report the interrupt
                two.close()
    return rates


def vector_speedup(rates: dict[str, list[Rate]], kind: str) -> float:
    """Median over the blocks of ``kind``'s steps per second over ``alone``'s (:func:`time_vectors`)."""
    return float(np.median([r.wall / s.wall for r, s in zip(rates[kind], rates["alone"], strict=True)]))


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
    from agents.control.expert import execute_plan, load_expert_config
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

    return machine.machine_line(pymunk=version("pymunk"), gymnasium=version("gymnasium"))
