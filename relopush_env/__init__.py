"""relopush_env: the push world of relopush (geometry, scenarios, physics, rendering, Gymnasium envs).

``import relopush_env`` registers the ``relopush/...`` Gymnasium environments (string entry points and JSON-able
keyword arguments: nothing heavy is imported until an environment is made) and imports no torch: ``Push-v0``,
``PushOne-v0``, the RL presets ``PushFew-v0``, ``PushFewDense-v0`` and ``PushFewCurriculum-v0``
(:mod:`relopush_env.envs.push_few`), and ``Rearrange-v0``. ``relopush/Rearrange-v0`` is the planner
seen as an environment: it lives above the planner (:mod:`agents.rearrange`) and is registered here by name only,
so this package never imports the planner or the agents.

The registration does not import Gymnasium either: the planner imports this package for its geometry and
scenarios and must run without Gymnasium (docs/design.md, section 4). When Gymnasium is already loaded the ids are
registered at once; otherwise they are registered the moment Gymnasium finishes loading, so that
``import relopush_env`` followed by ``gymnasium.make("relopush/Push-v0")`` works either way.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence
from types import ModuleType

__version__ = "0.1.0"

_FEW = "relopush_env.envs.push_few:PushFewEnv"
#: Every registered id: entry point, episode step limit, keyword arguments.
ENVIRONMENTS: tuple[tuple[str, str, int, dict[str, str]], ...] = (
    ("relopush/Push-v0", "relopush_env.envs.push:PushEnv", 12000, {}),
    ("relopush/PushOne-v0", "relopush_env.envs.push_one:PushOneEnv", 50, {}),
    # The RL presets (relopush_env.envs.push_few): one class, a configuration file each.
    ("relopush/PushFew-v0", _FEW, 300, {"config": "push_few"}),
    ("relopush/PushFewDense-v0", _FEW, 300, {"config": "push_few_dense"}),
    ("relopush/PushFewCurriculum-v0", _FEW, 300, {"config": "push_few_curriculum"}),
    ("relopush/Rearrange-v0", "agents.rearrange:RearrangeEnv", 64, {}),
)


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point, max_steps, kwargs in ENVIRONMENTS:
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps, kwargs=kwargs)


class _RegisterOnGymnasiumImport(importlib.abc.MetaPathFinder):
    """Finds ``gymnasium`` like the other finders would and registers the ids once its module has executed."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)  # once: the real finders take it from here
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        run = spec.loader.exec_module

        def exec_module(module: ModuleType) -> None:
            run(module)
            _register()

        # The spec's own loader object, so that the module keeps its ordinary loader and resources.
        spec.loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


if "gymnasium" in sys.modules:
    _register()
elif not any(isinstance(f, _RegisterOnGymnasiumImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterOnGymnasiumImport())
