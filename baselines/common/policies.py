"""Softmax policies and state-value functions for the discrete agents, and the return helpers."""

from __future__ import annotations

import torch
from torch import nn
from torch.distributions import Categorical

from baselines.common.networks import mlp


class SoftmaxPolicy(nn.Module):
    """π(·|s) as logits of an MLP; `act` samples (explore) or takes the argmax (evaluate)."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: tuple[int, ...]):
        super().__init__()
        self.body = mlp(obs_dim, hidden, n_actions)

    def distribution(self, obs: torch.Tensor) -> Categorical:
        return Categorical(logits=self.body(obs))

    @torch.no_grad()
    def act(self, obs: torch.Tensor, explore: bool) -> int:
        logits = self.body(obs)
        if explore:
            return int(Categorical(logits=logits).sample())
        return int(logits.argmax())


class StateValue(nn.Module):
    """V(s)."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.body = mlp(obs_dim, hidden, 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.body(obs).squeeze(-1)


def returns_to_go(rewards: torch.Tensor, gamma: float) -> torch.Tensor:
    """G_t = Σ_{k≥t} γ^{k−t} r_k for one episode (REINFORCE's Monte-Carlo return)."""
    returns = torch.empty_like(rewards)
    running = torch.zeros((), dtype=rewards.dtype)
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = rewards[t] + gamma * running
        returns[t] = running
    return returns


def td0_target(reward: torch.Tensor, terminated: torch.Tensor, next_value: torch.Tensor,
               gamma: float) -> torch.Tensor:
    """The one-step TD target r + γ (1 − terminated) V(s′) (`eq:deltat` without the −V(s))."""
    return reward + gamma * (1.0 - terminated) * next_value

