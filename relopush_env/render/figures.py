"""Writing matplotlib figures to files (format from the suffix), atomically.

Figures are built without pyplot state (``matplotlib.figure.Figure``), so no display is needed.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

from relopush_env.files import atomic_write_bytes

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write a figure to ``path`` (format from the suffix: png, pdf, svg), atomically."""
    p = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=p.suffix.lstrip(".").lower() or "png", bbox_inches="tight")
    return atomic_write_bytes(p, buf.getvalue())
