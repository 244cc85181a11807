"""Learned models (docs/design.md 6.6, 6b): SAC + HER, behaviour cloning, the learned scorer, MaskablePPO.

:mod:`~agents.learning.rl` trains SAC + HER on the push environments, :mod:`~agents.learning.bc` clones the
expert's demonstrations into the actor of such a model, :mod:`~agents.learning.scorer` is the learned candidate
scorer of ``boss-learned``, :mod:`~agents.learning.task_policy` MaskablePPO on ``relopush/Rearrange-v0`` and
:mod:`~agents.learning.rllib` the same environment in RLlib's action-masking layout, with RLlib's PPO.
:mod:`~agents.learning.policies` loads what they save, by kind and path. Nothing here imports
:mod:`agents.evaluation`.
"""
