"""``relopush microbench transit``: see BENCHMARKS.md."""

from __future__ import annotations

from typing import Any


def register(sub: Any) -> None:
    """Add the ``transit`` micro-benchmark to the ``microbench`` sub-parsers (work in progress)."""
