"""Small MLP building blocks shared by every agent."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import torch
from torch import nn


def mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int) -> nn.Sequential:
    """Linear layers with ReLU between them and none after the last."""
    layers: list[nn.Module] = []
    sizes = (in_dim, *hidden)
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    layers.append(nn.Linear(sizes[-1], out_dim))
    return nn.Sequential(*layers)


class DeterministicActor(nn.Module):
    """μ(s): a tanh-squashed MLP scaled to the action bounds."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], low, high):
        super().__init__()
        self.body = mlp(obs_dim, hidden, act_dim)
        low, high = torch.as_tensor(low, dtype=torch.float32), torch.as_tensor(high, dtype=torch.float32)
        self.register_buffer("scale", (high - low) / 2)
        self.register_buffer("offset", (high + low) / 2)

    def squash(self, pre_activation: torch.Tensor) -> torch.Tensor:
        """The body's output mapped into the action bounds."""
        return self.offset + self.scale * torch.tanh(pre_activation)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.squash(self.body(obs))


class Critic(nn.Module):
    """Q(s, a) on the concatenation of state and action."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], out_dim: int = 1):
        super().__init__()
        self.body = mlp(obs_dim + act_dim, hidden, out_dim)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.body(torch.cat([obs, action], dim=-1))


class TwinCritic(nn.Module):
    """TD3's two independent critics; `q1` alone drives the actor."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.critic1 = Critic(obs_dim, act_dim, hidden)
        self.critic2 = Critic(obs_dim, act_dim, hidden)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.critic1(obs, action).squeeze(-1), self.critic2(obs, action).squeeze(-1)

    def q1(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.critic1(obs, action).squeeze(-1)


def adam(parameters, lr: float) -> torch.optim.Adam:
    """Adam with the fused kernel: one pass over all parameters (about 3x faster on CPU than the loop)."""
    return torch.optim.Adam(parameters, lr=lr, fused=True)


def rmsprop(parameters, lr: float) -> torch.optim.RMSprop:
    """RMSprop as A2C uses it (Mnih et al. 2016; Stable-Baselines3's A2C: α = 0.99, ε = 1e-5): no momentum,
    so a run of same-signed small gradients does not grow into full-size steps as under Adam."""
    return torch.optim.RMSprop(parameters, lr=lr, alpha=0.99, eps=1e-5)


def gradient_step(optimizer: torch.optim.Optimizer, loss: torch.Tensor, network: nn.Module | None = None,
                  max_grad_norm: float = 0.0) -> None:
    """One step of `optimizer` down `loss`'s gradient, with `network`'s gradient clipped to `max_grad_norm`
    (L2) first where that is above zero."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if max_grad_norm > 0:
        torch.nn.utils.clip_grad_norm_(network.parameters(), max_grad_norm)
    optimizer.step()


@contextmanager
def frozen(module: nn.Module) -> Iterator[None]:
    """Keep `module`'s parameters out of the graph built inside: the actor's loss backpropagates through
    the critic to the action without computing the critic's weight gradients, which the critic's next
    update would discard anyway (the actor's gradients are unchanged; about a third of that pass saved)."""
    parameters = [p for p in module.parameters() if p.requires_grad]
    for p in parameters:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in parameters:
            p.requires_grad_(True)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """θ' ← τθ + (1 − τ)θ' (Polyak averaging), in place over all parameters at once."""
    target_params = list(target.parameters())
    torch._foreach_lerp_(target_params, list(source.parameters()), tau)
