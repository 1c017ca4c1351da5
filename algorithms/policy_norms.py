"""Per-sample squared gradient norms over the actor's parameters, for the score of `eq:selection2`.

For a linear layer y = W x + b, one sample's gradient of W is g xᵀ (g the gradient at the layer's
output), so its squared norm is ‖g‖²·‖x‖², plus ‖g‖² for b. One ordinary backward pass over the
batch, keeping each layer's inputs and output gradients, gives every sample's norm exactly
(method.md §1.1), without materialising per-sample gradients.
"""

from __future__ import annotations

from typing import Callable

import torch
from torch import nn

from baselines.common.networks import DeterministicActor


def per_sample_sqnorms(actor: DeterministicActor, obs: torch.Tensor,
                       objective: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
    """‖∇_θ objective_n‖² for every sample n, θ the actor's parameters.

    `objective(actions)` returns one scalar per sample that depends on sample n's action only.
    """
    inputs, outputs = [], []
    hidden = obs
    for layer in actor.body:
        if isinstance(layer, nn.Linear):
            inputs.append(hidden)
            hidden = layer(hidden)
            outputs.append(hidden)
        else:
            hidden = layer(hidden)
    gradients = torch.autograd.grad(objective(actor.squash(hidden)).sum(), outputs)
    total = torch.zeros(obs.shape[0], dtype=obs.dtype, device=obs.device)
    for x, g in zip(inputs, gradients):
        total = total + g.square().sum(dim=1) * (x.square().sum(dim=1) + 1.0)
    return total


def gaussian_log_prob_sqnorm(actor: DeterministicActor, obs: torch.Tensor, noise: torch.Tensor,
                             sigma: torch.Tensor) -> torch.Tensor:
    """‖∇_θ log π(a|s)‖² for the behaviour policy a = μ_θ(s) + ε, ε ~ N(0, σ²):
    ∇_θ log π(a|s) = J_θμ(s)ᵀ ε / σ² (the default reading of method.md), ε the noise actually drawn
    (before the action was clipped to its bounds; method.md §5)."""
    coefficient = noise / sigma.square()
    return per_sample_sqnorms(actor, obs, lambda mu: (coefficient * mu).sum(dim=1))


def deterministic_policy_gradient_sqnorm(actor: DeterministicActor, q1: Callable, obs: torch.Tensor) -> torch.Tensor:
    """‖∇_θ Q₁(s, μ_θ(s))‖² per sample (the DPG-norm alternative)."""
    return per_sample_sqnorms(actor, obs, lambda mu: q1(obs, mu))
