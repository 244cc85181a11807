"""``relopush/Rearrange-v0`` in RLlib's action-masking layout, and PPO configured for it (docs/design.md 6b).

RLlib's new API stack masks actions inside the model, not through a method of the environment: the action-masking
RLModule of RLlib's examples (``ActionMaskingTorchRLModule``) reads a ``Dict`` observation with two keys,
``observations`` (what its networks see) and ``action_mask`` (1.0 for a legal action), and adds the log of the mask
to the action logits, so that an illegal slot is never sampled. Rearrange-v0 itself observes ``boxes``, ``valid``
and ``realisable`` and offers its mask through ``action_masks()``, as sb3-contrib's MaskablePPO expects;
:class:`RLlibRearrangeEnv` turns one layout into the other.

RLlib makes environments from a class and its ``env_config`` mapping (in every env runner process), so the wrapper
is such a class: ``RLlibRearrangeEnv({"scenario": "gen-train-6-8#0:64"})`` makes and wraps a Rearrange-v0
(``RLlibRearrangeEnv(env)`` wraps one made before). Importing this module registers the ``relopush/...`` ids (a
remote env runner imports it when it unpickles the class). Ray and RLlib are imported only by
:func:`masked_ppo_config` (the ``rllib`` extra).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import relopush_env  # noqa: F401  (registers relopush/Rearrange-v0, in RLlib's env runner processes too)
from relopush_env.errors import EnvArgumentError, RelopushError

#: Rearrange-v0's observation keys: the per-box features, their relations, the slots holding a box, the action mask.
_KEYS = ("boxes", "relations", "valid", "realisable")


class RLlibRearrangeEnv(
    gym.ObservationWrapper[dict[str, np.ndarray], np.int64, dict[str, np.ndarray]], gym.utils.RecordConstructorArgs
):
    """``relopush/Rearrange-v0`` observed as ``{"observations": ..., "action_mask": ...}``.

    ``observations`` is Rearrange-v0's ``boxes`` (the per-box features, slot after slot), its ``relations`` and
    ``valid`` (1.0 for a slot holding a box), one flat ``float32`` vector of ``max_boxes * (F + R + 1)`` values, so that
    RLlib's default encoder (an MLP) takes it as it is; ``action_mask`` is ``realisable`` (1.0 for a slot whose box
    can be realised). Actions, rewards, episode ends and infos are Rearrange-v0's.

    Args:
        env: A Rearrange-v0 to wrap, or the keyword arguments of ``gymnasium.make("relopush/Rearrange-v0", ...)``
            to make one with (the keys of ``RearrangeConfig``, ``max_episode_steps``, ``render_mode``): RLlib
            passes its ``env_config``, an ``EnvContext`` mapping.

    Raises:
        EnvArgumentError: An environment without Rearrange-v0's observation keys.
    """

    def __init__(self, env: gym.Env[Any, Any] | Mapping[str, Any] | None = None) -> None:
        # Recorded without arguments: the spec remakes the inner env itself, and this wrapper wraps it.
        gym.utils.RecordConstructorArgs.__init__(self)
        inner_env = env if isinstance(env, gym.Env) else gym.make("relopush/Rearrange-v0", **dict(env or {}))
        gym.ObservationWrapper.__init__(self, inner_env)
        inner = inner_env.observation_space
        found = [inner.spaces.get(k) if isinstance(inner, spaces.Dict) else None for k in _KEYS]
        if not all(isinstance(space, spaces.Box) for space in found):
            raise EnvArgumentError(f"RLlibRearrangeEnv: {inner_env} does not observe Rearrange-v0's {', '.join(_KEYS)}")
        *flat, mask = cast(list[spaces.Box], found)
        low = np.concatenate([space.low for space in flat])
        high = np.concatenate([space.high for space in flat])
        self.observation_space = spaces.Dict(  # type: ignore[assignment]
            {"observations": spaces.Box(low, high, dtype=np.float32), "action_mask": mask}
        )

    def observation(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """RLlib's layout of a Rearrange-v0 observation."""
        return {
            "observations": np.concatenate([observation[k] for k in _KEYS[:-1]]),
            "action_mask": observation["realisable"],
        }

    def action_masks(self) -> np.ndarray:
        """Rearrange-v0's mask as booleans (what MaskablePPO calls), equal to the observed ``action_mask``."""
        mask: np.ndarray = self.env.unwrapped.action_masks()  # type: ignore[attr-defined]
        return mask


def masked_ppo_config(env_config: Mapping[str, Any] | None = None) -> Any:
    """An RLlib ``PPOConfig`` for Rearrange-v0 with action masking (new API stack, torch).

    The environment is :class:`RLlibRearrangeEnv` made with ``env_config``; the RLModule is RLlib's
    ``ActionMaskingTorchRLModule``. Remote env runners have no sampling timeout: a step into a new state plans for
    up to seconds, so a batch can take minutes, and RLlib discards what arrives after its default 60 s. Chain the
    rest as usual (``.env_runners(...)``, ``.training(...)``, ``.rl_module(model_config=...)``) and
    ``build_algo()`` it.

    Raises:
        RelopushError: Ray's RLlib cannot be imported (the ``rllib`` extra is not installed).
    """
    try:
        from ray.rllib.algorithms.ppo import PPOConfig
        from ray.rllib.core.rl_module.rl_module import RLModuleSpec
        from ray.rllib.examples.rl_modules.classes.action_masking_rlm import ActionMaskingTorchRLModule
    except ImportError as exc:
        raise RelopushError(f"RLlib cannot be imported ({exc}): pip install 'relopush[rllib]'") from None
    return (
        PPOConfig()  # type: ignore[no-untyped-call]
        .environment(RLlibRearrangeEnv, env_config=dict(env_config or {}))
        .env_runners(sample_timeout_s=None)
        .rl_module(rl_module_spec=RLModuleSpec(module_class=ActionMaskingTorchRLModule))
    )
