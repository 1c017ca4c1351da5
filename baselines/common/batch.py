"""Transitions as tensors, one row each: the batch every update reads, typed instead of a dict of strings."""

from __future__ import annotations

from typing import Mapping, NamedTuple

import torch


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    """1.0 where the MDP ended at that step (no bootstrap past it)."""

    @classmethod
    def of(cls, tensors: Mapping[str, torch.Tensor]) -> Batch:
        """The batch among a replay buffer's named tensors (a buffer may hold more fields)."""
        return cls(*(tensors[name] for name in cls._fields))

    def rows(self, index: torch.Tensor | slice) -> Batch:
        """The transitions at `index` (kept steps, or a slice of consecutive ones)."""
        return Batch(*(values[index] for values in self))

    @property
    def size(self) -> int:
        """The number of transitions."""
        return self.reward.shape[0]
