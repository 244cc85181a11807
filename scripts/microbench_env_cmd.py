"""``relopush microbench env``: see BENCHMARKS.md."""

from __future__ import annotations

from typing import Any


def register(sub: Any) -> None:
    """Add the ``env`` micro-benchmark to the ``microbench`` sub-parsers (work in progress)."""
