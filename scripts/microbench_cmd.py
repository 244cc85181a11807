"""``relopush microbench ...``: micro-benchmarks of the building blocks (see BENCHMARKS.md)."""

from __future__ import annotations

from typing import Any


def register(sub: Any) -> None:
    """Add the ``microbench`` command group to the sub-parsers of ``relopush``."""
    p = sub.add_parser(
        "microbench",
        help="micro-benchmarks of building blocks (Dubins core, ...)",
        description="Micro-benchmarks of the building blocks; the figures go to BENCHMARKS.md.",
    )
    p.add_subparsers(dest="microbench_command", metavar="SUBCOMMAND", required=True)
