"""Learning commands: ``traces`` and ``train-scorer`` (learned scoring), ``train-rearrange`` (task-level RL)."""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from scripts.args import add_batch_arguments, check_batch_arguments, non_negative_int, positive_float, positive_int
from scripts.scenario_cmd import TARGET_HELP


def register(sub: Any) -> None:
    """Add ``traces`` and ``train-scorer`` to the sub-parsers of ``relopush``."""
    t = sub.add_parser(
        "traces",
        help="record search traces of a planner on instance suites (training data of the learned scorer)",
        description="Plan every instance of the suites with a PT-graph planner and the search's trace callback, "
        "and write one trace file per instance, DIR/<instance>.json (per node: the features of every box, the "
        "candidates built, which were tried and how they ended, the cost-to-go of the final plan), and "
        "DIR/index.csv. A rerun skips the instances already traced. Train on generated training families "
        "(gen-train); the published and gen-eval-* families are for evaluation.",
    )
    t.add_argument("--suite", nargs="+", required=True, metavar="TARGET", help="instance suites: " + TARGET_HELP)
    t.add_argument("--planner", default="boss", metavar="NAME", help="PT-graph planner to trace (default boss)")
    t.add_argument("--time-limit", type=positive_float, metavar="S",
                   help="planning budget per instance, seconds (default: the planner's)")  # fmt: skip
    t.add_argument("--limit", type=positive_int, metavar="N", help="only the first N instances of each suite")
    t.add_argument("--out", required=True, metavar="DIR", help="output folder (created; reused to resume)")
    add_batch_arguments(t)
    t.set_defaults(handler=run_traces_cmd)

    s = sub.add_parser(
        "train-scorer",
        help="train the learned candidate scorer on search traces",
        description="Train the set model of agents/learning/scorer.py on a folder of traces (relopush traces) and "
        "write DIR/scorer.pt (state_dict), DIR/scorer.json (architecture, feature normalisation, settings, the data "
        "and this command, validation metrics: top-1/top-3 agreement with the planner's choices) and DIR/curve.png. "
        "Deterministic for the seed of the configuration.",
    )
    s.add_argument("--traces", required=True, metavar="DIR", help="folder of trace files")
    s.add_argument("--config", default="scorer", metavar="YAML",
                   help="training settings: a name of configs/train/ or a YAML file (default: scorer)")  # fmt: skip
    s.add_argument("--out", required=True, metavar="DIR", help="model folder to write")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(handler=run_train_scorer_cmd)

    r = sub.add_parser(
        "train-rearrange",
        help="train MaskablePPO on relopush/Rearrange-v0 (the choice of the next box)",
        description="Train sb3-contrib's MaskablePPO on relopush/Rearrange-v0, first cloning a teacher's choices "
        "on rollouts (bc_episodes; bc_teacher: the planner's first choice in each state, or the delivery order of "
        "its whole search), then PPO until total_steps or max_minutes; evaluate on instances never trained "
        "on (eval_scenarios) beside the planner's choice and a random choice, and write DIR/model.zip, "
        "DIR/curve.csv, DIR/curve.png and DIR/run.json.",
    )
    r.add_argument("--config", default="rearrange", metavar="YAML",
                   help="training settings: a name of configs/train/ or a YAML file (default: rearrange)")  # fmt: skip
    r.add_argument("--out", required=True, metavar="DIR", help="run folder to write")
    r.add_argument("--total-steps", type=positive_int, metavar="N", help="override total_steps")
    r.add_argument("--max-minutes", type=positive_float, metavar="M", help="override max_minutes")
    r.add_argument("--seed", type=non_negative_int, metavar="S",
                   help="override seed (of the policy, the rollouts' instances and the batch order)")  # fmt: skip
    r.set_defaults(handler=run_train_rearrange_cmd)


def run_traces_cmd(args: argparse.Namespace) -> int:
    """Trace with a progress bar and print what was written."""
    from tqdm import tqdm

    from scripts.traces import run_traces

    check_batch_arguments(args)
    with tqdm(desc="traces", unit="instance", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = run_traces(
            args.suite, args.out, args.planner, args.time_limit, args.limit, args.jobs, progress, args.backend,
            args.address,
        )  # fmt: skip
    print(f"{outcome.ran} traced, {outcome.skipped} already done; {outcome.solved} solved in {outcome.out_dir}")
    print(f"wrote {outcome.out_dir}/*.json and {outcome.out_dir / 'index.csv'}")
    return 0


def run_train_scorer_cmd(args: argparse.Namespace) -> int:
    """Train, print the validation metrics, say where the model is."""
    from tqdm import tqdm

    from agents.learning.scorer import load_scorer_config, train_scorer

    config = load_scorer_config(args.config)
    command = "relopush " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["train-scorer"] else ""
    with tqdm(total=config.epochs, desc="train-scorer", unit="epoch", disable=args.no_progress) as bar:

        def progress(epoch: int, epochs: int, loss: float, top1: float) -> None:
            bar.set_postfix(loss=f"{loss:.3f}", top1=f"{top1:.2f}")
            bar.update(1)

        result = train_scorer(args.traces, args.out, config, progress, command)
    m = result.metrics
    print(f"{result.n_train} training nodes, {result.n_validation} validation nodes")
    print(
        f"validation: box top-1 {m.box_top1:.3f}, top-3 {m.box_top3:.3f}, candidate top-1 {m.candidate_top1:.3f}, "
        f"cost-to-go MAE {m.cost_mae_m:.2f} m (cheapest-candidate order: top-1 {m.first_choice_top1:.3f}); "
        f"first wave holds the choice needing a prerelocation: {m.prerelocation_top1:.3f}; "
        f"box-cost MAE {m.box_cost_mae_m:.2f} m"
    )
    print(f"wrote {result.out_dir}/scorer.pt, scorer.json, curve.png")
    return 0


def run_train_rearrange_cmd(args: argparse.Namespace) -> int:
    """Train, printing each evaluation."""
    from agents.learning.task_policy import CurvePoint, load_rearrange_train_config, train_rearrange

    overrides = {
        k: v
        for k, v in (("total_steps", args.total_steps), ("max_minutes", args.max_minutes), ("seed", args.seed))
        if v is not None
    }
    config = load_rearrange_train_config(args.config, **overrides)
    command = "relopush " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["train-rearrange"] else ""

    def progress(point: CurvePoint) -> None:
        e = point.evaluation
        print(
            f"  {point.steps:6d} steps, {point.minutes:6.1f} min: success {e.success_rate:.2f}, "
            f"mean push {e.mean_push_m:.2f} m",
            flush=True,
        )

    result = train_rearrange(args.out, config, progress, command)
    print(
        f"planner's choice: success {result.planner.success_rate:.2f}, mean push {result.planner.mean_push_m:.2f} m;"
        f" random: success {result.random.success_rate:.2f}; {result.bc_pairs} cloned choices"
    )
    print(f"wrote {result.out_dir}/model.zip, curve.csv, curve.png, run.json")
    return 0
