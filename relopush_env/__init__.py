"""relopush_env: the push world of relopush (geometry, scenarios, physics, rendering, Gymnasium envs).

``import relopush_env`` registers the ``relopush/...`` Gymnasium environments (string entry points and JSON-able
keyword arguments: nothing heavy is imported until an environment is made) and imports no torch: ``Push-v0``,
``PushOne-v0``, the RL presets ``PushFew-v0``, ``PushFewDense-v0`` and ``PushFewCurriculum-v0``
(:mod:`relopush_env.envs.push_few`), and ``Rearrange-v0``. ``relopush/Rearrange-v0`` is the planner
seen as an environment: it lives above the planner (:mod:`agents.rearrange`) and is registered here by name only,
so this package never imports the planner or the agents.

Every id also has a ``vector_entry_point`` (``gymnasium.make_vec(id, n)``, and ``vectorization_mode=
"vector_entry_point"``): :class:`relopush_env.envs.vector.PushVectorEnv` for the push environments, copies in
worker processes (``gymnasium.vector.AsyncVectorEnv``) for ``Rearrange-v0``, whose steps are planner calls.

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
from typing import NamedTuple

__version__ = "0.1.0"


class Registration(NamedTuple):
    """One registered id: string entry points (nothing is imported before a make) and JSON-able kwargs."""

    id: str
    entry_point: str
    #: ``gymnasium.make_vec``'s constructor for the id (``num_envs`` and the keyword arguments of the copies).
    vector_entry_point: str
    max_episode_steps: int
    kwargs: dict[str, str]


_FEW = "relopush_env.envs.push_few:PushFewEnv"
_VECTOR = "relopush_env.envs.vector:"
#: Every registered id.
ENVIRONMENTS: tuple[Registration, ...] = (
    Registration("relopush/Push-v0", "relopush_env.envs.push:PushEnv", _VECTOR + "make_push", 12000, {}),
    Registration("relopush/PushOne-v0", "relopush_env.envs.push_one:PushOneEnv", _VECTOR + "make_push_one", 50, {}),
    # The RL presets (relopush_env.envs.push_few): one class, a configuration file each.
    Registration("relopush/PushFew-v0", _FEW, _VECTOR + "make_push_few", 300, {"config": "push_few"}),
    Registration("relopush/PushFewDense-v0", _FEW, _VECTOR + "make_push_few_dense", 300, {"config": "push_few_dense"}),
    Registration(
        "relopush/PushFewCurriculum-v0",
        _FEW,
        _VECTOR + "make_push_few_curriculum",
        300,
        {"config": "push_few_curriculum"},
    ),
    Registration("relopush/Rearrange-v0", "agents.rearrange:RearrangeEnv", "agents.rearrange:make_vector_env", 64, {}),
)


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    for r in ENVIRONMENTS:
        if r.id not in registry:
            register(
                id=r.id,
                entry_point=r.entry_point,
                vector_entry_point=r.vector_entry_point,
                max_episode_steps=r.max_episode_steps,
                kwargs=r.kwargs,
            )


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
