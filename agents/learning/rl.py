"""Reinforcement learning on the push environments with stable-baselines3: SAC with hindsight experience replay.

The goal-conditioned environments (``relopush/PushOne-v0``, the presets ``relopush/PushFew-v0``,
``PushFewDense-v0`` and ``PushFewCurriculum-v0``, ``relopush/Push-v0``) expose ``compute_reward``, so SB3's
:class:`~stable_baselines3.HerReplayBuffer` relabels goals from the stored transitions. The helpers here build the
agent from a :class:`SacHerConfig`, evaluate the success rate of a policy on fixed seeds (also by box count), and
train with a success-rate curve written as CSV and PNG. A curriculum environment trains on its own schedule and
is evaluated on a fixed task (``eval_env_id``). A saved ``model.zip`` loads with
:func:`agents.learning.policies.load_policy` (kind ``sac``). Torch and SB3 are imported lazily (the ``rl`` extra).
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from agents.learning.policies import MAX_THREADS, require_extra
from relopush_env.envs.goals import SLOT
from relopush_env.errors import ConfigError
from relopush_env.files import atomic_write_bytes, atomic_write_text, check_output_folder, replaced_folder
from relopush_env.robot import load_robot_spec

GoalStrategy = Literal["future", "final", "episode"]


@dataclass(frozen=True)
class SacHerConfig:
    """Settings of SAC + HER training (defaults: ``relopush/PushOne-v0`` on one CPU core in about 20 minutes).

    Attributes:
        env_id: Registered environment id.
        env_kwargs: Keyword arguments of ``gymnasium.make`` (JSON-able).
        total_steps: Environment steps of training.
        learning_starts: Random-action steps before the first gradient step.
        batch_size: Transitions per gradient step.
        buffer_size: Replay buffer capacity, transitions.
        learning_rate: Adam step size of actor, critics and entropy coefficient.
        gamma: Discount factor.
        tau: Target network soft-update rate.
        net_arch: Hidden layer widths of the actor and the critics.
        n_sampled_goal: Relabelled goals per real transition.
        goal_selection_strategy: HER strategy.
        train_freq: Environment steps between updates.
        gradient_steps: Gradient steps per update.
        eval_every: Training steps between success-rate evaluations.
        eval_episodes: Episodes per evaluation (seeds ``eval_seed .. eval_seed + eval_episodes - 1``).
        eval_seed: First evaluation seed.
        seed: Seed of the agent and of the training environment.
        threads: Torch CPU threads.
        egocentric: Whether the networks also see goals and goal offsets in the robot frame
            (:class:`EgocentricExtractor`); otherwise the three observation vectors are concatenated.
        eval_env_id: Environment id of the evaluations (``None``: ``env_id``); a curriculum environment must be
            evaluated on another (its box count would move during the evaluation).
        eval_env_kwargs: Keyword arguments of the evaluation environment (``None``: ``env_kwargs`` when
            ``eval_env_id`` is ``None``, else none).
    """

    env_id: str = "relopush/PushOne-v0"
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    total_steps: int = 60_000
    learning_starts: int = 1_000
    batch_size: int = 256
    buffer_size: int = 200_000
    learning_rate: float = 1e-3
    gamma: float = 0.95
    tau: float = 0.05
    net_arch: tuple[int, ...] = (256, 256)
    n_sampled_goal: int = 4
    goal_selection_strategy: GoalStrategy = "future"
    train_freq: int = 1
    gradient_steps: int = 1
    eval_every: int = 5_000
    eval_episodes: int = 50
    eval_seed: int = 1_000_000
    seed: int = 0
    threads: int = 1
    egocentric: bool = True
    eval_env_id: str | None = None
    eval_env_kwargs: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        positive = ("total_steps", "batch_size", "buffer_size", "train_freq", "gradient_steps", "eval_every",
                    "eval_episodes", "threads")  # fmt: skip
        for key in positive:
            if getattr(self, key) < 1:
                raise ConfigError(f"sac_her: {key} must be >= 1, got {getattr(self, key)!r}")
        if self.threads > MAX_THREADS:
            raise ConfigError(f"sac_her: threads must be <= {MAX_THREADS}, got {self.threads!r}")
        if self.learning_starts < 0:
            raise ConfigError(f"sac_her: learning_starts must be >= 0, got {self.learning_starts!r}")
        if not 0.0 < self.gamma <= 1.0:
            raise ConfigError(f"sac_her: gamma must be in (0, 1], got {self.gamma!r}")
        if not 0.0 < self.tau <= 1.0:
            raise ConfigError(f"sac_her: tau must be in (0, 1], got {self.tau!r}")
        if not self.learning_rate > 0.0:
            raise ConfigError(f"sac_her: learning_rate must be > 0, got {self.learning_rate!r}")
        if not self.net_arch or min(self.net_arch) < 1:
            raise ConfigError(f"sac_her: net_arch must list positive widths, got {list(self.net_arch)}")

    @property
    def evaluation_env(self) -> tuple[str, Mapping[str, Any]]:
        """Id and keyword arguments of the evaluation environment."""
        if self.eval_env_id is None:
            return self.env_id, dict(self.env_kwargs) if self.eval_env_kwargs is None else self.eval_env_kwargs
        return self.eval_env_id, dict(self.eval_env_kwargs or {})


@dataclass(frozen=True)
class Evaluation:
    """Result of evaluating a policy on fixed seeds.

    Attributes:
        success_rate: Fraction of episodes that ended with ``info["is_success"]``.
        mean_return: Mean undiscounted return.
        mean_length: Mean episode length, steps.
        episodes: Episodes run.
        success_by_boxes: ``(box count, success rate)`` pairs, ascending, from ``info["n_boxes"]`` (empty for an
            environment without it).
    """

    success_rate: float
    mean_return: float
    mean_length: float
    episodes: int
    success_by_boxes: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True)
class CurvePoint:
    """One point of a training curve: the evaluation after ``steps`` training steps, at ``wall_s`` seconds.

    ``level`` is the box count of the training environment's curriculum at that point (``None`` without one).
    """

    steps: int
    wall_s: float
    evaluation: Evaluation
    level: int | None = None


#: Every file of a training folder (:func:`train_sac_her` replaces the folder as a whole).
FOLDER_FILES = ("config.json", "curve.csv", "curve.png", "model.zip")


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train_sac_her` produced: the curve, and the files written (``None`` without an output folder)."""

    curve: tuple[CurvePoint, ...]
    model_path: Path | None
    curve_csv: Path | None
    curve_png: Path | None


