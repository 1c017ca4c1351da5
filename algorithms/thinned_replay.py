"""A replay buffer of thinned trajectories: selected steps stored contiguously with an episode id,
sampled as runs of l consecutive tuples of one episode (method.md §1.2: the paper's "continuous l
tuples", without duplicating them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from baselines.common.replay import ReplayBuffer


class ThinnedReplay(ReplayBuffer):
    def __init__(self, directory: Path, capacity: int, obs_dim: int, act_dim: int):
        super().__init__(directory, capacity, {
            "obs": ((obs_dim,), np.float32), "action": ((act_dim,), np.float32), "reward": ((), np.float32),
            "next_obs": ((obs_dim,), np.float32), "terminated": ((), np.float32),
            "accumulated": ((), np.float32), "gap": ((), np.int64), "episode": ((), np.int64),
            "episode_terminated": ((), np.float32)})

    def sample_sequences(self, batch_size: int, lookahead: int, device: str = "cpu") -> dict[str, torch.Tensor]:
        """Start tuples (as a plain batch) plus `seq_*` fields of shape (B, l): tuples i..i+l−1, and
        `seq_valid`, true where tuple i+m belongs to the start tuple's episode."""
        return self.sequences(self.sample_indices(batch_size), lookahead, device)

    def sequences(self, starts: torch.Tensor, lookahead: int, device: str = "cpu") -> dict[str, torch.Tensor]:
        """The batch of `sample_sequences` for given start indices."""
        batch = self.gather(starts, device)
        if lookahead == 1:
            return batch
        offsets = torch.arange(lookahead)
        indices = (starts.unsqueeze(1) + offsets) % self.capacity
        for name in ("obs", "action", "accumulated", "gap", "episode", "episode_terminated"):
            batch[f"seq_{name}"] = self.tensors[name][indices].to(device)
        in_store = (starts.unsqueeze(1) + offsets < self.size) | (self.size == self.capacity)
        batch["seq_valid"] = (batch["seq_episode"] == batch["seq_episode"][:, :1]) & in_store.to(device)
        return batch
