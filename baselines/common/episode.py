"""The transitions of the current episode as tensors, for agents that learn at episode end."""

from __future__ import annotations

import numpy as np
import torch

from baselines.common.batch import Batch
from suite.core.agent import Transition


class EpisodeBuffer:
    def __init__(self) -> None:
        self.transitions: list[Transition] = []

    def add(self, transition: Transition) -> None:
        self.transitions.append(transition)

    def __len__(self) -> int:
        return len(self.transitions)

    def tensors(self, device: str = "cpu", start: int = 0) -> Batch:
        """The episode's transitions from step `start` on, in time order."""
        t = self.transitions[start:]
        as_float = lambda values: torch.as_tensor(np.asarray(values, dtype=np.float32), device=device)
        return Batch(obs=as_float([x.obs for x in t]), action=torch.as_tensor(np.asarray([x.action for x in t]),
                                                                              device=device),
                     reward=as_float([x.reward for x in t]), next_obs=as_float([x.next_obs for x in t]),
                     terminated=as_float([x.terminated for x in t]))

    def clear(self) -> None:
        self.transitions.clear()
