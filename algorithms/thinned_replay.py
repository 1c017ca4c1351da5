"""A replay buffer of thinned trajectories: selected steps stored contiguously with an episode id,
sampled as runs of l consecutive tuples of one episode (method.md §1.2: the paper's "continuous l
tuples", without duplicating them)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from baselines.common.batch import Batch
from baselines.common.replay import ReplayBuffer


class Sequences(NamedTuple):
    """Per start tuple i, tuples i..i+l−1 of the store, shape (B, l) (B, l, dim for obs and action)."""

    obs: torch.Tensor
    action: torch.Tensor
    accumulated: torch.Tensor
    """G of each tuple's segment: the discounted rewards from its step to the next kept one."""
    gap: torch.Tensor
    """The segment's length in environment steps."""
    episode: torch.Tensor
    episode_terminated: torch.Tensor
    """1.0 where the tuple's episode ended by termination (not truncation)."""
    valid: torch.Tensor
    """True where tuple i+m is stored and belongs to the start tuple's episode."""


class SequenceBatch(NamedTuple):
    """Start tuples as a plain batch (what TD3's update reads), with their sequences (None when l = 1)."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    seq: Sequences | None


class ThinnedReplay(ReplayBuffer):
    def __init__(self, directory: Path, capacity: int, obs_dim: int, act_dim: int):
        super().__init__(directory, capacity, {
            "obs": ((obs_dim,), np.float32), "action": ((act_dim,), np.float32), "reward": ((), np.float32),
            "next_obs": ((obs_dim,), np.float32), "terminated": ((), np.float32),
            "accumulated": ((), np.float32), "gap": ((), np.int64), "episode": ((), np.int64),
            "episode_terminated": ((), np.float32)})

    def sample_sequences(self, batch_size: int, lookahead: int, device: str = "cpu") -> SequenceBatch:
        """`batch_size` start tuples, uniformly, each with the l tuples from it."""
        return self.sequences(self.sample_indices(batch_size), lookahead, device)

    def sequences(self, starts: torch.Tensor, lookahead: int, device: str = "cpu") -> SequenceBatch:
        """The batch of `sample_sequences` for given start indices."""
        start = Batch.of(self.gather(starts, device))
        if lookahead == 1:
            return SequenceBatch(*start, seq=None)
        offsets = torch.arange(lookahead)
        indices = (starts.unsqueeze(1) + offsets) % self.capacity
        seq = {name: self.tensors[name][indices].to(device)
               for name in ("obs", "action", "accumulated", "gap", "episode", "episode_terminated")}
        in_store = (starts.unsqueeze(1) + offsets < self.size) | (self.size == self.capacity)
        valid = (seq["episode"] == seq["episode"][:, :1]) & in_store.to(device)
        return SequenceBatch(*start, seq=Sequences(**seq, valid=valid))
