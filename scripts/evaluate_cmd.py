"""``relopush evaluate``: planners and task-level policies side by side on the same instances."""

from __future__ import annotations

import argparse
from typing import Any

from relopush_env.errors import RelopushError
from scripts.args import add_batch_arguments, check_batch_arguments, name_list, positive_int
from scripts.scenario_cmd import TARGET_HELP

#: The environment of the low-level comparison (agents.evaluation.low_level.LOW_LEVEL_ENV; spelled out so that the
#: command line loads no agent code before it runs).
LOW_LEVEL_ENV = "relopush/PushOne-v0"


def register(sub: Any) -> None:
    """Add ``evaluate`` to the sub-parsers of ``relopush``."""
    e = sub.add_parser(
        "evaluate",
        help="compare planners and task-level policies on instance suites",
        description="Evaluate every agent on every instance of the suites and write DIR/evaluation.csv (one row "
        "per instance and agent: success, decision time, pushing and total length; executed success and final "
        "errors with --physics), DIR/report.md (a table per family) and DIR/report.png. Agents: planner names "
        "(boss, boss-learned, relopush-b, ...), maskable-ppo:PATH (a relopush train-rearrange run), "
        "planner-choice (the planner's first choice at every state, no backtracking) and random (a uniform "
        "choice among the realisable boxes). A rerun skips the rows already there. With --env relopush/PushOne-v0 "
        "it compares low-level policies on the same --episodes instead (agents: expert, sac:PATH for a SAC + HER "
        "or behaviour-cloning model.zip, random, straight, steer-to-goal) and writes DIR/low_level.csv and "
        "DIR/low_level.md.",
    )
    e.add_argument("--suite", nargs="+", metavar="TARGET", help="instance suites (task level): " + TARGET_HELP)
    e.add_argument("--env", choices=("relopush/Rearrange-v0", LOW_LEVEL_ENV), default="relopush/Rearrange-v0",
                   help="the level compared: task-level choices on instance suites (default) or low-level "
                   "policies on PushOne-v0 episodes")  # fmt: skip
    e.add_argument("--episodes", type=positive_int, default=500, metavar="N",
                   help="PushOne-v0 episodes per agent (default 500)")  # fmt: skip
    e.add_argument("--seed", type=int, default=2_000_000, metavar="S",
                   help="seed of the first PushOne-v0 episode (default 2000000, never a training seed)")  # fmt: skip
    e.add_argument("--agents", type=name_list, required=True, metavar="A,B", help="comma-separated agents")
    e.add_argument("--limit", type=positive_int, metavar="N", help="only the first N instances of each suite")
    e.add_argument("--physics", action="store_true",
                   help="also execute each plan (or each macro step) in relopush/Push-v0 with the expert")  # fmt: skip
    e.add_argument("--scorer", metavar="DIR", help="learned scorer of boss-learned (default: the shipped model)")
    e.add_argument("--out", required=True, metavar="DIR", help="output folder (created; reused to resume)")
    add_batch_arguments(e)
    e.set_defaults(handler=run_evaluate_cmd)


def run_evaluate_cmd(args: argparse.Namespace) -> int:
    """Evaluate with a progress bar and print where the report is."""
    from tqdm import tqdm

    from scripts.benchmarks.evaluation import run_evaluation

    check_batch_arguments(args)
    if args.env == LOW_LEVEL_ENV:
        return _run_low_level(args)
    if not args.suite:
        raise RelopushError("--suite is needed for the task level (or --env relopush/PushOne-v0)")
    with tqdm(desc="evaluate", unit="run", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = run_evaluation(
            args.suite, args.agents, args.out, args.limit, args.physics, args.jobs, progress, args.scorer,
            args.backend, args.address,
        )  # fmt: skip
    solved = sum(1 for r in outcome.rows if r["success"] == "1")
    print(f"{outcome.ran} run, {outcome.skipped} already done; {solved}/{len(outcome.rows)} solved")
    out = outcome.out_dir
    print(f"wrote {out / 'evaluation.csv'}, {out / 'report.md'}, {out / 'report.png'}")
    return 0


def _run_low_level(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from agents.demos import EVAL_SEEDS_FROM
    from scripts.benchmarks.evaluation import run_low_level_evaluation

    if args.seed < EVAL_SEEDS_FROM:
        raise RelopushError(
            f"--seed {args.seed}: seeds below {EVAL_SEEDS_FROM:,} are training seeds of the demonstrations"
        )
    with tqdm(desc="evaluate", unit="agent", disable=args.no_progress) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        outcome = run_low_level_evaluation(
            args.agents, args.out, args.episodes, args.seed, args.jobs, progress, args.backend, args.address
        )
    print(f"{outcome.ran} run, {outcome.skipped} already done")
    print(f"wrote {outcome.out_dir / 'low_level.csv'}, {outcome.out_dir / 'low_level.md'}")
    return 0
