"""Expert demonstrations as Minari datasets (DESIGN 6b): the planner-driven expert recorded step by step.

Each episode is one reset of ``relopush/Push-v0`` (a scenario of a suite) or ``relopush/PushOne-v0`` (the
environment's own random placement of a seed), driven by :class:`agents.control.expert.ExpertPolicy` along a
planner plan until the episode terminates, truncates, or the expert's execution ends. Every step is kept exactly as
``step`` returned it:

* ``observations``: the Dict observation, one entry more than actions (the reset's first), whatever the
  environment's ``obs_type`` makes it (``env_kwargs={"obs_type": "pixels"}``: ``(T + 1, H, W, 3)`` uint8 images
  beside the goals);
* ``actions`` float32 ``(T, 2)``, ``rewards``, ``terminations``, ``truncations``;
* ``infos``, fixed-shape arrays of ``T + 1`` entries aligned with the observations (Minari's convention: entry 0
  belongs to the reset): ``is_success`` (the environment's flag), and what the action that led to the
  observation was for: ``plan`` (0: the episode's plan, k: the k-th replan), ``step`` (its plan step index) and
  ``role`` (an index into :data:`ROLES`); all three are -1 at entry 0.

Per episode the dataset also keeps the reset (``seed``; ``options`` = ``{"scenario": TARGET}`` for Push-v0, a
target string naming the instance; none for PushOne, whose placement comes from the seed), and in its episode
metadata the instance name, the scenario and the plan (JSON strings; DESIGN section 3), the scenario the planner
was given (PushOne: the episode's with the goal orientation of the easiest push), and the outcome. Replaying the
actions from that reset in ``dataset.recover_environment()`` reproduces every observation bit for bit.

**PushOne** (:class:`PushOneExpertConfig`): the goal is a position, so the planner gets the goal orientation of the
shortest direct push (:func:`easiest_goal_yaw`), a transit search tuned for short manoeuvres and a tracker with
brisk speed ramps, so that the expert finishes within the 50-step limit (docs/guide/demonstrations.rst has its
success rate). Training seeds start at 0; seeds from :data:`EVAL_SEEDS_FROM` on are evaluation seeds
(``agents.learning.rl`` evaluates from 1,000,000 and 2,000,000) and are refused.

**Atomic and resumable** (``relopush demos``, :mod:`scripts.demos`): every finished episode is written to
``DIR/episodes/`` (an ``.npz`` of its arrays and a ``.json`` of its metadata, atomically) and listed in
``DIR/index.csv``; a rerun skips what is there. Only when every episode of the run is recorded is the Minari
dataset built (:func:`build_dataset`), in a temporary folder then renamed to ``DIR/minari`` (the
``MINARI_DATASETS_PATH`` of :func:`load_demos`), so an interrupted run never leaves a half-written dataset.
Storage: Minari's HDF5 format (``h5py``, the ``rl`` extra); Minari's ``DataCollector`` is not used (it needs
jax): the episodes go in as ``EpisodeBuffer`` objects through ``minari.create_dataset_from_buffers`` with the
environment's registered spec, images as raw arrays (Minari's default JPEG encoding is lossy).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import time
import warnings
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.control.execution import ExpertConfig, Role, load_expert_config
from planner.config import PlannerConfig
from planner.motion.dubins import shortest_length
from planner.motion.push_pose import contact_pose
from planner.motion.transit import TransitConfig
from planner.plans import Plan
from relopush_env.config import check_range, config_digest, load_config
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.files import atomic_write_bytes, atomic_write_text, replaced_folder
from relopush_env.geometry import HALF_PI, Pose, outside_depth, wrap_angle
from relopush_env.scenario import Goal, Scenario, load_suites

#: What an action was for, by the code stored in ``infos["role"]``.
ROLES: tuple[Role, ...] = ("transit", "delivery", "prerelocation", "relocation", "retreat", "return", "settle")
#: The code of "no action" (the reset's entry of ``plan``, ``step`` and ``role``).
NO_ACTION = -1
#: Environments demonstrations are recorded in.
DEMO_ENVS = ("relopush/Push-v0", "relopush/PushOne-v0")
#: Seeds of PushOne episodes from here on are kept for evaluation (agents.learning.rl evaluates from 1,000,000).
EVAL_SEEDS_FROM = 1_000_000
#: Namespace of the dataset ids.
NAMESPACE = "relopush"
#: Folder of ``DIR`` holding the Minari datasets (their ``MINARI_DATASETS_PATH``).
MINARI_DIR = "minari"
#: Version of the episode file format.
EPISODE_VERSION = 1


# --------------------------------------------------------------------------------------------------- PushOne


@dataclass(frozen=True)
class PushOneExpertConfig:
    """How the planner-driven expert solves ``relopush/PushOne-v0`` (``configs/agents/push_one_expert.yaml``).

    Attributes:
        planner: Planner of the episode's plan (a name of DESIGN 5.8 or a YAML file).
        time_limit_s: Planning budget of the plan, seconds.
        yaw_samples: Goal orientations scored, evenly over the box symmetry, for the shortest push.
        yaw_tries: Orientations given to the planner at most, easiest first, until it finds a plan.
        transit: Transit planner settings of the plan (they replace the planner's).
        expert: Expert settings (tracking, drift checks, replanning).
    """

    planner: str = "boss"
    time_limit_s: float = 10.0
    yaw_samples: int = 90
    yaw_tries: int = 4
    transit: TransitConfig = field(default_factory=TransitConfig)
    expert: ExpertConfig = field(default_factory=ExpertConfig)

    def __post_init__(self) -> None:
        check_range("push_one_expert", "time_limit_s", self.time_limit_s, 0.0, open_low=True)
        check_range("push_one_expert", "yaw_samples", self.yaw_samples, 1, integer=True)
        check_range("push_one_expert", "yaw_tries", self.yaw_tries, 1, integer=True)


def load_push_one_expert_config(name_or_path: str | Path = "push_one_expert", **overrides: Any) -> PushOneExpertConfig:
    """Load a :class:`PushOneExpertConfig` from ``configs/agents/<name>.yaml`` or a YAML file.

    Raises:
        ConfigError: Missing file, unknown key, or a bad value (named).
    """
    return load_config(PushOneExpertConfig, "agents", name_or_path, **overrides)


def goal_yaws(scenario: Scenario, samples: int = 90) -> list[float]:
    """Goal orientations (radians) of a one-box scenario, easiest push first (:func:`easiest_goal_yaw`).

    Each of ``samples`` orientations over the box symmetry is scored by its shortest Dubins push at ``r_push``
    from the contact pose of the face the robot stands behind (the side whose push heading is closest to its
    heading) to a robot pose that leaves the box at the goal with that orientation, over the faces the robot may
    end on (DESIGN section 2: the box turns with the robot, so its final heading is the robot's minus the side's
    quarter turns). Orientations whose every such end pose puts the robot's footprint outside the workspace come
    last (the planner would refuse them). Ties keep the lower orientation.

    Raises:
        ScenarioError: The scenario has not exactly one box.
    """
    from relopush_env.errors import ScenarioError

    if len(scenario.objects) != 1:
        raise ScenarioError(
            f"{scenario.name}: the easiest goal orientation is for one box, not {len(scenario.objects)}"
        )
    spec = scenario.robot_spec
    box = np.asarray(scenario.objects[0].pose, dtype=float)
    goal = np.asarray(scenario.goals[0].pose, dtype=float)
    robot = np.asarray(scenario.robot.pose, dtype=float)
    symmetry = scenario.objects[0].symmetry
    side = int(np.argmin(np.abs(wrap_angle(box[2] + np.arange(4) * HALF_PI - robot[2]))))
    offset = spec.contact_offset(0.5 * scenario.objects[0].size[side % 2])
    start = contact_pose(box, side, offset)
    yaws = np.arange(samples) * (symmetry / samples)
    # Final robot headings that leave the box at each orientation, for every face it may end on.
    faces = np.arange(round(2.0 * math.pi / symmetry))[None, :] * symmetry
    headings = yaws[:, None] + side * HALF_PI + faces
    ends = np.stack([goal[0] - offset * np.cos(headings), goal[1] - offset * np.sin(headings), headings], axis=-1)
    lengths = shortest_length(start, ends, spec.r_push)
    inside = outside_depth(spec.footprint.corners(ends), scenario.workspace.bounds) <= 0.0
    best = np.where(inside, lengths, np.inf).min(axis=1)
    order = np.lexsort((np.arange(samples), lengths.min(axis=1), best))
    return [float(wrap_angle(yaws[i])) for i in order]


def easiest_goal_yaw(scenario: Scenario, samples: int = 90) -> float:
    """The goal orientation (radians) of the shortest direct push of a one-box scenario's box (:func:`goal_yaws`)."""
    return goal_yaws(scenario, samples)[0]


def push_one_planning_scenario(scenario: Scenario, yaw: float) -> Scenario:
    """The one-box scenario with goal orientation ``yaw`` (radians): what the planner gets for PushOne."""
    goal = scenario.goals[0]
    return replace(scenario, goals=(Goal(goal.object, Pose(goal.pose[0], goal.pose[1], yaw)),))


# --------------------------------------------------------------------------------------------------- episodes


@dataclass(frozen=True)
class DemoTask:
    """One episode to record.

    Attributes:
        key: File stem of the episode (``DIR/episodes/<key>.npz``) and its row key.
        env_id: The environment.
        env_kwargs: Keyword arguments of ``gymnasium.make`` (JSON-able).
        seed: Seed of the reset.
        target: The reset's ``options["scenario"]`` (Push-v0), or ``None`` (PushOne: the seed's placement).
        instance: Name of the instance.
        scenario_digest: Digest of the scenario (Push-v0), or ``""``.
        expert: Expert settings.
        planner: Planner of the episode's plan.
        time_limit_s: Its planning budget, seconds (``None``: the planner's).
        push_one: PushOne settings (PushOne only).
    """

    key: str
    env_id: str
    env_kwargs: Mapping[str, Any]
    seed: int
    target: str | None
    instance: str
    scenario_digest: str
    expert: ExpertConfig
    planner: str
    time_limit_s: float | None
    push_one: PushOneExpertConfig | None = None

    @property
    def options(self) -> dict[str, Any] | None:
        """The reset's options."""
        return {"scenario": self.target} if self.target is not None else None

    def digest(self) -> str:
        """What makes the episode: environment, reset, scenario content, expert and planner settings.

        The planner by its configuration's content (an edited planner file records other episodes), as the expert's
        and the PushOne settings.
        """
        from planner.registry import resolve_planner

        content = {
            "version": EPISODE_VERSION,
            "env_id": self.env_id,
            "env_kwargs": dict(self.env_kwargs),
            "seed": self.seed,
            "target": self.target,
            "scenario": self.scenario_digest,
            "expert": config_digest(self.expert),
            "planner": self.planner,
            "planner_config": config_digest(resolve_planner(self.planner, self.time_limit_s)),
            "time_limit_s": self.time_limit_s,
            "push_one": config_digest(self.push_one) if self.push_one is not None else None,
        }
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Episode:
    """A recorded episode (see the module docstring for the arrays).

    Attributes:
        observations: Per observation key, ``(T + 1, ...)`` of the observation's dtype (float32 vectors, uint8
            images).
        actions: ``(T, 2)`` float32.
        rewards: ``(T,)`` float64.
        terminations: ``(T,)`` bool.
        truncations: ``(T,)`` bool.
        infos: ``is_success`` (bool), ``plan``, ``step``, ``role`` (int32), each ``(T + 1,)``.
        meta: JSON-able metadata: seed, options, instance, scenario, planning scenario, plan, outcome.
    """

    observations: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: dict[str, np.ndarray]
    meta: dict[str, Any]

    @property
    def n_steps(self) -> int:
        """Number of actions."""
        return len(self.actions)

    @property
    def success(self) -> bool:
        """Whether the last step reported ``is_success``."""
        return bool(self.infos["is_success"][-1])


@dataclass(frozen=True)
class EpisodeResult:
    """What a worker returns: the episode, or why there is none, and the planning time."""

    episode: Episode | None
    reason: str
    planning_time_s: float


def make_demo_env(env_id: str, env_kwargs: Mapping[str, Any]) -> gym.Env[Any, Any]:
    """The environment of a demonstration task (``gymnasium.make`` with its registered spec)."""
    import relopush_env  # noqa: F401  (registers the environments)

    return gym.make(env_id, **dict(env_kwargs))


def task_env_kwargs(env_id: str, base: Mapping[str, Any], extra: Mapping[str, Any] | None) -> dict[str, Any]:
    """The keyword arguments of a task's environment: the tasks' own and the caller's, checked.

    ``base`` holds the tasks' own (``scenario`` and ``max_boxes`` for Push-v0), ``extra`` the caller's (e.g.
    ``{"obs_type": "pixels"}``); the environment is made once with them before any episode is recorded.

    Raises:
        ConfigError: A key of ``base`` in ``extra``, a value that is not JSON-able, or a key or value the
            environment refuses (named).
    """
    extra = dict(extra or {})
    taken = sorted(set(extra) & set(base))
    if taken:
        raise ConfigError(f"demonstrations: env_kwargs {taken} are set by the tasks of {env_id}; leave them out")
    try:
        json.dumps(extra)
    except (TypeError, ValueError):
        raise ConfigError(f"demonstrations: env_kwargs must be JSON-able, got {extra!r}") from None
    kwargs = {**base, **extra}
    if extra:
        make_demo_env(env_id, kwargs).close()
    return kwargs


def _plan(task: DemoTask, scenario: Scenario) -> tuple[Scenario, Plan]:
    """The scenario the planner is given, and its plan."""
    from planner.registry import plan as run_planner
    from planner.registry import resolve_planner

    if task.push_one is not None:
        cfg = task.push_one
        planner = _with_transit(resolve_planner(cfg.planner, cfg.time_limit_s), cfg.transit)
        # The easiest orientations first; the next one when the planner finds no way (a goal by a wall).
        tried: list[tuple[Scenario, Plan]] = []
        for yaw in goal_yaws(scenario, cfg.yaw_samples)[: cfg.yaw_tries]:
            target = push_one_planning_scenario(scenario, yaw)
            tried.append((target, run_planner(target, planner)))
            if tried[-1][1].success:
                break
        return tried[-1]
    return scenario, run_planner(scenario, task.planner, task.time_limit_s)


def _with_transit(config: PlannerConfig, transit: TransitConfig) -> PlannerConfig:
    """``config`` with other transit settings (PushOne's short manoeuvres).

    Raises:
        ConfigError: A planner without transit settings.
    """
    if "transit" not in {f.name for f in fields(config)}:
        raise ConfigError(f"planner {config.name!r} has no transit settings (algorithm: {config.algorithm})")
    changes: dict[str, Any] = {"transit": transit}  # a field of the algorithm's own configuration class
    return replace(config, **changes)


def record_episode(task: DemoTask) -> EpisodeResult:
    """Plan and record one episode of the expert (a worker's task; it writes nothing).

    Raises:
        RelopushError: The environment is not a push environment.
    """
    from agents.control.expert import ExpertPolicy

    env = make_demo_env(task.env_id, task.env_kwargs)
    try:
        obs, info = env.reset(seed=task.seed, options=task.options)
        scenario = env.unwrapped.scenario  # type: ignore[attr-defined]
        t0 = time.perf_counter()
        planning, plan = _plan(task, scenario)
        planning_time = time.perf_counter() - t0
        if not plan.success:
            return EpisodeResult(None, f"planning failed: {plan.reason}", planning_time)
        expert = ExpertPolicy(env, task.expert, plan=plan)
        observations = [obs]
        actions: list[np.ndarray] = []
        rewards: list[float] = []
        terminations: list[bool] = []
        truncations: list[bool] = []
        success = [bool(info["is_success"])]
        labels = [(NO_ACTION, NO_ACTION, NO_ACTION)]
        while True:
            action = expert.act(obs)
            command = expert.command
            if expert.finished or command is None:
                break
            obs, reward, terminated, truncated, info = env.step(action)
            observations.append(obs)
            actions.append(np.asarray(action, dtype=np.float32))
            rewards.append(float(reward))
            terminations.append(bool(terminated))
            truncations.append(bool(truncated))
            success.append(bool(info["is_success"]))
            labels.append((command.plan, command.step, ROLES.index(command.role)))
            if terminated or truncated:
                break
        report = expert.finish()
    finally:
        env.close()
    label = np.asarray(labels, dtype=np.int32).reshape(-1, 3)
    episode = Episode(
        observations={k: np.stack([o[k] for o in observations]) for k in observations[0]},
        actions=np.stack(actions) if actions else np.zeros((0, 2), dtype=np.float32),
        rewards=np.asarray(rewards, dtype=np.float64),
        terminations=np.asarray(terminations, dtype=bool),
        truncations=np.asarray(truncations, dtype=bool),
        infos={
            "is_success": np.asarray(success, dtype=bool),
            "plan": label[:, 0],
            "step": label[:, 1],
            "role": label[:, 2],
        },
        meta={
            "version": EPISODE_VERSION,
            "key": task.key,
            "instance": task.instance,
            "env_id": task.env_id,
            "env_kwargs": dict(task.env_kwargs),
            "seed": task.seed,
            "options": task.options,
            "scenario": scenario.to_dict(),
            "planning_scenario": planning.to_dict(),
            "plan": plan.to_dict(),
            "success": bool(success[-1]),
            "end": report.end,
            "reason": report.reason,
            "n_replans": len(report.replans),
            "planning_time_s": planning_time,
            "task_digest": task.digest(),
        },
    )
    return EpisodeResult(episode, "", planning_time)


def episode_files(folder: Path, key: str) -> tuple[Path, Path]:
    """The array file and the metadata file of an episode."""
    return folder / f"{key}.npz", folder / f"{key}.json"


def save_episode(folder: Path, episode: Episode) -> None:
    """Write an episode's arrays (``.npz``) and then its metadata (``.json``), each atomically."""
    arrays = {f"observations/{k}": v for k, v in episode.observations.items()}
    arrays |= {f"infos/{k}": v for k, v in episode.infos.items()}
    arrays |= {"actions": episode.actions, "rewards": episode.rewards, "terminations": episode.terminations,
               "truncations": episode.truncations}  # fmt: skip
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    npz, meta = episode_files(folder, str(episode.meta["key"]))
    atomic_write_bytes(npz, buf.getvalue())
    atomic_write_text(meta, json.dumps(episode.meta) + "\n")


def load_episode(folder: Path, key: str) -> Episode:
    """Read an episode written by :func:`save_episode`.

    Raises:
        RelopushError: A missing or unreadable file.
    """
    npz, meta_path = episode_files(folder, key)
    for path in (meta_path, npz):
        try:
            if path == meta_path:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
            else:
                with np.load(npz) as data:
                    arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # JSON and UTF-8 errors are ValueErrors
            raise RelopushError(
                f"{path}: cannot read the episode ({exc}); delete it and rerun to record it again"
            ) from None
    if not isinstance(meta, dict):
        raise RelopushError(f"{meta_path}: cannot read the episode (not a JSON object); delete it and rerun")
    return Episode(
        observations={k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("observations/")},
        actions=arrays["actions"],
        rewards=arrays["rewards"],
        terminations=arrays["terminations"],
        truncations=arrays["truncations"],
        infos={k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("infos/")},
        meta=meta,
    )


# --------------------------------------------------------------------------------------------------- tasks


def _file_key(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def reset_target(scenario: Scenario, suite: str) -> str:
    """A target string that loads exactly this scenario again (the reset option of its episode).

    A family instance is named by its target (``boss-8#3``, ``gen-train#12``); a scenario of a file by the file's
    absolute path (with the instance number of a legacy ``.txt`` file).

    Raises:
        RelopushError: No target found that loads the same scenario.
    """
    from relopush_env.scenario import load_scenarios

    base = suite.split("#", 1)[0]
    candidates = [scenario.name]
    if Path(base).suffix.lower() in (".json", ".yaml", ".yml", ".txt"):
        path = str(Path(base).resolve())
        number = scenario.name.rsplit("#", 1)[1] if "#" in scenario.name else ""
        candidates.append(f"{path}#{number}" if number else path)
    for target in candidates:
        try:
            found = load_scenarios(target)
        except RelopushError:
            continue
        if len(found) == 1 and found[0].digest() == scenario.digest():
            return target
    raise RelopushError(f"{suite}: no target loads scenario {scenario.name!r} again (tried {', '.join(candidates)})")


def push_tasks(
    suites: Sequence[str],
    limit: int | None = None,
    expert: ExpertConfig | None = None,
    time_limit_s: float | None = None,
    max_boxes: int | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> list[DemoTask]:
    """Tasks of ``relopush/Push-v0``: one episode per instance of the suites (seed 0; the scenario by target).

    The environment holds the largest room of the suites (``max_boxes`` at least 16, the environment's default),
    so that every episode has the same observation space. ``env_kwargs`` are further keyword arguments of the
    environment (``obs_type`` and the like; ``scenario`` and ``max_boxes`` are the tasks').

    Raises:
        RelopushError: An unknown suite, an empty selection, two scenarios of one name or of one episode file
            (names that differ only in characters a file name cannot hold), ``max_boxes`` too small, or
            ``env_kwargs`` the environment refuses.
    """
    cfg = expert or load_expert_config()
    picked = [(m.scenario, reset_target(m.scenario, m.suite)) for m in load_suites(suites, limit)]
    named: dict[str, str] = {}
    for sc, _ in picked:
        other = named.setdefault(_file_key(sc.name), sc.name)
        if other != sc.name:
            raise RelopushError(
                f"scenarios {other!r} and {sc.name!r} would record one episode ({_file_key(sc.name)}); rename one"
            )
    most = max(len(sc.objects) for sc, _ in picked)
    boxes = max(16, most) if max_boxes is None else max_boxes
    if boxes < most:
        raise RelopushError(f"max_boxes {boxes} is too small for the suites' largest room ({most} boxes)")
    kwargs = task_env_kwargs("relopush/Push-v0", {"scenario": None, "max_boxes": boxes}, env_kwargs)
    return [
        DemoTask(
            _file_key(sc.name),
            "relopush/Push-v0",
            kwargs,
            0,
            target,
            sc.name,
            sc.digest(),
            cfg,
            cfg.planner,
            time_limit_s,
        )
        for sc, target in picked
    ]


def push_one_tasks(
    episodes: int,
    first_seed: int = 0,
    config: PushOneExpertConfig | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> list[DemoTask]:
    """Tasks of ``relopush/PushOne-v0``: episodes on seeds ``first_seed, first_seed + 1, ...``.

    ``env_kwargs`` are keyword arguments of the environment (e.g. ``{"obs_type": "pixels"}``).

    Raises:
        RelopushError: No episode, seeds reaching the evaluation seeds (:data:`EVAL_SEEDS_FROM`), or ``env_kwargs``
            the environment refuses.
    """
    if episodes < 1:
        raise RelopushError(f"episodes must be >= 1, got {episodes}")
    if first_seed < 0:
        raise RelopushError(f"seeds must be >= 0, got {first_seed}")
    last = first_seed + episodes - 1
    if last >= EVAL_SEEDS_FROM:
        raise RelopushError(
            f"seeds {first_seed}..{last}: seeds from {EVAL_SEEDS_FROM:,} on are kept for evaluation; record "
            "demonstrations from lower seeds"
        )
    cfg = config or load_push_one_expert_config()
    kwargs = task_env_kwargs("relopush/PushOne-v0", {}, env_kwargs)
    return [
        DemoTask(
            f"seed-{seed:07d}",
            "relopush/PushOne-v0",
            kwargs,
            seed,
            None,
            f"push-one@{seed}",
            "",
            cfg.expert,
            cfg.planner,
            cfg.time_limit_s,
            cfg,
        )
        for seed in range(first_seed, last + 1)
    ]


# --------------------------------------------------------------------------------------------------- runs


def default_dataset_id(env_id: str) -> str:
    """``relopush/<env>-expert-v0``: ``relopush/push-expert-v0``, ``relopush/push-one-expert-v0``."""
    name = env_id.split("/", 1)[-1].rsplit("-v", 1)[0]
    slug = "".join("-" + c.lower() if c.isupper() and i else c.lower() for i, c in enumerate(name))
    return f"{NAMESPACE}/{slug}-expert-v0"


def check_dataset_id(dataset_id: str) -> str:
    """The id, if Minari accepts it and it has a namespace and a version (``namespace/name-vN``).

    Raises:
        RelopushError: Naming the id and the expected form.
    """
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        namespace, _, version = parse_dataset_id(dataset_id)
    except (ValueError, TypeError):
        namespace, version = None, None
    if namespace is None or version is None or "/" in namespace:
        raise RelopushError(f"dataset id {dataset_id!r}: expected namespace/name-vN, e.g. {NAMESPACE}/my-demos-v0")
    return dataset_id


# --------------------------------------------------------------------------------------------------- Minari


@contextlib.contextmanager
def datasets_path(path: str | Path) -> Iterator[Path]:
    """Point Minari at ``path`` (``MINARI_DATASETS_PATH``) for the ``with`` block, then restore the variable.

    Minari reads the variable at every call, and never writes under ``~/.minari`` while it points elsewhere.
    """
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(path).resolve())
    try:
        yield Path(path)
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


#: Episodes handed to Minari at a time while building (bounds the memory of large Push-v0 episodes).
_BUILD_CHUNK = 32


def _buffer(episode_id: int, episode: Episode) -> Any:
    from minari.data_collector import EpisodeBuffer

    meta = episode.meta
    return EpisodeBuffer(
        id=episode_id,
        seed=int(meta["seed"]),
        options=meta["options"],
        observations=episode.observations,
        actions=episode.actions,
        rewards=episode.rewards,
        terminations=episode.terminations,
        truncations=episode.truncations,
        infos=episode.infos,
    )


def _episode_metadata(episode: Episode) -> dict[str, Any]:
    """Per-episode metadata beyond the reset (JSON strings for the structured parts)."""
    meta = episode.meta
    return {
        "instance": str(meta["instance"]),
        "scenario": json.dumps(meta["scenario"]),
        "planning_scenario": json.dumps(meta["planning_scenario"]),
        "plan": json.dumps(meta["plan"]),
        "success": bool(meta["success"]),
        "end": str(meta["end"]),
        "n_replans": int(meta["n_replans"]),
    }


def build_dataset(
    out_dir: Path, dataset_id: str, env_id: str, env_kwargs: Mapping[str, Any], keys: Sequence[str]
) -> Path:
    """Build the Minari dataset of the recorded episodes ``keys`` and put it in place as ``DIR/minari``.

    The dataset is written into a temporary folder of ``out_dir`` and renamed into place when complete
    (:func:`relopush_env.files.replaced_folder`: an existing ``DIR/minari`` is replaced as a whole, a symbolic link
    there is refused).

    Returns:
        The dataset's folder (``DIR/minari/<namespace>/<name>-vN``).
    """
    import minari

    folder = out_dir / "episodes"
    final = out_dir / MINARI_DIR
    with replaced_folder(final) as build, datasets_path(build):
        env = make_demo_env(env_id, env_kwargs)
        try:
            dataset = None
            for lo in range(0, len(keys), _BUILD_CHUNK):
                episodes = [load_episode(folder, k) for k in keys[lo : lo + _BUILD_CHUNK]]
                buffers = [_buffer(lo + i, ep) for i, ep in enumerate(episodes)]
                if dataset is None:
                    with warnings.catch_warnings():
                        # No e-mail address to publish: the dataset names its package and module instead.
                        warnings.filterwarnings("ignore", message="`author_email` is set to None")
                        dataset = minari.create_dataset_from_buffers(
                            dataset_id,
                            buffers,
                            env=env,
                            eval_env=env,
                            algorithm_name="relopush expert: planner plans tracked in physics (agents.control.expert)",
                            author="relopush",
                            code_permalink="agents/demos.py of the relopush package",
                            description=_description(env_id),
                            data_format="hdf5",
                            # Minari stores image observations (uint8 Box, 32 px or more) as JPEG by default:
                            # lossy, so replays would not reproduce them bit for bit. Raw arrays instead.
                            jpeg_encoding=False,
                        )
                else:
                    dataset.update_dataset_from_buffer(buffers)
                dataset.storage.update_episode_metadata(
                    [_episode_metadata(ep) for ep in episodes], range(lo, lo + len(episodes))
                )
        finally:
            env.close()
    return final.joinpath(*dataset_id.split("/"))


def _description(env_id: str) -> str:
    return (
        f"Expert demonstrations of {env_id} by relopush's planner-driven expert. infos (T + 1 entries, entry 0 for "
        "the reset): is_success; plan, step and role of the action that led to the observation (-1 at the reset; "
        f"roles: {', '.join(f'{i} {r}' for i, r in enumerate(ROLES))}). Episode metadata: instance, scenario, "
        "planning_scenario and plan (JSON), success, end, n_replans."
    )


def find_dataset(out_dir: str | Path) -> tuple[Path, str]:
    """The Minari folder of a demonstrations folder and the id of the dataset in it.

    Raises:
        RelopushError: No dataset there (the run did not finish), or several.
    """
    root = Path(out_dir) / MINARI_DIR
    found = sorted(p.parent.parent for p in root.glob("*/*/data/metadata.json")) if root.is_dir() else []
    if not found:
        raise RelopushError(f"{out_dir}: no demonstrations dataset (run 'relopush demos --out {out_dir}' to the end)")
    if len(found) > 1:
        raise RelopushError(f"{out_dir}: several datasets in {root}: {', '.join(p.name for p in found)}")
    return root, "/".join(found[0].relative_to(root).parts)


def load_demos(out_dir: str | Path) -> Any:
    """The Minari dataset of a demonstrations folder (``relopush demos --out DIR``).

    Same as ``minari.load_dataset(dataset_id)`` with ``MINARI_DATASETS_PATH=DIR/minari``.

    Raises:
        RelopushError: No dataset there, or one whose files cannot be read (:func:`dataset_errors`).
    """
    import minari

    root, dataset_id = find_dataset(out_dir)
    with datasets_path(root), dataset_errors(out_dir):
        return minari.load_dataset(dataset_id)


@contextlib.contextmanager
def dataset_errors(out_dir: str | Path) -> Iterator[None]:
    """Turn a dataset file that cannot be read, in the ``with`` block, into one line naming it.

    Minari reads ``metadata.json`` when the dataset is loaded and the HDF5 file of the episodes when they are read
    (``iterate_episodes``): a corrupt file of either is a :class:`RelopushError` naming the file.
    """
    root, dataset_id = find_dataset(out_dir)
    data = root.joinpath(*dataset_id.split("/"), "data")
    try:
        yield
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RelopushError(f"{data / 'metadata.json'}: unreadable dataset metadata: {exc}; record it again") from None
    except (OSError, KeyError, ValueError) as exc:
        hdf5 = sorted(data.glob("*.hdf5"))
        where = hdf5[0] if hdf5 else data
        raise RelopushError(f"{where}: unreadable dataset: {type(exc).__name__}: {exc}; record it again") from None


def episode_metadata(dataset: Any, episode_id: int) -> dict[str, Any]:
    """The metadata of one episode of a demonstrations dataset, with the JSON parts parsed.

    Keys: ``seed``, ``options`` (absent for PushOne), ``instance``, ``scenario``, ``planning_scenario``, ``plan``
    (mappings of DESIGN section 3), ``success``, ``end``, ``n_replans``, ``total_steps``.
    """
    meta = dict(next(iter(dataset.storage.get_episode_metadata([episode_id]))))
    for key in ("scenario", "planning_scenario", "plan"):
        if key in meta:
            meta[key] = json.loads(str(meta[key]))
    for key in ("success",):
        if key in meta:
            meta[key] = bool(meta[key])
    return meta


def replay_episode(dataset: Any, episode: Any, env: gym.Env[Any, Any] | None = None) -> int:
    """Replay an episode's actions from its recorded reset; returns the index of the first observation that differs.

    Returns ``-1`` when every observation (the reset's and every step's) is reproduced bit for bit.

    Args:
        dataset: A demonstrations dataset.
        episode: One of its episodes (``dataset.iterate_episodes()``).
        env: The environment to replay in (default: ``dataset.recover_environment()``).
    """
    meta = episode_metadata(dataset, int(episode.id))
    own = env is None
    the_env = dataset.recover_environment() if env is None else env
    try:
        obs, _ = the_env.reset(seed=int(meta["seed"]), options=meta.get("options"))
        for t in range(len(episode.actions) + 1):
            if t:
                obs, *_ = the_env.step(episode.actions[t - 1])
            for key, values in episode.observations.items():
                if not np.array_equal(obs[key], values[t]) or obs[key].dtype != values.dtype:
                    return t
        return -1
    finally:
        if own:
            the_env.close()


def check_env_id(env_id: str) -> str:
    """The id, if demonstrations can be recorded in it.

    Raises:
        ConfigError: Another environment.
    """
    if env_id not in DEMO_ENVS:
        raise ConfigError(f"demonstrations: --env must be one of {', '.join(DEMO_ENVS)}, got {env_id!r}")
    return env_id


__all__ = [
    "DEMO_ENVS",
    "EVAL_SEEDS_FROM",
    "ROLES",
    "DemoTask",
    "Episode",
    "PushOneExpertConfig",
    "build_dataset",
    "check_dataset_id",
    "default_dataset_id",
    "easiest_goal_yaw",
    "episode_metadata",
    "goal_yaws",
    "load_demos",
    "load_push_one_expert_config",
    "push_one_planning_scenario",
    "push_one_tasks",
    "push_tasks",
    "record_episode",
    "replay_episode",
    "task_env_kwargs",
]
