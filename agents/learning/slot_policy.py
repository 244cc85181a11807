"""The slot scorer: a MaskablePPO policy for ``relopush/Rearrange-v0`` that scores every slot with one network.

SB3's ``MultiInputPolicy`` flattens Rearrange-v0's observation into one row and feeds it to an MLP. That MLP has to
learn a rule once per slot, and which box shuts which other out only from all the rows at once: with the few
hundred choices a warm start clones, it learned the cheap greedy order and no more (BENCHMARKS.md, "A split where the
choice matters"). The slot scorer applies one small network to every slot alike (its box's features and relations,
whether it holds a box, whether it is realisable), adds a summary of the room (the mean of those encodings over the
slots holding a box, a permutation-invariant set encoding), and gives one score per slot. Swapping two slots swaps
their scores, so a rule learned for one slot holds for every slot.

Inside SB3, :class:`SlotScorer` is the features extractor and its output is ``[scores, summary]``. The action
head is a linear layer on those features, and :func:`use_slot_scores` starts it as the scores themselves (an
identity on the scores, zero on the summary). The value head is an MLP on the same features. The saved
``model.zip`` names this class, so it loads wherever relopush is installed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


def _mlp(width: int, hidden: Sequence[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for out in hidden:
        layers += [nn.Linear(width, out), nn.ReLU()]
        width = out
    return nn.Sequential(*layers)


class SlotScorer(BaseFeaturesExtractor):
    """Per-slot scores and a room summary from a Rearrange-v0 observation (see the module docstring).

    Args:
        observation_space: Rearrange-v0's ``Dict`` space (``boxes``, ``relations``, ``valid``, ``realisable``).
        hidden: Widths of the per-slot encoder; the last one is the width of the room summary.
    """

    def __init__(self, observation_space: spaces.Dict, hidden: Sequence[int] = (64, 64)) -> None:
        sizes = {k: int(np.prod(observation_space[k].shape or ())) for k in ("boxes", "relations", "valid")}
        slots = sizes["valid"]
        width = (sizes["boxes"] + sizes["relations"]) // slots + 2
        summary = int(hidden[-1])
        super().__init__(observation_space, features_dim=slots + summary)
        self.slots = slots
        self.encode = _mlp(width, hidden)
        self.score = nn.Sequential(_mlp(2 * summary, (summary,)), nn.Linear(summary, 1))

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        """``(batch, slots + summary)``: the score of every slot, then the room summary."""
        valid = observations["valid"]
        batch, n = valid.shape
        x = torch.cat(
            [
                observations["boxes"].reshape(batch, n, -1),
                observations["relations"].reshape(batch, n, -1),
                valid.unsqueeze(-1),
                observations["realisable"].unsqueeze(-1),
            ],
            dim=-1,
        )
        # Lengths run up to the 100 m that stands for "no push", beside cosines and flags: a signed log keeps
        # them all within a few units without a statistic of the training data.
        h = self.encode(torch.sign(x) * torch.log1p(torch.abs(x)))
        weight = valid.unsqueeze(-1)
        room = (h * weight).sum(dim=1) / weight.sum(dim=1).clamp(min=1.0)
        scores = self.score(torch.cat([h, room.unsqueeze(1).expand_as(h)], dim=-1)).squeeze(-1)
        return torch.cat([scores, room], dim=-1)


def slot_policy_kwargs(hidden: Sequence[int]) -> dict[str, Any]:
    """``policy_kwargs`` of a MaskablePPO ``MultiInputPolicy`` that scores slots with :class:`SlotScorer`.

    The action head reads the features as they are (no hidden layer), the value head through one of the summary's
    width.
    """
    return {
        "features_extractor_class": SlotScorer,
        "features_extractor_kwargs": {"hidden": tuple(hidden)},
        "net_arch": {"pi": [], "vf": [int(hidden[-1])]},
    }


def use_slot_scores(policy: Any) -> None:
    """Start the action head of a slot-scoring policy as the slots' scores (logits = scores).

    SB3 initialises the head randomly (its orthogonal initialisation, small gain), which would mix the slots'
    scores before training has begun and break the scorer's symmetry.
    """
    head: nn.Linear = policy.action_net
    slots = head.out_features
    with torch.no_grad():
        head.weight.zero_()
        head.weight[:, :slots] = torch.eye(slots)
        head.bias.zero_()
