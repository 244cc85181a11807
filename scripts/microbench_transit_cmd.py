"""``relopush microbench transit``: the transit planner on queries like the ones the search asks (BENCHMARKS.md)."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import int_in


def register(sub: Any) -> None:
    """Add the ``transit`` micro-benchmark to the ``microbench`` sub-parsers."""
    p = sub.add_parser(
        "transit",
        help="transit planner (hybrid A* with Reeds-Shepp) on boss-13 queries",
        description="Time the transit planner on queries drawn from boss-13 instances: from the robot start and "
        "from contact poses at box goals to pre-push poses of other boxes, every box an obstacle. Prints world "
        "build times, query times of successes and failures, the success rate and expansions.",
    )
    p.add_argument("--instances", type=int_in(1, 100), default=20, metavar="N",
                   help="first N boss-13 instances (default 20, at most the 100 of the family)")  # fmt: skip
    p.add_argument("--queries-per-instance", type=int_in(1, 10_000), default=10, metavar="K",
                   help="queries drawn per instance (default 10, at most 10000)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of the query draw (default 0)")
    p.add_argument("--config", metavar="YAML", help="a TransitConfig YAML file (default: the built-in defaults)")
    p.add_argument("--profile", metavar="FILE", help="write a cProfile of the queries to FILE (pstats format)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Draw the queries, plan them, print the figures."""
    from pathlib import Path

    from planner.motion.transit import TransitConfig
    from relopush_env.config import from_mapping, read_yaml_mapping
    from relopush_env.errors import ConfigError
    from scripts.benchmarks.transit import bench_transit

    if args.instances < 1 or args.queries_per_instance < 1:
        raise ConfigError("--instances and --queries-per-instance must be >= 1")
    config = TransitConfig()
    if args.config:
        path = Path(args.config)
        config = from_mapping(TransitConfig, read_yaml_mapping(path), where=str(path))
    result = bench_transit(args.instances, args.queries_per_instance, args.seed, config, args.profile)
    print("\n".join(result.lines()))
    return 0