def _egocentric_extractor() -> Any:
    """The :class:`EgocentricExtractor` class (built on first use, so that importing this module needs no torch)."""
    global _EXTRACTOR
    if _EXTRACTOR is not None:
        return _EXTRACTOR
    require_extra("reinforcement learning", "stable_baselines3")
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class EgocentricExtractor(BaseFeaturesExtractor):
        """Features of a push-environment observation, with the goals in the robot frame.

        The three vectors, and per box slot the goal and the goal-minus-box offset in the robot frame (``x``
        forward, ``y`` left), computed inside the network so that hindsight relabelling of ``desired_goal`` stays
        valid. Relies on the observation layout of :class:`~relopush_env.envs.push.PushEnv` (robot ``x, y, cos,
        sin`` first).
        """

        def __init__(self, observation_space: Any) -> None:
            n_obs = int(observation_space["observation"].shape[0])
            n_goal = int(observation_space["desired_goal"].shape[0])
            self.slots = n_goal // SLOT
            super().__init__(observation_space, features_dim=n_obs + 2 * n_goal + 4 * self.slots)

        def forward(self, obs: dict[str, Any]) -> Any:
            o, ag, dg = obs["observation"], obs["achieved_goal"], obs["desired_goal"]
            x, y, c, s = o[:, 0:1], o[:, 1:2], o[:, 2:3], o[:, 3:4]
            g = dg.reshape(-1, self.slots, SLOT)
            b = ag.reshape(-1, self.slots, SLOT)
            real = (g[..., 4] > 0).to(o.dtype)
            gx, gy = g[..., 0] - x, g[..., 1] - y
            dx, dy = g[..., 0] - b[..., 0], g[..., 1] - b[..., 1]
            ego = torch.stack([c * gx + s * gy, c * gy - s * gx, c * dx + s * dy, c * dy - s * dx], dim=-1)
            return torch.cat([o, ag, dg, (ego * real[..., None]).flatten(1)], dim=1)

    EgocentricExtractor.__module__ = __name__
    _EXTRACTOR = EgocentricExtractor
    return _EXTRACTOR


_EXTRACTOR: Any = None


