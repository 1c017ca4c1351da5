"""Small MLP building blocks shared by every agent."""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Iterator

import torch
import torch.nn.functional as F
from torch import nn


def mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int) -> nn.Sequential:
    """Linear layers with ReLU between them and none after the last."""
    layers: list[nn.Module] = []
    sizes = (in_dim, *hidden)
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    layers.append(nn.Linear(sizes[-1], out_dim))
    return nn.Sequential(*layers)


class BoundedActor(nn.Module):
    """An actor whose actions are offset + scale · tanh(·) inside the action bounds."""

    def __init__(self, low, high):
        super().__init__()
        low, high = torch.as_tensor(low, dtype=torch.float32), torch.as_tensor(high, dtype=torch.float32)
        self.register_buffer("scale", (high - low) / 2)
        self.register_buffer("offset", (high + low) / 2)

    def squash(self, pre_activation: torch.Tensor) -> torch.Tensor:
        """A pre-activation mapped into the action bounds."""
        return self.offset + self.scale * torch.tanh(pre_activation)


class DeterministicActor(BoundedActor):
    """μ(s): a tanh-squashed MLP scaled to the action bounds."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], low, high):
        super().__init__(low, high)
        self.body = mlp(obs_dim, hidden, act_dim)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.squash(self.body(obs))


LOG_STD_BOUNDS = (-20.0, 2.0)
"""Where SAC's actor clamps log σ (Stable-Baselines3's bounds): σ from 2·10⁻⁹ to e² half-ranges."""


def squashed_gaussian_log_prob(pre_tanh: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log π(a|s) of a = tanh(u), u ~ N(mean, exp(log_std)²), summed over the action's dimensions: the
    Gaussian's log-density of u less log |da/du| = log(1 − tanh²u), written 2(log 2 − u − softplus(−2u)) so
    that it stays finite where tanh u rounds to ±1. The action is in the bounds' normalised units ([−1, 1],
    as Stable-Baselines3 measures the entropy that SAC's target −dim A refers to)."""
    gaussian = torch.distributions.Normal(mean, log_std.exp()).log_prob(pre_tanh)
    log_jacobian = 2.0 * (math.log(2.0) - pre_tanh - F.softplus(-2.0 * pre_tanh))
    return (gaussian - log_jacobian).sum(dim=-1)


class SquashedGaussianActor(BoundedActor):
    """π(·|s): a = offset + scale · tanh(u), u ~ N(μ(s), σ(s)²), μ and log σ two heads on one ReLU trunk
    (SAC's actor, Haarnoja et al. 2018); called, it gives the mode offset + scale · tanh(μ(s))."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], low, high):
        super().__init__(low, high)
        self.body = nn.Sequential(mlp(obs_dim, hidden[:-1], hidden[-1]), nn.ReLU())
        self.mean = nn.Linear(hidden[-1], act_dim)
        self.log_std = nn.Linear(hidden[-1], act_dim)

    def distribution(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """μ(s) and log σ(s), the latter clamped to LOG_STD_BOUNDS."""
        latent = self.body(obs)
        return self.mean(latent), self.log_std(latent).clamp(*LOG_STD_BOUNDS)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.squash(self.distribution(obs)[0])

    def sample(self, obs: torch.Tensor, noise: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised draw u = μ + σ·ε (ε standard normal, drawn here where not given) as an action in
        the bounds, and its log π."""
        mean, log_std = self.distribution(obs)
        pre_tanh = mean + log_std.exp() * (torch.randn_like(mean) if noise is None else noise)
        return self.squash(pre_tanh), squashed_gaussian_log_prob(pre_tanh, mean, log_std)


class Temperature(nn.Module):
    """SAC's entropy temperature α, learnt as log α (so it stays positive)."""

    def __init__(self, initial: float):
        super().__init__()
        self.log_value = nn.Parameter(torch.tensor([math.log(initial)]))

    def value(self) -> torch.Tensor:
        """α, detached: what the targets and the actor's loss weigh log π by."""
        return self.log_value.detach().exp()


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
