"""The adaptive multi-step TD target (Algorithm 2, `eq:esarsa`, `eq:tdaverage`, `eq:tdfinal`).

For a selected step tᵢ with l lookaheads over the thinned trajectory (gaps Δ, accumulated rewards G):

  R⁽¹⁾ = r_{tᵢ} + γ (1 − term) min_j Q'_j(s_{tᵢ+1}, ã)                                   (TD3's target)
  R⁽ʲ⁾ = Σ_{m=0}^{j−2} γ^{Δᵢ+…+Δ_{i+m−1}} G_{i+m} + γ^{Δᵢ+…+Δ_{i+j−2}} (1 − term) Q̄'(s_{t_{i+j−1}}, ã)   (j ≥ 2)
  R_avg = Σ_j λ_j b_j R⁽ʲ⁾ / Σ_j λ_j b_j,   λ_j = 2^{−(j−1)},  b₁ = 1

Q̄' is the mean of the twin target critics. A backup that reaches past a termination stops there with
no bootstrap; one that would reach past a time-limit truncation (or the end of the stored episode) is
unavailable and counts as switched off.
"""

from __future__ import annotations

import torch


def lookahead_weights(lookahead: int, dtype=torch.float32) -> torch.Tensor:
    """λ_j = (1/2)^{j−1} for j = 1..l (the paper: "decay exponentially with the base 1/2")."""
    return 0.5 ** torch.arange(lookahead, dtype=dtype)


def multi_step_backups(accumulated: torch.Tensor, gaps: torch.Tensor, bootstrap_value: torch.Tensor,
                       terminal_before: torch.Tensor, gamma: float) -> torch.Tensor:
    """R⁽ʲ⁾ for j = 2..l (`eq:esarsa`), batched: inputs are (B, l−1), column m for tuple i+m.

    accumulated[:, m] = G_{i+m}, gaps[:, m] = Δ_{i+m};
    bootstrap_value[:, m] = Q̄'(s_{t_{i+m+1}}, ã), the value the backup of order m+2 bootstraps from;
    terminal_before[:, m] = 1 where the episode terminated within segments i..i+m (no bootstrap).
    """
    discount = gamma ** torch.cumsum(gaps.to(accumulated.dtype), dim=1)          # γ^{Δᵢ+…+Δ_{i+m}}
    discount_before = torch.cat([torch.ones_like(discount[:, :1]), discount[:, :-1]], dim=1)
    rewards = torch.cumsum(discount_before * accumulated, dim=1)                  # Σ_{m'≤m} γ^{…} G_{i+m'}
    return rewards + discount * (1.0 - terminal_before) * bootstrap_value


def adaptive_target(one_step: torch.Tensor, backups: torch.Tensor, available: torch.Tensor,
                    switches: torch.Tensor) -> torch.Tensor:
    """R_avg = Σ λ_j b_j R⁽ʲ⁾ / Σ λ_j b_j (`eq:tdfinal`); with b ≡ 1 it is `eq:tdaverage`.

    one_step (B,) is R⁽¹⁾; backups, available and switches are (B, l−1) for j = 2..l. A backup counts
    only where it is available and switched on; b₁ = 1, so the denominator is at least λ₁ = 1.
    """
    weights = lookahead_weights(backups.shape[1] + 1, backups.dtype)
    on = available.to(backups.dtype) * switches.to(backups.dtype) * weights[1:]
    numerator = weights[0] * one_step + (on * torch.nan_to_num(backups)).sum(dim=1)
    return numerator / (weights[0] + on.sum(dim=1))
