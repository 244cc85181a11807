"""Sub-commands of ``relopush`` (work in progress)."""

from __future__ import annotations

from typing import Any


def register(sub: Any) -> None:
    """Add this module's sub-commands to the sub-parsers of ``relopush``."""