def __getattr__(name: str) -> Any:
    # Saved models name the extractor class by reference (agents.learning.rl.EgocentricExtractor); build it on demand.
    if name == "EgocentricExtractor":
        return _egocentric_extractor()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_sac_her(env: Any, config: SacHerConfig) -> Any:
    """A SAC agent with a HER replay buffer on a goal-conditioned environment (``MultiInputPolicy``).

    Args:
        env: A Gymnasium environment or an SB3 vectorised environment.
        config: Training settings.

    Raises:
        ConfigError: The egocentric features on an observation without the state vector (pixel observations).
    """
    if config.egocentric and "observation" not in env.observation_space.spaces:
        raise ConfigError(
            "SAC + HER: the egocentric features read the state vector 'observation', which pixel observations "
            f"have not (keys {sorted(env.observation_space.spaces)}); use obs_type 'state', or egocentric=False"
            " (train-sac --plain)"
        )
    sb3 = require_extra("reinforcement learning", "stable_baselines3")
    import torch

    torch.set_num_threads(config.threads)
    policy_kwargs: dict[str, Any] = {"net_arch": list(config.net_arch)}
    if config.egocentric:
        policy_kwargs["features_extractor_class"] = _egocentric_extractor()
    return sb3.SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=sb3.HerReplayBuffer,
        replay_buffer_kwargs={
            "n_sampled_goal": config.n_sampled_goal,
            "goal_selection_strategy": config.goal_selection_strategy,
        },
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        buffer_size=config.buffer_size,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        tau=config.tau,
        train_freq=config.train_freq,
        gradient_steps=config.gradient_steps,
        policy_kwargs=policy_kwargs,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def evaluate_success(
    policy: Callable[[dict[str, np.ndarray]], np.ndarray],
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    episodes: int = 50,
    seed: int = 1_000_000,
) -> Evaluation:
    """Run a policy for ``episodes`` episodes on seeds ``seed, seed + 1, ...`` and measure its success rate.

    Args:
        policy: Maps an observation to an action (e.g. ``lambda o: model.predict(o, deterministic=True)[0]``).
        env_id: Registered environment id.
        env_kwargs: Keyword arguments of ``gymnasium.make``.
        episodes: Number of episodes.
        seed: Seed of the first episode.
    """
    import gymnasium as gym

    import relopush_env  # noqa: F401  (registers the environments)

    env = gym.make(env_id, **dict(env_kwargs or {}))
    successes = 0
    returns: list[float] = []
    lengths: list[int] = []
    by_boxes: dict[int, list[bool]] = {}
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            total, length, done = 0.0, 0, False
            while not done:
                obs, reward, terminated, truncated, info = env.step(policy(obs))
                total += float(reward)
                length += 1
                done = terminated or truncated
            successes += bool(info.get("is_success", False))
            returns.append(total)
            lengths.append(length)
            if "n_boxes" in info:
                by_boxes.setdefault(int(info["n_boxes"]), []).append(bool(info.get("is_success", False)))
    finally:
        env.close()
    rates = tuple((n, sum(v) / len(v)) for n, v in sorted(by_boxes.items()))
    return Evaluation(successes / episodes, float(np.mean(returns)), float(np.mean(lengths)), episodes, rates)


