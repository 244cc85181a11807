"""``relopush microbench rearrange``: Rearrange-v0 steps per second and memory (BENCHMARKS.md, Rearrange-v0)."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import positive_int


def register(sub: Any) -> None:
    """Add the ``rearrange`` micro-benchmark to the ``microbench`` sub-parsers."""
    p = sub.add_parser(
        "rearrange",
        help="relopush/Rearrange-v0 steps per second with random masked actions, its cache and resident memory",
        description="Step relopush/Rearrange-v0 with slots drawn uniformly from the action mask (episodes that "
        "end are reset inside the timing) and print the steps per second (wall and cpu), the new states planned, "
        "the size of the environment's cache and the process's resident memory at the start and the end.",
    )
    p.add_argument("--steps", type=positive_int, default=200, metavar="N", help="steps to take (default 200)")
    p.add_argument("--scenario", default="gen-train-6-8#0:64", metavar="TARGET",
                   help="instance pool (default gen-train-6-8#0:64, the environment's own)")  # fmt: skip
    p.add_argument("--cache-mb", type=float, default=None, metavar="MB",
                   help="the environment's cache budget, megabytes (default: configs/env/rearrange.yaml's; "
                   "0: nothing kept between states)")  # fmt: skip
    p.add_argument(
        "--seed", type=int, default=0, metavar="S", help="seed of the first reset and the actions (default 0)"
    )
    p.add_argument("--planning", choices=("fresh", "episode"), default="fresh",
                   help="the environment's planning: fresh (every state planned alone, every box realised; the "
                   "default) or episode (an episode planned as one search, only the chosen box realised)")  # fmt: skip
    p.add_argument("--profile", metavar="FILE", help="write a cProfile of the steps to FILE (pstats format)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print its figures."""
    from agents.rearrange import load_rearrange_config
    from scripts.benchmarks.rearrange import bench_rearrange

    cache_mb = load_rearrange_config().cache_mb if args.cache_mb is None else args.cache_mb
    result = bench_rearrange(args.steps, args.scenario, cache_mb, args.seed, args.profile, args.planning)
    print("\n".join(result.lines()))
    return 0
