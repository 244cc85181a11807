"""``relopush microbench env``: environment steps per second with random actions (BENCHMARKS.md)."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import positive_int


def register(sub: Any) -> None:
    """Add the ``env`` micro-benchmark to the ``microbench`` sub-parsers."""
    p = sub.add_parser(
        "env",
        help="relopush/Push-v0 steps per second with random actions (one process, and AsyncVectorEnv of 2)",
        description="Step relopush/Push-v0 with random actions for each box count (8, 10, 12, 13: BOSS family "
        "instances drawn per reset; other counts: generated instances), first one environment in this process, "
        "then an AsyncVectorEnv of two copies, and print steps per second. Episode ends reset inside the timing.",
    )
    p.add_argument("--boxes", type=_counts, default=(1, 8, 13), metavar="N,N,..",
                   help="box counts, comma-separated (default 1,8,13)")  # fmt: skip
    p.add_argument("--steps", type=positive_int, default=2000, metavar="N",
                   help="steps per environment copy (default 2000)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of resets and actions (default 0)")
    p.set_defaults(handler=run_env)


def _counts(text: str) -> tuple[int, ...]:
    return tuple(positive_int(part.strip()) for part in text.split(",") if part.strip()) or (positive_int(text),)


def run_env(args: argparse.Namespace) -> int:
    """Run the benchmark and print its figures."""
    from scripts.benchmarks.env import bench_env, machine_line

    print(f"relopush/Push-v0, random actions, {args.steps} steps per copy, seed {args.seed}")
    print(f"machine: {machine_line()}")
    print(f"  {'setting':<24} {'1 env steps/s':>14} {'resets':>7} {'async x2 steps/s':>17}")
    for n in args.boxes:
        res = bench_env(n, args.steps, args.seed)
        print(f"  {res.label:<24} {res.single_steps_per_s:14.0f} {res.single_resets:7d} {res.async2_steps_per_s:17.0f}")
    return 0
