"""``relopush microbench ...``: micro-benchmarks of the building blocks (see BENCHMARKS.md)."""

from __future__ import annotations

from typing import Any

from scripts import microbench_dubins_cmd, microbench_env_cmd, microbench_rearrange_cmd, microbench_transit_cmd


def register(sub: Any) -> None:
    """Add the ``microbench`` command group to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "microbench",
        help="micro-benchmarks of building blocks (Dubins core, transit planner, env steps, Rearrange-v0)",
        description="Micro-benchmarks of the building blocks; the figures go to BENCHMARKS.md.",
    )
    msub = p.add_subparsers(dest="microbench_command", metavar="SUBCOMMAND", required=True)
    for module in (microbench_dubins_cmd, microbench_transit_cmd, microbench_env_cmd, microbench_rearrange_cmd):
        module.register(msub)