def reference_policies(
    seed: int = 0, robot_spec: str = "mushr"
) -> dict[str, Callable[[dict[str, np.ndarray]], np.ndarray]]:
    """Scripted one-box policies that place a learning curve, by name.

    * ``random``: uniform random actions (seeded);
    * ``straight``: drive straight ahead at the pushing speed (0.8 of full speed);
    * ``steer-to-goal``: drive at the pushing speed, steering in proportion to the angle between the robot
      heading and the direction from the first box to its goal (3 rad of steering per rad, clipped), a
      hand-written controller that needs the observation layout of :class:`~relopush_env.envs.push.PushEnv`.
    """
    rng = np.random.default_rng(seed)
    steer_limit = load_robot_spec(robot_spec).steer_limit_free

    def random(obs: dict[str, np.ndarray]) -> np.ndarray:
        return rng.uniform(-1.0, 1.0, 2).astype(np.float32)

    def straight(obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.array([0.8, 0.0], dtype=np.float32)

    def steer_to_goal(obs: dict[str, np.ndarray]) -> np.ndarray:
        o, box, goal = obs["observation"], obs["achieved_goal"], obs["desired_goal"]
        yaw = math.atan2(float(o[3]), float(o[2]))
        want = math.atan2(float(goal[1] - box[1]), float(goal[0] - box[0]))
        error = math.atan2(math.sin(want - yaw), math.cos(want - yaw))
        steer = max(-1.0, min(1.0, 3.0 * error / steer_limit))
        return np.array([0.8, steer], dtype=np.float32)

    return {"random": random, "straight": straight, "steer-to-goal": steer_to_goal}


def train_sac_her(
    config: SacHerConfig, out_dir: str | Path | None = None, progress: Callable[[CurvePoint], None] | None = None
) -> TrainResult:
    """Train SAC + HER, evaluating the deterministic policy every ``eval_every`` steps (and at step 0).

    Args:
        config: Training settings.
        out_dir: Folder for ``config.json``, ``curve.csv``, ``curve.png`` and ``model.zip``, checked before the
            training and replaced as a whole after it; ``None`` writes nothing.
        progress: Called with every new curve point.

    Returns:
        The success-rate curve and the files written.
    """
    import gymnasium as gym

    import relopush_env  # noqa: F401  (registers the environments)

    require_extra("reinforcement learning", "stable_baselines3")
    from stable_baselines3.common.callbacks import BaseCallback

    if out_dir is not None:
        check_output_folder(out_dir, FOLDER_FILES)

    eval_id, eval_kwargs = config.evaluation_env
    probe = gym.make(eval_id, **dict(eval_kwargs))
    moving = getattr(probe.unwrapped, "curriculum", None) is not None
    probe.close()
    if moving:
        raise ConfigError(
            f"sac_her: the evaluation environment {eval_id} has a curriculum, so its task would change during the"
            f" evaluation; evaluate on a fixed task with eval_env_id (e.g. relopush/PushFew-v0)"
        )
    env = gym.make(config.env_id, **dict(config.env_kwargs))
    env.reset(seed=config.seed)
    env.action_space.seed(config.seed)
    model = make_sac_her(env, config)
    start = time.perf_counter()
    curve: list[CurvePoint] = []

    def evaluate(steps: int) -> None:
        ev = evaluate_success(
            lambda o: model.predict(o, deterministic=True)[0],
            eval_id,
            eval_kwargs,
            config.eval_episodes,
            config.eval_seed,
        )
        curriculum = getattr(env.unwrapped, "curriculum", None)
        level = int(curriculum.level) if curriculum is not None else None
        point = CurvePoint(steps, time.perf_counter() - start, ev, level)
        curve.append(point)
        if progress is not None:
            progress(point)

    class _Curve(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % config.eval_every == 0:
                evaluate(self.num_timesteps)
            return True

    evaluate(0)
    model.learn(total_timesteps=config.total_steps, callback=_Curve())
    if not curve or curve[-1].steps != config.total_steps:
        evaluate(config.total_steps)
    env.close()
    if out_dir is None:
        return TrainResult(tuple(curve), None, None, None)
    from relopush_env.render import save_curve_picture

    out = Path(out_dir)
    eval_kwargs_json = None if config.eval_env_kwargs is None else dict(config.eval_env_kwargs)
    settings = {**asdict(config), "env_kwargs": dict(config.env_kwargs), "net_arch": list(config.net_arch),
                "eval_env_kwargs": eval_kwargs_json}  # fmt: skip
    buf = io.BytesIO()
    model.save(buf)
    with replaced_folder(out, FOLDER_FILES) as folder:
        atomic_write_text(folder / "config.json", json.dumps(settings, indent=2) + "\n")
        atomic_write_text(folder / "curve.csv", curve_csv(curve))
        save_curve_picture([p.steps for p in curve], [p.evaluation.success_rate for p in curve], folder / "curve.png",
                           "training steps", "success rate", f"SAC + HER on {config.env_id}")  # fmt: skip
        atomic_write_bytes(folder / "model.zip", buf.getvalue())
    return TrainResult(tuple(curve), out / "model.zip", out / "curve.csv", out / "curve.png")


def curve_csv(curve: list[CurvePoint] | tuple[CurvePoint, ...]) -> str:
    """CSV text of a training curve.

    Columns ``steps, wall_s, success_rate, mean_return, mean_length, episodes, level, success_by_boxes``: the
    curriculum level is empty without one; the success by box count is ``n:rate`` pairs separated by spaces.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["steps", "wall_s", "success_rate", "mean_return", "mean_length", "episodes", "level",
                "success_by_boxes"])  # fmt: skip
    for p in curve:
        e = p.evaluation
        by_boxes = " ".join(f"{n}:{rate:.3f}" for n, rate in e.success_by_boxes)
        w.writerow([p.steps, f"{p.wall_s:.1f}", f"{e.success_rate:.3f}", f"{e.mean_return:.3f}",
                    f"{e.mean_length:.2f}", e.episodes, "" if p.level is None else p.level, by_boxes])  # fmt: skip
    return buf.getvalue()
