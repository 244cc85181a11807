"""Task-level policies on ``relopush/Rearrange-v0``: MaskablePPO, warm-started by cloning a teacher's choices.

:func:`train_rearrange` (``relopush train-rearrange``) trains sb3-contrib's ``MaskablePPO`` on a pool of training
instances. Its policy can first clone a teacher on rollouts of the same environment (``bc_teacher``), so that PPO
starts from the teacher's behaviour and improves on it with the reward (shorter drives, fewer dead ends). The
teachers: the cost order's first choice in each state (``planner-choice``: the box of the cheapest candidate that
realises, without ``boss``'s goal-conflict charge, :meth:`agents.rearrange.Options.planner_choice`), the same
with that charge in every room (``conflict-choice``: a box whose goal lies across the others' ways home waits), or
the order in which the planner's whole search, backtracking included, delivers the boxes (``plan``:
:func:`plan_order_chooser`). The first two can only teach a greedy choice, a function of the observation; the last
teaches the choices that avoid the greedy choice's dead ends, which the observation need not reveal. Progress is
measured on evaluation instances the policy never trains on (``gen-eval-6-8`` by default): success rate and
pushing length, against the planner's choice and a random choice among the realisable boxes, written as a curve.
Deterministic for a seed; the run stops at ``total_steps`` or ``max_minutes``, whichever comes first. The saved
``model.zip`` loads with :func:`agents.learning.policies.load_policy` (kind ``maskable-ppo``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from agents.learning.policies import MAX_THREADS, require_extra, torch_module
from agents.rearrange import RearrangeEnv, load_rearrange_config
from planner.config import PtGraphConfig
from planner.plans import Plan, PushStep
from planner.registry import plan, resolve_planner
from relopush_env.config import check_choice, check_fields, check_range, load_config
from relopush_env.errors import ConfigError
from relopush_env.files import atomic_write_bytes, atomic_write_text, check_output_folder, replaced_folder
from relopush_env.render import save_curves_picture
from relopush_env.scenario import Scenario, load_scenarios

#: Every file of a run folder (:func:`train_rearrange` replaces the folder as a whole).
FOLDER_FILES = ("model.zip", "curve.csv", "curve.png", "run.json")
#: Chooses a slot from an observation and the action mask.
Chooser = Callable[[dict[str, np.ndarray], np.ndarray], int]
#: Whose choices the warm start clones (see the module docstring).
Teacher = Literal["planner-choice", "conflict-choice", "plan"]
TEACHERS: tuple[Teacher, ...] = ("planner-choice", "conflict-choice", "plan")
#: The policy networks (see :class:`RearrangeTrainConfig`).
PolicyArchitecture = Literal["mlp", "slots"]
ARCHITECTURES: tuple[PolicyArchitecture, ...] = ("mlp", "slots")


@dataclass(frozen=True)
class RearrangeTrainConfig:
    """Settings of MaskablePPO on ``relopush/Rearrange-v0`` (``configs/train/rearrange.yaml``).

    Attributes:
        env_kwargs: Keyword arguments of the training environment (its instance pool, rewards).
        eval_scenarios: Instances of the evaluations (a target; never trained on).
        total_steps: Environment steps of PPO.
        max_minutes: Wall-clock budget of the whole run (warm start included), minutes.
        seed: Seed of the policy, the environment and the batch order.
        n_steps: Steps per PPO rollout.
        batch_size: Minibatch size.
        n_epochs: PPO epochs per rollout.
        learning_rate: Adam step size.
        gamma: Discount factor.
        ent_coef: Entropy bonus.
        policy: ``mlp`` (SB3's ``MultiInputPolicy``: one MLP on the flattened slots) or ``slots`` (one network
            scores every slot alike, :mod:`agents.learning.slot_policy`).
        net_arch: Hidden widths of the policy and value networks (``mlp``) or of the per-slot encoder (``slots``).
        bc_episodes: Episodes of the teacher's choices cloned before PPO (0: no warm start).
        bc_epochs: Passes over the cloned choices.
        bc_teacher: ``planner-choice`` (the planner's first choice in each state), ``conflict-choice`` (the same
            with the goal conflicts charged, :func:`conflict_charge_m`) or ``plan`` (the delivery
            order of the planner's whole search on the episode's instance; an instance it does not solve within
            ``teacher_time_limit_s`` is skipped).
        teacher_charge_m: Metres the ``conflict-choice`` teacher charges per goal conflict (``None``: the charge of
            the environment's planner, :func:`conflict_charge_m`).
        teacher_time_limit_s: Planning budget of the ``plan`` teacher per instance, seconds.
        eval_every: PPO steps between evaluations.
        threads: Torch CPU threads.
    """

    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    eval_scenarios: str = "gen-eval-6-8#0:50"
    total_steps: int = 20_000
    max_minutes: float = 120.0
    seed: int = 0
    n_steps: int = 256
    batch_size: int = 64
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    ent_coef: float = 0.01
    policy: PolicyArchitecture = "mlp"
    net_arch: tuple[int, ...] = (128, 128)
    bc_episodes: int = 200
    bc_epochs: int = 30
    bc_teacher: Teacher = "planner-choice"
    teacher_charge_m: float | None = None
    teacher_time_limit_s: float = 60.0
    eval_every: int = 2_000
    threads: int = 1

    def __post_init__(self) -> None:
        owner = "train-rearrange"
        check_fields(self, owner, ("total_steps", "n_epochs", "eval_every"), 1, integer=True)
        # PPO normalises the advantages of each minibatch: one step has no spread (its logits became NaN).
        check_fields(self, owner, ("n_steps", "batch_size"), 2, integer=True)
        check_range(owner, "threads", self.threads, 1, MAX_THREADS, integer=True)
        check_fields(self, owner, ("bc_episodes", "bc_epochs", "seed"), 0, integer=True)
        check_fields(self, owner, ("max_minutes", "learning_rate", "teacher_time_limit_s"), 0.0, open_low=True)
        check_choice(owner, "bc_teacher", self.bc_teacher, TEACHERS)
        if self.teacher_charge_m is not None:
            check_range(owner, "teacher_charge_m", self.teacher_charge_m, 0.0)
            if self.bc_teacher != "conflict-choice":
                raise ConfigError(f"{owner}: teacher_charge_m = {self.teacher_charge_m} is the charge of the "
                                  f"conflict-choice teacher, but bc_teacher is {self.bc_teacher!r}")  # fmt: skip
        check_choice(owner, "policy", self.policy, ARCHITECTURES)
        check_range(owner, "gamma", self.gamma, 0.0, 1.0, open_low=True)
        check_range(owner, "ent_coef", self.ent_coef, 0.0)
        if not self.net_arch or min(self.net_arch) < 1:
            raise ConfigError(f"{owner}: net_arch must list positive widths, got {list(self.net_arch)}")
        try:
            load_rearrange_config(**dict(self.env_kwargs))
        except ConfigError as exc:
            raise ConfigError(f"{owner}: env_kwargs: {exc}") from None


def load_rearrange_train_config(name_or_path: str | Path = "rearrange", **overrides: Any) -> RearrangeTrainConfig:
    """Load a :class:`RearrangeTrainConfig` from ``configs/train/<name>.yaml`` or a YAML file."""
    return load_config(RearrangeTrainConfig, "train", name_or_path, **overrides)


# --------------------------------------------------------------------------------------------------- choosers


def planner_chooser(env: RearrangeEnv, charge_m: float = 0.0) -> Chooser:
    """The planner's own choice in the environment's current state (the cheapest candidate that realises).

    ``charge_m``: metres charged per goal conflict (:meth:`agents.rearrange.Options.planner_choice`).
    """

    def choose(obs: dict[str, np.ndarray], mask: np.ndarray) -> int:
        slot = env.options.planner_choice(charge_m)
        return int(np.flatnonzero(mask)[0]) if slot is None else slot

    return choose


def conflict_charge_m(env: RearrangeEnv) -> float:
    """The goal-conflict charge of ``conflict-choice``: the environment's planner's ``goal_conflict_m``, in every room.

    ``boss`` charges 2 m per conflict from 14 boxes on (docs/design.md 5.7); the greedy choice charges it in every
    room, since without backtracking there is no later choice to mend an early one.
    """
    planner = resolve_planner(env.config.planner)
    return planner.goal_conflict_m if isinstance(planner, PtGraphConfig) else 0.0


def conflict_chooser(env: RearrangeEnv, charge_m: float | None = None) -> Chooser:
    """``conflict-choice``: the planner's own choice with the goal conflicts charged.

    ``charge_m``: metres per goal conflict (``None``: :func:`conflict_charge_m`, the charge of the environment's
    planner).
    """
    return planner_chooser(env, conflict_charge_m(env) if charge_m is None else charge_m)


def plan_order_chooser(env: RearrangeEnv, found: Plan) -> Chooser:
    """The boxes in the order ``found`` delivers them (a plan of the environment's current instance).

    In each state: the first box of the plan's order not delivered yet whose slot is realisable. The environment
    realises a box with its cheapest candidate that works, which need not be the candidate of the plan, so the
    plan's next box can be out of reach; the chooser then takes the next one in the order, and the planner's own
    choice when none of them is realisable.
    """
    ids = [o.id for o in env.scenario.objects]
    order = [ids.index(s.object) for s in found.steps if isinstance(s, PushStep) and s.role == "delivery"]
    fallback = planner_chooser(env)

    def choose(obs: dict[str, np.ndarray], mask: np.ndarray) -> int:
        slots = env.options.slots
        for box in order:
            if box in slots and mask[slots.index(box)]:
                order.remove(box)
                return slots.index(box)
        return fallback(obs, mask)

    return choose


def random_chooser(seed: int | Sequence[int]) -> Chooser:
    """A uniform choice among the realisable slots, drawn from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)

    def choose(obs: dict[str, np.ndarray], mask: np.ndarray) -> int:
        return int(rng.choice(np.flatnonzero(mask)))

    return choose


def model_chooser(model: Any, deterministic: bool = True) -> Chooser:
    """A trained MaskablePPO model's choice: its most likely action, or (``deterministic=False``) a sample.

    The model is shown the observation keys it was trained with: a policy trained before Rearrange-v0 observed
    ``relations`` still chooses as it did.
    """
    keys = tuple(model.observation_space.spaces)

    def choose(obs: dict[str, np.ndarray], mask: np.ndarray) -> int:
        action, _ = model.predict({k: obs[k] for k in keys}, deterministic=deterministic, action_masks=mask)
        return int(action)

    return choose


# --------------------------------------------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class Episode:
    """One evaluation episode of a task-level policy.

    Attributes:
        instance: The scenario's name.
        success: Every box delivered.
        steps: Decisions taken.
        push_length_m: Pushing length driven, metres.
        transit_length_m: Transit length driven, metres.
        decision_time_s: Time the policy took to choose, seconds (planning of the options excluded).
        end: ``success``, ``dead_end``, ``invalid_action`` or ``timed_out``.
    """

    instance: str
    success: bool
    steps: int
    push_length_m: float
    transit_length_m: float
    decision_time_s: float
    end: str


def run_episode(env: RearrangeEnv, choose: Chooser, scenario: Scenario, seed: int = 0) -> Episode:
    """One episode of ``choose`` on ``scenario``."""
    obs, info = env.reset(seed=seed, options={"scenario": scenario})
    push = transit = decide = 0.0
    steps = 0
    end = ""
    while True:
        mask = env.action_masks()
        if not mask.any():
            end = "timed_out" if info["timed_out"] else "dead_end"
            break
        t0 = time.perf_counter()
        slot = choose(obs, mask)
        decide += time.perf_counter() - t0
        obs, _, terminated, truncated, info = env.step(slot)
        steps += 1
        push += info.get("push_length_m", 0.0)
        transit += info.get("transit_length_m", 0.0)
        if terminated or truncated:
            end = "success" if info["is_success"] else ("invalid_action" if info.get("invalid_action") else "dead_end")
            break
    return Episode(scenario.name, end == "success", steps, push, transit, decide, end)


@dataclass(frozen=True)
class Evaluation:
    """Aggregates of evaluation episodes.

    Attributes:
        episodes: Number of episodes.
        success_rate: Share of successes.
        mean_push_m: Mean pushing length over successes, metres.
        mean_transit_m: Mean transit length over successes, metres.
    """

    episodes: int
    success_rate: float
    mean_push_m: float
    mean_transit_m: float

    @classmethod
    def of(cls, episodes: Sequence[Episode]) -> Evaluation:
        """Aggregate episodes."""
        ok = [e for e in episodes if e.success]
        return cls(
            len(episodes),
            len(ok) / len(episodes) if episodes else math.nan,
            _mean([e.push_length_m for e in ok]),
            _mean([e.transit_length_m for e in ok]),
        )


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if values else math.nan


def evaluate_chooser(env: RearrangeEnv, choose: Chooser, scenarios: Sequence[Scenario]) -> Evaluation:
    """Success and lengths of ``choose`` on each scenario once."""
    return Evaluation.of([run_episode(env, choose, sc, seed=i) for i, sc in enumerate(scenarios)])


# --------------------------------------------------------------------------------------------------- training


@dataclass(frozen=True)
class CurvePoint:
    """One evaluation during training.

    Attributes:
        steps: PPO environment steps so far.
        minutes: Wall-clock minutes so far.
        evaluation: The evaluation of the deterministic policy.
    """

    steps: int
    minutes: float
    evaluation: Evaluation


@dataclass(frozen=True)
class RearrangeTrainResult:
    """What :func:`train_rearrange` wrote and measured.

    Attributes:
        out_dir: The folder (``model.zip``, ``curve.csv``, ``curve.png``, ``run.json``).
        curve: The evaluations, the first one after the warm start.
        planner: The planner's choice on the evaluation instances.
        random: A random choice among the realisable boxes on them.
        bc_pairs: Cloned (observation, choice) pairs.
    """

    out_dir: Path
    curve: tuple[CurvePoint, ...]
    planner: Evaluation
    random: Evaluation
    bc_pairs: int


def _teacher(env: RearrangeEnv, config: RearrangeTrainConfig) -> Chooser | None:
    """The chooser to clone in the environment's current episode (``None``: the ``plan`` teacher has no plan)."""
    if config.bc_teacher == "planner-choice":
        return planner_chooser(env)
    if config.bc_teacher == "conflict-choice":
        return conflict_chooser(env, config.teacher_charge_m)
    found = plan(env.scenario, env.config.planner, time_limit_s=config.teacher_time_limit_s)
    return plan_order_chooser(env, found) if found.success else None


def _clone(model: Any, env: RearrangeEnv, config: RearrangeTrainConfig, torch: Any, deadline: float) -> int:
    """Warm start: fit the policy to the teacher's choices on rollouts of the training pool."""
    obs_list: list[dict[str, np.ndarray]] = []
    masks: list[np.ndarray] = []
    actions: list[int] = []
    for episode in range(config.bc_episodes):
        if time.perf_counter() > deadline:
            break
        obs, _ = env.reset(seed=config.seed + episode)
        choose = _teacher(env, config)
        while choose is not None:
            mask = env.action_masks()
            if not mask.any():
                break
            slot = choose(obs, mask)
            obs_list.append(obs)
            masks.append(mask)
            actions.append(slot)
            obs, _, terminated, truncated, _ = env.step(slot)
            if terminated or truncated:
                break
    if not actions:
        return 0
    policy = model.policy
    keys = list(obs_list[0])
    stacked = {k: torch.as_tensor(np.stack([o[k] for o in obs_list])) for k in keys}
    mask_arr = np.stack(masks)
    target = torch.as_tensor(np.array(actions))
    opt = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
    rng = np.random.default_rng(config.seed)
    for _ in range(config.bc_epochs):
        order = rng.permutation(len(actions))
        for lo in range(0, len(order), config.batch_size):
            idx = order[lo : lo + config.batch_size]
            dist = policy.get_distribution({k: v[idx] for k, v in stacked.items()}, action_masks=mask_arr[idx])
            loss = -dist.log_prob(target[idx]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    return len(actions)


def make_maskable_ppo(env: RearrangeEnv, config: RearrangeTrainConfig) -> Any:
    """A new MaskablePPO agent of the settings' architecture on ``env`` (``MultiInputPolicy``)."""
    MaskablePPO = require_extra("MaskablePPO", "sb3_contrib").MaskablePPO
    if config.policy == "slots":
        from agents.learning.slot_policy import slot_policy_kwargs

        policy_kwargs = slot_policy_kwargs(config.net_arch)
    else:
        policy_kwargs = {"net_arch": list(config.net_arch)}
    model = MaskablePPO(
        "MultiInputPolicy",
        env,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        ent_coef=config.ent_coef,
        policy_kwargs=policy_kwargs,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )
    if config.policy == "slots":
        from agents.learning.slot_policy import use_slot_scores

        use_slot_scores(model.policy)
    return model


def train_rearrange(
    out_dir: str | Path,
    config: RearrangeTrainConfig | None = None,
    progress: Callable[[CurvePoint], object] | None = None,
    command: str = "",
) -> RearrangeTrainResult:
    """Train MaskablePPO on ``relopush/Rearrange-v0`` (see the module docstring) and write the run folder.

    The run folder (``model.zip``, ``curve.csv``, ``curve.png``, ``run.json``) is checked before the training and
    replaced as a whole after it.

    Raises:
        RelopushError: Missing extra, a bad configuration, an output folder that cannot be replaced (before the
            training).
    """
    torch = torch_module("MaskablePPO")
    require_extra("MaskablePPO", "sb3_contrib")
    cfg = config or load_rearrange_train_config()
    out = check_output_folder(out_dir, FOLDER_FILES)
    t0 = time.perf_counter()
    deadline = t0 + 60.0 * cfg.max_minutes
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    env = RearrangeEnv(**dict(cfg.env_kwargs))
    eval_env = RearrangeEnv(**{**dict(cfg.env_kwargs), "scenario": cfg.eval_scenarios})
    eval_set = load_scenarios(cfg.eval_scenarios)
    check_held_out(env.pool, eval_set, cfg.eval_scenarios)
    env.reset(seed=cfg.seed)
    model = make_maskable_ppo(env, cfg)
    pairs = _clone(model, env, cfg, torch, deadline) if cfg.bc_episodes else 0
    planner_eval = evaluate_chooser(eval_env, planner_chooser(eval_env), eval_set)
    random_eval = evaluate_chooser(eval_env, random_chooser(cfg.seed), eval_set)
    curve: list[CurvePoint] = []

    def evaluate(steps: int) -> None:
        point = CurvePoint(steps, (time.perf_counter() - t0) / 60.0,
                           evaluate_chooser(eval_env, model_chooser(model), eval_set))  # fmt: skip
        curve.append(point)
        if progress is not None:
            progress(point)

    evaluate(0)
    done = 0
    while done < cfg.total_steps and time.perf_counter() < deadline:
        chunk = min(cfg.eval_every, cfg.total_steps - done)
        model.learn(chunk, reset_num_timesteps=False)
        done += chunk
        evaluate(done)
    buffer = io.BytesIO()
    model.save(buffer)
    run = {
        "config": asdict(cfg),
        "command": command,
        "bc_pairs": pairs,
        "planner": asdict(planner_eval),
        "random": asdict(random_eval),
        "curve": [{"steps": p.steps, "minutes": p.minutes, **asdict(p.evaluation)} for p in curve],
        "minutes": (time.perf_counter() - t0) / 60.0,
    }
    with replaced_folder(out, FOLDER_FILES) as folder:
        atomic_write_bytes(folder / "model.zip", buffer.getvalue())
        _write_curve(folder, curve, planner_eval, random_eval)
        atomic_write_text(folder / "run.json", json.dumps(run, indent=1, default=list) + "\n")
    return RearrangeTrainResult(out, tuple(curve), planner_eval, random_eval, pairs)


def check_held_out(pool: Sequence[Scenario], evaluation: Sequence[Scenario], target: str) -> None:
    """Refuse evaluation instances that are also training instances (by content: a renamed copy is one too).

    Raises:
        ConfigError: Naming ``eval_scenarios`` and the first shared instance.
    """
    trained = {sc.digest() for sc in pool}
    shared = [sc.name for sc in evaluation if sc.digest() in trained]
    if shared:
        raise ConfigError(
            f"train-rearrange: eval_scenarios {target!r} holds {len(shared)} instance(s) of the training pool "
            f"({shared[0]}); evaluate on instances never trained on"
        )


def _write_curve(out: Path, curve: Sequence[CurvePoint], planner: Evaluation, random: Evaluation) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["steps", "minutes", "success_rate", "mean_push_m", "mean_transit_m"])
    for p in curve:
        e = p.evaluation
        w.writerow([p.steps, f"{p.minutes:.2f}", f"{e.success_rate:.4f}", f"{e.mean_push_m:.3f}",
                    f"{e.mean_transit_m:.3f}"])  # fmt: skip
    atomic_write_text(out / "curve.csv", buf.getvalue())
    steps = [p.steps for p in curve]
    save_curves_picture(
        {
            "success rate": (steps, [p.evaluation.success_rate for p in curve]),
            "mean push [m]": (steps, [p.evaluation.mean_push_m for p in curve]),
        },
        out / "curve.png",
        "PPO steps (after the warm start)",
        title=f"MaskablePPO; planner's choice {planner.success_rate:.2f}, random {random.success_rate:.2f}",
    )
