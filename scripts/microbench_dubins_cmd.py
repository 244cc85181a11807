"""``relopush microbench dubins``: the vectorised Dubins core against a Python loop of OMPL calls (BENCHMARKS.md)."""

from __future__ import annotations

import argparse
from typing import Any

from scripts.args import int_in, positive_float, positive_int

#: The most pairs of one run (their arrays take about 1 kB a pair through the batch).
MAX_PAIRS = 10_000_000


def register(sub: Any) -> None:
    """Add the ``dubins`` micro-benchmark to the ``microbench`` sub-parsers."""
    p = sub.add_parser(
        "dubins",
        help="Dubins core (shortest_length, shortest) against a Python loop of OMPL distance calls",
        description="Draw random start/goal pairs in the 4 x 5.2 m workspace, time "
        "planner.motion.dubins.shortest_length "
        "and planner.motion.dubins.shortest on the whole batch and two Python loops of OMPL "
        "DubinsStateSpace.distance on the same pairs (one sets two states per pair, one runs over states "
        "built before timing; best of --repeat rounds), and print pairs per second, the speed-ups and the "
        "largest relative length difference to OMPL. Needs OMPL: pip install 'relopush[test]'.",
    )
    p.add_argument("--pairs", type=int_in(1, MAX_PAIRS), default=100_000, metavar="N",
                   help=f"number of pairs (default 100000, at most {MAX_PAIRS:,})")  # fmt: skip
    p.add_argument(
        "--radius", type=positive_float, default=1.43, metavar="M", help="turning radius in metres (default 1.43)"
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random pairs (default 0)")
    p.add_argument(
        "--repeat", type=positive_int, default=5, metavar="K", help="timed rounds; the best is reported (default 5)"
    )
    p.set_defaults(handler=run_dubins)


def run_dubins(args: argparse.Namespace) -> int:
    """Run the benchmark and print its figures."""
    from scripts.benchmarks.dubins import bench_dubins, machine_line

    res = bench_dubins(pairs=args.pairs, radius=args.radius, seed=args.seed, repeat=args.repeat)
    print(
        f"Dubins core: {res.pairs} random pairs in the 4 x 5.2 m workspace, radius {res.radius} m, "
        f"seed {res.seed}, best of {res.repeat}"
    )
    print(f"machine: {machine_line()}")
    rows = [
        ("shortest_length", res.shortest_length_s),
        ("shortest", res.shortest_s),
        ("OMPL loop", res.ompl_loop_s),
        ("OMPL distance calls", res.ompl_calls_s),
    ]
    print(f"  {'':<20} {'M pairs/s':>9} {'ms':>8} {'vs OMPL loop':>13} {'vs OMPL calls':>14}")
    for name, seconds in rows:
        print(
            f"  {name:<20} {res.rate(seconds) / 1e6:9.3f} {seconds * 1e3:8.1f} "
            f"{res.ompl_loop_s / seconds:12.1f}x {res.ompl_calls_s / seconds:13.1f}x"
        )
    print("  (OMPL loop: set two states per pair, then distance; OMPL distance calls: states built before timing)")
    print(f"  max relative length difference to OMPL: {res.max_rel_diff:.1e}")
    return 0
