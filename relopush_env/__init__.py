"""relopush_env: the push world of relopush (geometry, scenarios, physics, rendering, Gymnasium envs).

``import relopush_env`` registers the ``relopush/...`` Gymnasium environments (string entry points and JSON-able
keyword arguments: nothing heavy is imported until an environment is made) and imports no torch: ``Push-v0``,
``PushOne-v0``, the RL presets ``PushFew-v0``, ``PushFewDense-v0`` and ``PushFewCurriculum-v0``
(:mod:`relopush_env.envs.push_few`), and ``Rearrange-v0``. ``relopush/Rearrange-v0`` is the planner
seen as an environment: it lives above the planner (:mod:`agents.rearrange`) and is registered here by name only,
so this package never imports the planner or the agents.
"""

from __future__ import annotations

__version__ = "0.1.0"


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    few = "relopush_env.envs.push_few:PushFewEnv"
    envs: tuple[tuple[str, str, int, dict[str, str]], ...] = (
        ("relopush/Push-v0", "relopush_env.envs.push:PushEnv", 12000, {}),
        ("relopush/PushOne-v0", "relopush_env.envs.push_one:PushOneEnv", 50, {}),
        # The RL presets (relopush_env.envs.push_few): one class, a configuration file each.
        ("relopush/PushFew-v0", few, 300, {"config": "push_few"}),
        ("relopush/PushFewDense-v0", few, 300, {"config": "push_few_dense"}),
        ("relopush/PushFewCurriculum-v0", few, 300, {"config": "push_few_curriculum"}),
        ("relopush/Rearrange-v0", "agents.rearrange:RearrangeEnv", 64, {}),
    )
    for env_id, entry_point, max_steps, kwargs in envs:
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps, kwargs=kwargs)


_register()
