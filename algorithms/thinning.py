"""Thinned trajectories (method.md §1.2): what each selected step carries into the replay buffer."""

from __future__ import annotations

import torch


def gaps_and_accumulated_rewards(rewards: torch.Tensor, selected: torch.Tensor,
                                 gamma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """For selected steps t₁ < t₂ < … of one episode of length T:

    Δᵢ = t_{i+1} − tᵢ (the last one runs to the end: T − t_last), and
    Gᵢ = Σ_{k=tᵢ}^{tᵢ+Δᵢ−1} γ^{k−tᵢ} r_k, the discounted reward over the skipped steps.
    """
    length = rewards.shape[0]
    ends = torch.cat([selected[1:], torch.tensor([length])])
    gaps = ends - selected
    # Discounted suffix sums S_t = Σ_{k≥t} γ^{k−t} r_k give G_i = S_{t_i} − γ^{Δ_i} S_{t_{i+1}}.
    suffix = torch.zeros(length + 1, dtype=torch.float64)
    for t in range(length - 1, -1, -1):
        suffix[t] = rewards[t].double() + gamma * suffix[t + 1]
    accumulated = suffix[selected] - (gamma ** gaps.double()) * suffix[ends]
    return gaps, accumulated.to(rewards.dtype)
