"""Copies of a push environment stepped in parallel at a low cost per step (:class:`PushVectorEnv`).

One step of ``relopush/Push-v0`` costs a fraction of a millisecond, about as much as one round trip to a worker
process of ``gymnasium.vector.AsyncVectorEnv``, which also pickles every copy's info dictionary through a pipe and
merges the infos key by key. :class:`PushVectorEnv` steps a share of the copies in the calling process while
worker processes step the others, so the round trip overlaps with the caller's own work. Actions, observations,
rewards, flags and the numeric info entries travel through shared memory; a command and its reply are a byte and
a semaphore each way, polled for a short while before the waiting process sleeps, so that a step costs no pickling
and, most of the time, no wake-up of a sleeping process; only reset arguments, the scenario names of copies that
reset and errors go through a pipe. It follows the Gymnasium vector API (next-step autoreset, infos as arrays
with ``_key`` masks) and returns what :class:`gymnasium.vector.SyncVectorEnv` of the same copies returns, value for
value; with ``detailed_info`` (the RL presets) that includes the per-slot goal errors as ``(num_envs, max_boxes)``
arrays and the reward terms. The observations are whatever Box entries the copies' Dict observation space has
(:func:`observation_layout`): the state vectors, or with ``obs_type="pixels"`` the ``(H, W, 3)`` uint8 images. It
is the ``vector_entry_point`` of every push environment (:class:`VectorEntryPoint`), so
``gymnasium.make_vec("relopush/PushFew-v0", 4)`` returns one.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from relopush_env.config import check_range
from relopush_env.errors import ConfigError, EnvArgumentError

#: Info entries of the push environments and their types; ``stop`` travels as an index into STOPS, ``scenario`` as
#: a name sent when a copy resets.
INFO_TYPES: dict[str, type] = {
    "is_success": bool,
    "failure": bool,
    "stop": str,
    "n_at_goal": int,
    "n_boxes": int,
    "bumper_box": int,
    "body_box": int,
    "box_wall": int,
    "box_box": int,
    "robot_wall": bool,
    "scenario": str,
    "time": float,
}
#: The scalar entries of ``detailed_info``.
DETAIL_TYPES: dict[str, type] = {"reward_goal": float, "reward_failure": float}
#: The per-slot entries of ``detailed_info``, ``(max_boxes,)`` float arrays (``(num_envs, max_boxes)`` batched).
SLOT_INFO = ("goal_dist", "goal_yaw_error")
STOPS = ("", "robot_wall", "jam")
#: Per observation key, the shape and dtype name of one copy's entry (the Box subspaces of the Dict observation
#: space: the state vectors, or an image and vectors, as the environment's ``obs_type`` says).
ObsLayout = dict[str, tuple[tuple[int, ...], str]]


def observation_layout(space: gym.Space[Any]) -> ObsLayout:
    """The shapes and dtypes of a Dict observation space of Box subspaces.

    Raises:
        EnvArgumentError: Another kind of space (naming the key).
    """
    if not isinstance(space, gym.spaces.Dict):
        raise EnvArgumentError(f"PushVectorEnv: expected a Dict observation space, got {space}")
    layout = {}
    for key, sub in space.spaces.items():
        if not isinstance(sub, gym.spaces.Box):
            raise EnvArgumentError(f"PushVectorEnv: observation {key!r} must be a Box space, got {sub}")
        layout[key] = (tuple(int(n) for n in sub.shape), sub.dtype.str)
    return layout


#: The most copies of a :class:`PushVectorEnv` (each is a physics world, and the shared buffers grow with them).
MAX_COPIES = 4096


class _Buffers:
    """Numpy views of the shared arrays of all copies."""

    def __init__(self, raw: dict[str, Any], num_envs: int, sizes: dict[str, int], layout: ObsLayout) -> None:
        self.actions = np.frombuffer(raw["actions"], dtype=np.float64).reshape(num_envs, 2)
        self.obs = {k: np.frombuffer(raw["obs/" + k], dtype=dtype).reshape(num_envs, *shape)
                    for k, (shape, dtype) in layout.items()}  # fmt: skip
        self.rewards = np.frombuffer(raw["rewards"], dtype=np.float64)
        self.flags = np.frombuffer(raw["flags"], dtype=np.uint8).reshape(num_envs, 2)
        self.info = np.frombuffer(raw["info"], dtype=np.float64).reshape(num_envs, sizes["info"])
        self.slots = np.frombuffer(raw["slots"], dtype=np.float64).reshape(num_envs, len(SLOT_INFO), sizes["slots"])


def _numeric_keys(detailed: bool) -> tuple[str, ...]:
    """The info entries that travel through the shared numeric buffer, in its column order."""
    keys = tuple(k for k in INFO_TYPES if k != "scenario")
    return keys + tuple(DETAIL_TYPES) if detailed else keys


def _allocate(ctx: Any, num_envs: int, sizes: dict[str, int], layout: ObsLayout) -> dict[str, Any]:
    raw = {"actions": ctx.RawArray("d", num_envs * 2), "rewards": ctx.RawArray("d", num_envs),
           "flags": ctx.RawArray("B", num_envs * 2), "info": ctx.RawArray("d", num_envs * sizes["info"]),
           "slots": ctx.RawArray("d", num_envs * len(SLOT_INFO) * sizes["slots"])}  # fmt: skip
    for key, (shape, dtype) in layout.items():
        raw["obs/" + key] = ctx.RawArray("B", num_envs * math.prod(shape) * np.dtype(dtype).itemsize)
    return raw


class _Share:
    """The copies of one process: steps them with next-step autoreset and writes their results to the buffers."""

    def __init__(self, env_id: str, kwargs: dict[str, Any], indices: Sequence[int], buffers: _Buffers,
                 detailed: bool) -> None:  # fmt: skip
        self.envs = [gym.make(env_id, **kwargs) for _ in indices]
        self.indices = list(indices)
        self.buffers = buffers
        self.autoreset = [False] * len(self.envs)
        self.numeric = _numeric_keys(detailed)
        self.keys = set(INFO_TYPES) | (set(DETAIL_TYPES) | set(SLOT_INFO) if detailed else set())
        self.detailed = detailed

    def reset(self, seeds: Sequence[int | None], options: dict[str, Any] | None) -> dict[int, str]:
        names = {}
        for k, (i, env) in enumerate(zip(self.indices, self.envs, strict=True)):
            obs, info = env.reset(seed=seeds[i], options=options)
            self._write(i, obs, 0.0, False, False, info)
            self.autoreset[k] = False
            names[i] = info["scenario"]
        return names

    def step(self) -> dict[int, str]:
        names = {}
        b = self.buffers
        for k, (i, env) in enumerate(zip(self.indices, self.envs, strict=True)):
            if self.autoreset[k]:
                obs, info = env.reset()
                self._write(i, obs, 0.0, False, False, info)
                self.autoreset[k] = False
                names[i] = info["scenario"]
            else:
                obs, reward, terminated, truncated, info = env.step(b.actions[i])
                self._write(i, obs, float(reward), bool(terminated), bool(truncated), info)
                self.autoreset[k] = bool(terminated or truncated)
        return names

    def _write(self, i: int, obs: dict[str, np.ndarray], reward: float, term: bool, trunc: bool, info: Any) -> None:
        b = self.buffers
        for key, values in b.obs.items():
            values[i] = obs[key]
        b.rewards[i] = reward
        b.flags[i] = (term, trunc)
        if set(info) != self.keys:
            raise EnvArgumentError(f"PushVectorEnv: info keys {sorted(info)} are not those of relopush envs")
        b.info[i] = [STOPS.index(info[key]) if key == "stop" else info[key] for key in self.numeric]
        if self.detailed:
            for j, key in enumerate(SLOT_INFO):
                b.slots[i, j] = info[key]

    def close(self) -> None:
        for env in self.envs:
            env.close()


#: Commands in a worker's command byte, and statuses in its status byte.
_STEP, _RESET, _CLOSE = 1, 2, 3
_OK, _NAMES, _ERROR, _GONE = 0, 1, 2, 3
#: How long a waiting process polls its semaphore before it sleeps on it, in seconds (the default ``spin_s``).
#: A step takes about 0.2 ms, and waking a process that sleeps costs tens of microseconds on a virtual machine
#: (its idle core has halted and is woken through the hypervisor): polling through the gap between two steps made
#: two copies 1.15x faster on the 2-core development machine (BENCHMARKS.md, Environment steps). 2 ms covers a
#: small policy's forward pass between steps.
SPIN_S = 0.002
#: How often a sleeping process checks that the other side is still alive, in seconds.
_CHECK_S = 0.1


def _acquire(sem: Any, spin_s: float, alive: Callable[[], bool]) -> bool:
    """Take ``sem``: poll it for ``spin_s`` seconds, then sleep on it.

    Returns False, without the semaphore, once ``alive()`` says that the other side has gone.
    """
    if spin_s > 0:
        end = time.perf_counter() + spin_s
        while not sem.acquire(False):
            if time.perf_counter() >= end:
                break
        else:
            return True
    while not sem.acquire(timeout=_CHECK_S):
        if not alive():
            return False
    return True


def _worker(env_id: str, kwargs: dict[str, Any], indices: list[int], raw: dict[str, Any], num_envs: int,
            sizes: dict[str, int], layout: ObsLayout, detailed: bool, link: tuple[Any, Any, Any, Any],
            spin_s: float) -> None:  # fmt: skip
    go, done, codes, conn = link
    parent = os.getppid()

    def reply(status: int, payload: Any = None) -> None:
        # Status first, then the semaphore, then the payload: a payload larger than the pipe's buffer cannot block
        # this process while the caller waits on the semaphore.
        codes[1] = status
        done.release()
        if status != _OK:
            conn.send(payload)

    share = None
    try:
        share = _Share(env_id, kwargs, indices, _Buffers(raw, num_envs, sizes, layout), detailed)
        reply(_OK)
    except Exception:  # the caller raises it
        reply(_ERROR, traceback.format_exc())
        conn.close()
        return
    try:
        while _acquire(go, spin_s, lambda: os.getppid() == parent):
            command = codes[0]
            if command == _CLOSE:
                break
            try:
                names = share.step() if command == _STEP else share.reset(*conn.recv())
            except Exception:  # a failed command goes back to the caller, who raises it; the copies stay
                reply(_ERROR, traceback.format_exc())
            else:
                reply(_NAMES if names else _OK, names)
    except (KeyboardInterrupt, EOFError, OSError):
        pass
    finally:
        share.close()
        conn.close()


class _Worker:
    """The caller's end of one worker process: its semaphores, command and status bytes, and pipe."""

    def __init__(self, ctx: Any, target_args: tuple[Any, ...], spin_s: float) -> None:
        self.go, self.done = ctx.Semaphore(0), ctx.Semaphore(0)
        self.codes = ctx.RawArray("B", 2)
        self.conn, child = ctx.Pipe()
        link = (self.go, self.done, self.codes, child)
        self.process = ctx.Process(target=_worker, args=(*target_args, link, spin_s), daemon=True)
        self.process.start()
        child.close()

    def send(self, command: int, args: Any = None) -> None:
        self.codes[0] = command
        self.go.release()
        if args is not None:  # after the semaphore, for the reason of the worker's reply
            # A worker that has died (killed) cannot take the arguments; receive() then reports it as gone.
            with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                self.conn.send(args)

    def receive(self, spin_s: float) -> tuple[int, Any]:
        """The worker's status and payload (scenario names, a traceback, or why it has gone)."""
        if not _acquire(self.done, spin_s, self.process.is_alive):
            return _GONE, f"worker process {self.process.pid} exited with code {self.process.exitcode}"
        status = self.codes[1]
        return status, (self.conn.recv() if status != _OK else None)

    def join(self) -> None:
        """Wait for the process to end after a close command (terminate it after 5 s)."""
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.terminate()
        self.conn.close()


