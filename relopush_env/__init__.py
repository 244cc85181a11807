"""relopush_env: the push world of relopush (geometry, scenarios, physics, rendering, Gymnasium envs).

``import relopush_env`` registers the ``relopush/...`` Gymnasium environments (string entry points: nothing
heavy is imported until an environment is made) and imports no torch.
"""

from __future__ import annotations

__version__ = "0.1.0"
