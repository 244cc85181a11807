"""``relopush demos`` and ``relopush train-bc``: expert demonstration datasets, and behaviour cloning on them."""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from scripts.args import (
    add_batch_arguments,
    check_batch_arguments,
    json_mapping,
    non_negative_int,
    positive_float,
    positive_int,
)
from scripts.scenario_cmd import TARGET_HELP


def register(sub: Any) -> None:
    """Add ``demos`` and ``train-bc`` to the sub-parsers of ``relopush``."""
    d = sub.add_parser(
        "demos",
        help="record expert demonstrations (the planner's plans executed in physics) as a Minari dataset",
        description="Execute planner plans with the expert in an environment and record every step (observation, "
        "action, reward, terminated, truncated; infos is_success, plan, step, role) with the plan and the instance "
        "of each episode. Episodes go to DIR/episodes/ (resumable: a rerun skips them; DIR/index.csv lists them); "
        "when all are recorded the Minari dataset is built into DIR/minari (MINARI_DATASETS_PATH). Push-v0: one "
        "episode per instance of --suite (train on gen-train; the published and gen-eval-* families are for "
        "evaluation). PushOne-v0: --episodes N on the environment's own placements of seeds --seed, --seed + 1, "
        "... (below 1,000,000: higher seeds are evaluation seeds).",
    )
    d.add_argument("--env", required=True, metavar="ID",
                   help="relopush/Push-v0 (with --suite) or relopush/PushOne-v0 (with --episodes)")  # fmt: skip
    d.add_argument("--env-kwargs", type=json_mapping, default={}, metavar="JSON",
                   help="keyword arguments of gymnasium.make for the environment, a JSON object, e.g. "
                   "'{\"obs_type\": \"pixels\"}' to record top-down images (pixels_agent_pos: with the robot state; "
                   "observation_width, observation_height: their size); Push-v0's scenario and max_boxes come from "
                   "the tasks")  # fmt: skip
    which = d.add_mutually_exclusive_group(required=True)
    which.add_argument("--suite", nargs="+", metavar="TARGET", help="instance suites (Push-v0): " + TARGET_HELP)
    which.add_argument("--episodes", type=positive_int, metavar="N", help="episodes (PushOne-v0)")
    d.add_argument("--seed", type=non_negative_int, default=0, metavar="S",
                   help="first seed of the PushOne episodes (default 0)")  # fmt: skip
    d.add_argument("--limit", type=positive_int, metavar="N", help="only the first N instances of each suite")
    d.add_argument("--time-limit", type=positive_float, metavar="S",
                   help="planning budget per Push-v0 instance, seconds (default: the planner's)")  # fmt: skip
    d.add_argument("--expert", metavar="YAML",
                   help="expert settings: a name of configs/agents/ or a YAML file (default: expert for Push-v0, "
                   "push_one_expert for PushOne-v0)")  # fmt: skip
    d.add_argument("--dataset-id", metavar="ID",
                   help="Minari dataset id namespace/name-vN (default relopush/push-expert-v0 or "
                   "relopush/push-one-expert-v0)")  # fmt: skip
    d.add_argument("--out", required=True, metavar="DIR", help="output folder (created; reused to resume)")
    add_batch_arguments(d)
    d.set_defaults(handler=run_demos_cmd)

    b = sub.add_parser(
        "train-bc",
        help="behaviour cloning: train an SB3 SAC actor on a demonstrations dataset",
        description="Train the actor of an SB3 SAC + HER model (MultiInputPolicy for the dataset's environment) to "
        "reproduce the expert's actions of a demonstrations folder (relopush demos), evaluate its success rate on "
        "held-out seeds, and write DIR/model.zip (SAC.load opens it and can keep training), DIR/bc.json (settings, "
        "data, this command, figures), DIR/curve.csv and DIR/curve.png. Deterministic for the seed of the "
        "configuration.",
    )
    b.add_argument("--dataset", required=True, metavar="DIR", help="a demonstrations folder (relopush demos --out)")
    b.add_argument("--config", default="bc", metavar="YAML",
                   help="training settings: a name of configs/train/ or a YAML file (default: bc)")  # fmt: skip
    b.add_argument("--out", required=True, metavar="DIR", help="model folder to write")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.set_defaults(handler=run_train_bc_cmd)


def run_demos_cmd(args: argparse.Namespace) -> int:
    """Record with a progress bar and print what the dataset holds."""
    from tqdm import tqdm

    from agents.control.execution import load_expert_config
    from agents.demos import check_env_id, load_push_one_expert_config, push_one_tasks, push_tasks
    from relopush_env.errors import RelopushError
    from scripts.demos import record_demos

    check_batch_arguments(args)
    env_id = check_env_id(args.env)
    if env_id == "relopush/PushOne-v0":
        if args.suite or args.limit is not None or args.time_limit is not None:
            raise RelopushError("relopush/PushOne-v0 draws its own placements: use --episodes N (and --seed)")
        config = load_push_one_expert_config(args.expert or "push_one_expert")
        tasks = push_one_tasks(args.episodes, args.seed, config, env_kwargs=args.env_kwargs)
    else:
        if args.episodes is not None:
            raise RelopushError("relopush/Push-v0 episodes are the instances of --suite TARGET...")
        tasks = push_tasks(args.suite, args.limit, load_expert_config(args.expert or "expert"), args.time_limit,
                           env_kwargs=args.env_kwargs)  # fmt: skip
    with tqdm(desc="demos", unit="episode", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = record_demos(tasks, args.out, args.dataset_id, args.jobs, progress, args.backend, args.address)
    print(f"{outcome.recorded} recorded, {outcome.skipped} already done, {outcome.failed} without an episode")
    if outcome.dataset_id is None:
        print(f"no episode to build a dataset from; see {outcome.out_dir / 'index.csv'}")
        return 1
    rate = outcome.successes / outcome.episodes
    print(f"{outcome.dataset_id}: {outcome.episodes} episodes, {outcome.steps} steps, expert success {rate:.3f}")
    print(f"wrote {outcome.dataset_dir} (load: agents.demos.load_demos({str(outcome.out_dir)!r}))")
    return 0


def run_train_bc_cmd(args: argparse.Namespace) -> int:
    """Train, print the held-out success rate, say where the model is."""
    from tqdm import tqdm

    from agents.learning.bc import load_bc_config, train_bc

    config = load_bc_config(args.config)
    command = "relopush " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["train-bc"] else ""
    with tqdm(total=config.epochs, desc="train-bc", unit="epoch", disable=args.no_progress) as bar:

        def progress(epoch: int, loss: float, success: float | None) -> None:
            shown = {"loss": f"{loss:.4f}"} | ({"success": f"{success:.2f}"} if success is not None else {})
            bar.set_postfix(shown)
            bar.update(1)

        result = train_bc(args.dataset, args.out, config, progress, command)
    e = result.evaluation
    print(f"{result.n_episodes} episodes, {result.n_steps} steps; trained in {result.train_time_s:.0f} s")
    print(
        f"held-out success {e.success_rate:.3f} on {e.episodes} episodes from seed {config.eval_seed} "
        f"(mean length {e.mean_length:.1f} steps)"
    )
    print(f"wrote {result.out_dir}/model.zip, bc.json, curve.csv, curve.png")
    return 0
