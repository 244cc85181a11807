"""Behaviour cloning (DESIGN 6b): the actor of an SB3 SAC + HER model trained on expert demonstrations.

The policy is the actor of the SAC agent that :func:`agents.learning.rl.make_sac_her` builds for the dataset's
environment (``MultiInputPolicy``, the egocentric features of :mod:`agents.learning.rl` by default), so the result is
an ordinary SB3 model: ``SAC.load`` (or :func:`agents.learning.policies.load_policy` of kind ``bc``) opens
``model.zip`` and can keep training it with SAC + HER from the cloned policy (a warm start). Training is supervised
on the recorded steps of a demonstrations folder (:mod:`agents.demos`), by default of the episodes the expert
completed:

* the deterministic action ``tanh(mu(o))`` regresses on the expert's action (mean squared error);
* the actor's log standard deviation is fitted by the Gaussian likelihood of the expert's pre-squash action
  ``atanh(a)`` around the (detached) mean, weighted by ``std_weight``, so that the stochastic policy SAC starts
  from spreads about as far as the clone's errors.

Steps where the expert brakes to a stop are left out (``min_speed``): the expert stops at the end of every path
segment and starts again, and a policy of the observation alone cannot tell the stop from the start (trained on
both it learns their average and stalls; docs/guide/demonstrations.rst has the figures). Episodes are split into
training and validation episodes; the success rate of the deterministic policy is
measured every ``eval_every`` epochs on ``curve_episodes`` seeds from ``curve_seed`` and at the end on
``eval_episodes`` held-out seeds from ``eval_seed`` (:func:`agents.learning.rl.evaluate_success`; demonstrations of
``relopush/PushOne-v0`` come from seeds below 1,000,000, see :data:`agents.demos.EVAL_SEEDS_FROM`). Training is
deterministic for a seed (``torch.use_deterministic_algorithms`` while it runs).
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.demos import EVAL_SEEDS_FROM, dataset_errors, episode_metadata, find_dataset, load_demos
from agents.learning.policies import KINDS, MAX_THREADS, torch_module
from agents.learning.rl import Evaluation, SacHerConfig, evaluate_success, make_sac_her
from relopush_env.config import check_fields, check_range, load_config
from relopush_env.errors import ConfigError, RelopushError
from relopush_env.files import atomic_write_bytes, atomic_write_text, check_output_folder, replaced_folder

#: File names of a behaviour-cloning model folder (the model's, agents.learning.policies.KINDS, and its curve's).
MODEL, META = KINDS["bc"].files
CURVE_CSV, CURVE_PNG = "curve.csv", "curve.png"
#: Every file of a model folder (:func:`train_bc` replaces the folder as a whole).
FOLDER_FILES = (MODEL, META, CURVE_CSV, CURVE_PNG)
#: Actions are clipped this far inside [-1, 1] before ``atanh`` (the expert often drives at full speed or steering).
ACTION_EDGE = 5e-3


@dataclass(frozen=True)
class BcConfig:
    """Settings of behaviour cloning (``configs/train/bc.yaml``).

    Attributes:
        seed: Seed of the network initialisation, the validation split and the batch order.
        net_arch: Hidden layer widths of the actor (and of SAC's critics).
        egocentric: Whether the networks also see the goals in the robot frame
            (``agents.learning.rl.EgocentricExtractor``).
        epochs: Passes over the training steps.
        batch_size: Steps per gradient step.
        learning_rate: Adam step size.
        weight_decay: Adam (L2) weight decay.
        presquash_weight: Weight of the pre-squash regression (module docstring).
        std_weight: Weight of the log standard deviation's likelihood loss (0: the standard deviation stays as
            initialised).
        successful_only: Train on the episodes the expert completed only.
        min_speed: Steps whose expert speed action ``|a[0]|`` is below this are left out: the expert brakes to a
            stop at the end of every path segment and starts again, and a policy of the observation alone cannot
            tell the stop from the start (it learns their average, nothing, and stalls there); 0 keeps every step.
        validation_fraction: Share of the episodes held out for the validation loss (split by episode).
        eval_every: Epochs between success-rate evaluations of the curve (0: none before the end).
        curve_episodes: Episodes of each curve evaluation (seeds ``curve_seed``, ``curve_seed + 1``, ...).
        curve_seed: First seed of the curve evaluations.
        eval_episodes: Episodes of the final evaluation.
        eval_seed: First seed of the final evaluation.
        learning_starts: SAC's random-action steps when training goes on from the saved model (SB3's
            ``learning_starts``; small, so that SAC starts from the cloned policy).
        threads: Torch CPU threads.
    """

    seed: int = 0
    net_arch: tuple[int, ...] = (256, 256)
    egocentric: bool = True
    epochs: int = 150
    batch_size: int = 256
    learning_rate: float = 1e-3
    weight_decay: float = 0.0
    presquash_weight: float = 0.1
    std_weight: float = 0.01
    successful_only: bool = True
    min_speed: float = 0.4
    validation_fraction: float = 0.1
    eval_every: int = 50
    curve_episodes: int = 50
    curve_seed: int = 1_000_000
    eval_episodes: int = 500
    eval_seed: int = 2_000_000
    learning_starts: int = 100
    threads: int = 1

    def __post_init__(self) -> None:
        check_fields(self, "bc", ("epochs", "batch_size", "curve_episodes", "eval_episodes"), 1, integer=True)
        check_range("bc", "threads", self.threads, 1, MAX_THREADS, integer=True)
        check_fields(self, "bc", ("seed", "eval_every", "curve_seed", "eval_seed", "learning_starts"), 0, integer=True)
        check_range("bc", "learning_rate", self.learning_rate, 0.0, open_low=True)
        check_fields(self, "bc", ("weight_decay", "presquash_weight", "std_weight"), 0.0)
        check_range("bc", "min_speed", self.min_speed, 0.0, 1.0)
        check_range("bc", "validation_fraction", self.validation_fraction, 0.0, 1.0, open_high=True)
        if not self.net_arch or min(self.net_arch) < 1:
            raise ConfigError(f"bc: net_arch must list positive widths, got {list(self.net_arch)}")


def load_bc_config(name_or_path: str | Path = "bc", **overrides: Any) -> BcConfig:
    """Load a :class:`BcConfig` from ``configs/train/<name>.yaml`` or a YAML file.

    Raises:
        ConfigError: Missing file, unknown key, or a bad value (named).
    """
    return load_config(BcConfig, "train", name_or_path, **overrides)


# --------------------------------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Steps:
    """Recorded steps: the observation each action was taken in, and the action.

    Attributes:
        observations: Per observation key, ``(N, ...)`` float32.
        actions: ``(N, 2)`` float32.
    """

    observations: dict[str, np.ndarray]
    actions: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)


@dataclass(frozen=True)
class Demonstrations:
    """The episodes of a demonstrations folder, split for training.

    Attributes:
        env_id: The dataset's environment.
        env_kwargs: Its ``gymnasium.make`` keyword arguments.
        dataset_id: The Minari dataset id.
        train: Training steps.
        validation: Validation steps (possibly empty).
        n_episodes: Episodes used (training and validation).
        n_skipped: Episodes left out (not completed by the expert, with ``successful_only``).
    """

    env_id: str
    env_kwargs: dict[str, Any]
    dataset_id: str
    train: Steps
    validation: Steps
    n_episodes: int
    n_skipped: int


def _check_held_out(env_id: str, meta: dict[str, Any], config: BcConfig, where: str) -> None:
    """Refuse an episode that belongs to the evaluation data (DESIGN 6b: training data never overlaps it)."""
    if env_id == "relopush/PushOne-v0":
        seed = int(meta["seed"])
        first = min(EVAL_SEEDS_FROM, config.curve_seed, config.eval_seed)
        if seed >= first:
            raise RelopushError(f"{where}: episode seed {seed} is an evaluation seed (from {first:,} on)")
        return
    family = str(meta.get("instance", "")).split("#", 1)[0]
    from relopush_env.families import family_names
    from relopush_env.scenario import FAMILIES

    if family in FAMILIES or (family in family_names() and family.startswith("gen-eval")):
        raise RelopushError(
            f"{where}: episode of {meta.get('instance')!r}: the published and gen-eval-* families are for "
            "evaluation; train on demonstrations of gen-train instances"
        )


def _stack(parts: list[dict[str, np.ndarray]], actions: list[np.ndarray], keys: list[str]) -> Steps:
    if not actions:
        return Steps({k: np.zeros((0,), dtype=np.float32) for k in keys}, np.zeros((0, 2), dtype=np.float32))
    return Steps({k: np.concatenate([p[k] for p in parts]) for k in keys}, np.concatenate(actions))


def read_demonstrations(folder: str | Path, config: BcConfig) -> Demonstrations:
    """The steps of a demonstrations folder, split by episode into training and validation.

    Raises:
        RelopushError: No dataset in the folder, episodes of the evaluation data, or no episode left to train on.
    """
    dataset = load_demos(folder)
    _, dataset_id = find_dataset(folder)
    spec = dataset.spec.env_spec
    if spec is None:
        raise RelopushError(f"{folder}: the dataset has no environment spec")
    kept: list[tuple[dict[str, np.ndarray], np.ndarray]] = []
    skipped = 0
    with dataset_errors(folder):
        for episode in dataset.iterate_episodes():
            meta = episode_metadata(dataset, int(episode.id))
            _check_held_out(spec.id, meta, config, str(folder))
            if (config.successful_only and not meta.get("success")) or len(episode.actions) == 0:
                skipped += 1
                continue
            actions = np.asarray(episode.actions, dtype=np.float32)
            moving = np.abs(actions[:, 0]) >= config.min_speed
            obs = {k: np.asarray(v[:-1], dtype=np.float32)[moving] for k, v in episode.observations.items()}
            kept.append((obs, actions[moving]))
    if not kept:
        raise RelopushError(f"{folder}: no episode to train on ({skipped} left out: not completed by the expert)")
    order = np.random.default_rng(config.seed).permutation(len(kept))
    n_val = round(config.validation_fraction * len(kept))
    if config.validation_fraction > 0.0 and len(kept) > 1:
        n_val = min(max(n_val, 1), len(kept) - 1)
    val = {int(i) for i in order[:n_val]}
    keys = list(kept[0][0])
    train = _stack([o for i, (o, _) in enumerate(kept) if i not in val],
                   [a for i, (_, a) in enumerate(kept) if i not in val], keys)  # fmt: skip
    valid = _stack([o for i, (o, _) in enumerate(kept) if i in val], [a for i, (_, a) in enumerate(kept) if i in val],
                   keys)  # fmt: skip
    if not len(train):
        raise RelopushError(
            f"{folder}: no step to train on: min_speed {config.min_speed:g} leaves out every step of the "
            f"{len(kept) - len(val)} training episodes (the expert's speed actions are in [-1, 1])"
        )
    return Demonstrations(spec.id, dict(spec.kwargs), dataset_id, train, valid, len(kept), skipped)


# --------------------------------------------------------------------------------------------------- training


@dataclass(frozen=True)
class BcResult:
    """What :func:`train_bc` produced.

    Attributes:
        out_dir: The model folder.
        evaluation: Success of the final policy on the held-out seeds.
        curve: Per epoch ``(epoch, training loss, validation loss, success rate or NaN)``.
        n_episodes: Episodes trained and validated on.
        n_steps: Their steps.
        train_time_s: Wall time of the gradient steps, seconds.
    """

    out_dir: Path
    evaluation: Evaluation
    curve: tuple[tuple[int, float, float, float], ...]
    n_episodes: int
    n_steps: int
    train_time_s: float


def sac_config(config: BcConfig, env_id: str, env_kwargs: dict[str, Any]) -> SacHerConfig:
    """The SAC + HER settings of the model a behaviour-cloning run builds (and SAC keeps training)."""
    return SacHerConfig(env_id=env_id, env_kwargs=env_kwargs, net_arch=config.net_arch, egocentric=config.egocentric,
                        seed=config.seed, learning_starts=config.learning_starts, threads=config.threads)  # fmt: skip


def actor_losses(torch: Any, actor: Any, obs: dict[str, Any], actions: Any) -> tuple[Any, Any, Any]:
    """The losses of a batch (module docstring): action MSE, pre-squash MSE, log standard deviation likelihood.

    Returns:
        The mean squared error of ``tanh(mu)`` against the actions, that of ``mu`` against ``atanh`` of the actions
        (clipped :data:`ACTION_EDGE` inside the bounds), and the Gaussian negative log-likelihood of the
        pre-squash actions around the detached mean (per step, summed over action dimensions).
    """
    mean, log_std, _ = actor.get_action_dist_params(obs)
    mse = torch.nn.functional.mse_loss(torch.tanh(mean), actions)
    pre = torch.atanh(actions.clamp(-1.0 + ACTION_EDGE, 1.0 - ACTION_EDGE))
    pre_mse = torch.nn.functional.mse_loss(mean, pre)
    z = (pre - mean.detach()) * torch.exp(-log_std)
    nll = (0.5 * z * z + log_std).sum(dim=-1).mean()
    return mse, pre_mse, nll


def _tensors(torch: Any, steps: Steps, index: np.ndarray | None = None) -> tuple[dict[str, Any], Any]:
    pick = slice(None) if index is None else index
    obs = {k: torch.as_tensor(v[pick]) for k, v in steps.observations.items()}
    return obs, torch.as_tensor(steps.actions[pick])


def _mse(torch: Any, actor: Any, steps: Steps, batch: int = 4096) -> float:
    """Mean squared error of the deterministic actions on some steps (NaN for none)."""
    if not len(steps):
        return math.nan
    total = 0.0
    with torch.no_grad():
        for lo in range(0, len(steps), batch):
            obs, act = _tensors(torch, steps, np.arange(lo, min(lo + batch, len(steps))))
            mean, _, _ = actor.get_action_dist_params(obs)
            total += float(((torch.tanh(mean) - act) ** 2).mean(dim=-1).sum())
    return total / len(steps)


def train_bc(
    dataset: str | Path,
    out_dir: str | Path,
    config: BcConfig | None = None,
    progress: Callable[[int, float, float | None], None] | None = None,
    command: str = "",
) -> BcResult:
    """Train a behaviour-cloning policy on a demonstrations folder and save it with its curve and figures.

    Args:
        dataset: A demonstrations folder (``relopush demos --out``).
        out_dir: The model folder to write (``model.zip``, ``bc.json``, ``curve.csv``, ``curve.png``), checked
            before the training and replaced as a whole after it.
        config: Settings (default: ``configs/train/bc.yaml``).
        progress: Called after each epoch with (epoch, training loss, success rate of a curve evaluation or None).
        command: The command that made the model, recorded in ``bc.json``.

    Raises:
        RelopushError: No usable dataset, episodes of the evaluation data, or an output folder that cannot be
            replaced (before the training).
    """
    torch = torch_module("behaviour cloning")
    cfg = config or load_bc_config()
    out = check_output_folder(out_dir, FOLDER_FILES)
    demos = read_demonstrations(dataset, cfg)
    deterministic = torch.are_deterministic_algorithms_enabled()
    threads = torch.get_num_threads()
    torch.use_deterministic_algorithms(True)
    try:
        return _train(torch, cfg, demos, Path(dataset), out, progress, command)
    finally:
        torch.use_deterministic_algorithms(deterministic)
        torch.set_num_threads(threads)


def _train(
    torch: Any,
    cfg: BcConfig,
    demos: Demonstrations,
    dataset: Path,
    out: Path,
    progress: Callable[[int, float, float | None], None] | None,
    command: str,
) -> BcResult:
    import gymnasium as gym

    import relopush_env  # noqa: F401  (registers the environments)

    sac = sac_config(cfg, demos.env_id, demos.env_kwargs)
    env = gym.make(demos.env_id, **demos.env_kwargs)
    try:
        model = make_sac_her(env, sac)
    finally:
        env.close()
    actor = model.actor
    opt = torch.optim.Adam(actor.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng(cfg.seed)

    def success(episodes: int, seed: int) -> Evaluation:
        actor.train(False)
        try:
            return evaluate_success(lambda o: model.predict(o, deterministic=True)[0], demos.env_id, demos.env_kwargs,
                                    episodes, seed)  # fmt: skip
        finally:
            actor.train(True)

    curve: list[tuple[int, float, float, float]] = []
    train_time = 0.0
    n = len(demos.train)
    for epoch in range(1, cfg.epochs + 1):
        t0 = time.perf_counter()
        actor.train(True)
        order = rng.permutation(n)
        total = 0.0
        for lo in range(0, n, cfg.batch_size):
            obs, act = _tensors(torch, demos.train, order[lo : lo + cfg.batch_size])
            mse, pre_mse, nll = actor_losses(torch, actor, obs, act)
            loss = mse + cfg.presquash_weight * pre_mse + cfg.std_weight * nll
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(mse.detach()) * len(act)
        train_time += time.perf_counter() - t0
        rate = math.nan
        if cfg.eval_every and epoch % cfg.eval_every == 0 and epoch < cfg.epochs:
            rate = success(cfg.curve_episodes, cfg.curve_seed).success_rate
        curve.append((epoch, total / n, _mse(torch, actor, demos.validation), rate))
        if progress is not None:
            progress(epoch, total / n, None if math.isnan(rate) else rate)
    final = success(cfg.eval_episodes, cfg.eval_seed)
    buf = io.BytesIO()
    model.save(buf)
    meta = {
        "config": asdict(cfg),
        "sac": {**asdict(sac), "env_kwargs": dict(sac.env_kwargs), "net_arch": list(sac.net_arch)},
        "env_id": demos.env_id,
        "env_kwargs": demos.env_kwargs,
        "data": {
            "dataset": str(dataset),
            "dataset_id": demos.dataset_id,
            "episodes": demos.n_episodes,
            "episodes_left_out": demos.n_skipped,
            "train_steps": len(demos.train),
            "validation_steps": len(demos.validation),
        },
        "evaluation": {**asdict(final), "seed": cfg.eval_seed},
        "train_time_s": train_time,
        "curve": curve,
        "command": command,
        "torch": str(torch.__version__),
        "python": platform.python_version(),
    }
    with replaced_folder(out, FOLDER_FILES) as folder:
        atomic_write_bytes(folder / MODEL, buf.getvalue())
        atomic_write_text(folder / META, json.dumps(meta, indent=1, allow_nan=True) + "\n")
        atomic_write_text(folder / CURVE_CSV, curve_csv(curve))
        _save_curve_picture(folder / CURVE_PNG, curve, cfg, demos, final)
    n_steps = len(demos.train) + len(demos.validation)
    return BcResult(out, final, tuple(curve), demos.n_episodes, n_steps, train_time)


def curve_csv(curve: list[tuple[int, float, float, float]]) -> str:
    """CSV text of a behaviour-cloning curve: ``epoch, train_mse, validation_mse, success_rate`` (blank: none)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["epoch", "train_mse", "validation_mse", "success_rate"])
    for epoch, train, valid, rate in curve:
        w.writerow([epoch, f"{train:.6f}", "" if math.isnan(valid) else f"{valid:.6f}",
                    "" if math.isnan(rate) else f"{rate:.3f}"])  # fmt: skip
    return buf.getvalue()


def _save_curve_picture(
    path: Path, curve: list[tuple[int, float, float, float]], cfg: BcConfig, demos: Demonstrations, final: Evaluation
) -> None:
    from relopush_env.render import save_curves_picture

    epochs = [c[0] for c in curve]
    panels: dict[str, tuple[list[float], list[float]]] = {"training MSE": ([float(e) for e in epochs],
                                                                          [c[1] for c in curve])}  # fmt: skip
    if len(demos.validation):
        panels["validation MSE"] = ([float(e) for e in epochs], [c[2] for c in curve])
    rated = [(float(c[0]), c[3]) for c in curve if not math.isnan(c[3])] + [(float(cfg.epochs), final.success_rate)]
    panels["success rate"] = ([r[0] for r in rated], [r[1] for r in rated])
    title = (f"BC on {demos.env_id}: {demos.n_episodes} episodes, {len(demos.train)} training steps; final success "
             f"{final.success_rate:.3f} on {final.episodes} held-out episodes")  # fmt: skip
    save_curves_picture(panels, path, "epoch", title=title)