def _is_push_env(env: gym.Env[Any, Any]) -> bool:
    """Whether an environment is a push environment: a (2,) Box action and a Dict observation with goals.

    The shared buffers hold exactly that (and its infos); ``relopush/Rearrange-v0`` chooses slots instead.
    """
    obs, action = env.observation_space, env.action_space
    return (
        isinstance(obs, gym.spaces.Dict)
        and {"achieved_goal", "desired_goal"} <= set(obs.spaces)
        and isinstance(action, gym.spaces.Box)
        and action.shape == (2,)
    )


class PushVectorEnv(gym.vector.VectorEnv[dict[str, np.ndarray], np.ndarray, np.ndarray]):
    """``num_envs`` copies of a relopush environment, stepped in this process and in worker processes.

    The copies are split into ``workers + 1`` contiguous shares; this process steps the first share while every
    worker process steps one of the others (module docstring). Results are those of
    ``gymnasium.vector.SyncVectorEnv`` of the same copies (next-step autoreset: the step after an episode's end
    resets that copy, with reward 0 and both flags false).

    Args:
        env_id: A relopush environment id (``relopush/Push-v0``, ``relopush/PushOne-v0``, the ``PushFew``
            presets).
        num_envs: Number of copies.
        workers: Worker processes (default: one fewer than the cores, at most ``num_envs - 1``; 0 steps every
            copy in this process).
        context: Multiprocessing start method (default: the platform's).
        spin_s: How long a process waiting for another polls before it sleeps, in seconds (default
            :data:`SPIN_S` when every process has a core of its own, else 0: polling only pays on a core nobody
            else needs). Pass 0 when the caller keeps every core busy between steps, e.g. multi-threaded gradient
            steps after each step.
        **kwargs: Keyword arguments of ``gymnasium.make`` for every copy (JSON-able, e.g. ``scenario="boss-8"``).

    Raises:
        ConfigError: ``num_envs`` out of range (1 to :data:`MAX_COPIES`), ``workers`` out of range, ``spin_s``
            outside 0-1 s, or an environment that is not a push environment (``relopush/Rearrange-v0``).
        RuntimeError: From ``step`` or ``reset``: a worker's error (with its traceback), or a worker process that
            has exited.

    Example:
        >>> envs = PushVectorEnv("relopush/Push-v0", num_envs=4, scenario="boss-8")
        >>> obs, infos = envs.reset(seed=0)
        >>> obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
    """

    def __init__(self, env_id: str = "relopush/Push-v0", num_envs: int = 2, workers: int | None = None,
                 context: str | None = None, spin_s: float | None = None, **kwargs: Any) -> None:  # fmt: skip
        check_range("PushVectorEnv", "num_envs", num_envs, 1, MAX_COPIES, integer=True)
        # The cores this process may run on (Linux); elsewhere the machine's.
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        if workers is None:
            workers = max(0, min(num_envs - 1, cores - 1))
        check_range("PushVectorEnv", "workers", workers, 0, num_envs - 1, integer=True)
        if spin_s is None:
            spin_s = SPIN_S if workers < cores else 0.0
        check_range("PushVectorEnv", "spin_s", spin_s, 0.0, 1.0)
        self._spin_s = float(spin_s)
        probe = gym.make(env_id, **kwargs)
        if not _is_push_env(probe):
            probe.close()
            raise ConfigError(
                f"PushVectorEnv: {env_id} is not a push environment (a Dict observation with goals and a (2,) "
                "action); step its copies with gymnasium.vector.AsyncVectorEnv"
            )
        self.num_envs = num_envs
        self.single_observation_space = probe.observation_space
        self.single_action_space = probe.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = {**probe.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.spec = probe.spec
        self.render_mode = None
        config = getattr(probe.unwrapped, "config", None)
        detailed = bool(getattr(config, "detailed_info", False))
        probe.close()
        layout = observation_layout(self.single_observation_space)
        self._numeric = _numeric_keys(detailed)
        self._detailed = detailed
        sizes = {"info": len(self._numeric), "slots": int(getattr(config, "max_boxes", 0)) if detailed else 0}
        ctx: Any = mp.get_context(context)
        raw = _allocate(ctx, num_envs, sizes, layout)
        self._buffers = _Buffers(raw, num_envs, sizes, layout)
        shares = np.array_split(np.arange(num_envs), workers + 1)
        self._workers: list[_Worker] = []
        self._own: _Share | None = None
        self._names = [""] * num_envs
        self._closed = False
        for indices in shares[1:]:
            args = (env_id, kwargs, indices.tolist(), raw, num_envs, sizes, layout, detailed)
            self._workers.append(_Worker(ctx, args, self._spin_s))
        try:
            self._own = _Share(env_id, kwargs, shares[0].tolist(), self._buffers, detailed)
            self._collect()  # every worker has made its copies
        except BaseException:
            self.close_extras()
            raise

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset every copy (copy ``i`` gets ``seed + i`` for an integer seed)."""
        own = self._share()
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise EnvArgumentError(f"PushVectorEnv.reset: {len(seeds)} seeds for {self.num_envs} copies")
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seeds[0])
        for worker in self._workers:
            worker.send(_RESET, (seeds, options))
        self._run_own(own.reset, seeds, options)
        return self._observations(), self._infos()

    def step(
        self, actions: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every copy with its row of ``actions`` ``(num_envs, 2)``."""
        own = self._share()
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise EnvArgumentError(f"PushVectorEnv.step: actions must have shape ({self.num_envs}, 2), got {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        if len(bad):
            raise EnvArgumentError(f"PushVectorEnv.step: the action of copy {int(bad[0])} is not finite: {a[bad[0]]}")
        self._buffers.actions[:] = a
        for worker in self._workers:
            worker.send(_STEP)
        self._run_own(own.step)
        b = self._buffers
        return (
            self._observations(),
            b.rewards.copy(),
            b.flags[:, 0].astype(bool),
            b.flags[:, 1].astype(bool),
            self._infos(),
        )

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the worker processes and close every copy."""
        if self._closed:
            return
        self._closed = True
        for worker in self._workers:
            with contextlib.suppress(BrokenPipeError, OSError):
                worker.send(_CLOSE)
        for worker in self._workers:
            worker.join()
        if self._own is not None:
            self._own.close()

    # ------------------------------------------------------------------ internals

    def _share(self) -> _Share:
        if self._closed or self._own is None:
            raise gym.error.ClosedEnvironmentError("PushVectorEnv: the environment is closed")
        return self._own

    def _run_own(self, method: Any, *args: Any) -> None:
        """Run this process's share while the workers run theirs; their replies are read even if it fails."""
        try:
            names = method(*args)
        except BaseException:
            self._collect(raise_errors=False)
            raise
        self._names_from(names)
        self._collect()

    def _collect(self, raise_errors: bool = True) -> None:
        """Wait for every worker's reply; raise a worker's error."""
        errors = []
        for worker in self._workers:
            status, payload = worker.receive(self._spin_s)
            if status == _NAMES:
                self._names_from(payload)
            elif status in (_ERROR, _GONE):
                errors.append(payload)
        if errors and raise_errors:
            raise RuntimeError("PushVectorEnv: a worker failed:\n" + "\n".join(errors))

    def _names_from(self, names: dict[int, str]) -> None:
        for i, name in names.items():
            self._names[i] = name

    def _observations(self) -> dict[str, np.ndarray]:
        return {key: values.copy() for key, values in self._buffers.obs.items()}

    def _infos(self) -> dict[str, Any]:
        values = self._buffers.info
        every = np.ones(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for j, key in enumerate(self._numeric):
            column = values[:, j]
            kind = INFO_TYPES.get(key) or DETAIL_TYPES[key]
            infos[key] = np.array([STOPS[int(v)] for v in column], dtype=object) if kind is str else column.astype(kind)
            infos["_" + key] = every.copy()
        if self._detailed:
            for j, key in enumerate(SLOT_INFO):
                infos[key] = self._buffers.slots[:, j].copy()
                infos["_" + key] = every.copy()
        infos["scenario"] = np.array(self._names, dtype=object)
        infos["_scenario"] = every.copy()
        return infos


@dataclass(frozen=True)
class VectorEntryPoint:
    """The ``vector_entry_point`` of one registered id (``relopush_env.ENVIRONMENTS``): a :class:`PushVectorEnv`.

    ``gymnasium.make_vec(env_id, num_envs)`` calls it with the id's registered keyword arguments, the time limit
    (``max_episode_steps``) and the caller's keyword arguments, which may include those of :class:`PushVectorEnv`
    (``workers``, ``context``, ``spin_s``).

    Attributes:
        env_id: The id whose copies the vector environment steps.
    """

    env_id: str

    def __call__(self, num_envs: int = 1, **kwargs: Any) -> PushVectorEnv:
        """``num_envs`` copies of :attr:`env_id` in a :class:`PushVectorEnv`."""
        return PushVectorEnv(self.env_id, num_envs, **kwargs)


make_push = VectorEntryPoint("relopush/Push-v0")
make_push_one = VectorEntryPoint("relopush/PushOne-v0")
make_push_few = VectorEntryPoint("relopush/PushFew-v0")
make_push_few_dense = VectorEntryPoint("relopush/PushFewDense-v0")
make_push_few_curriculum = VectorEntryPoint("relopush/PushFewCurriculum-v0")
