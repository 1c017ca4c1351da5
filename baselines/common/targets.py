"""The TD targets of the continuous baselines, as pure functions (tensors in, tensors out)."""

from __future__ import annotations

import torch


def smoothed_target_action(target_action: torch.Tensor, noise: torch.Tensor, noise_clip: float,
                           low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """TD3's target policy smoothing: ã = clip(μ'(s') + clip(ε, −c, c), low, high)."""
    return torch.clamp(target_action + noise.clamp(-noise_clip, noise_clip), low, high)


def clipped_double_q_target(reward: torch.Tensor, terminated: torch.Tensor, next_q1: torch.Tensor,
                            next_q2: torch.Tensor, gamma: float) -> torch.Tensor:
    """TD3's target y = r + γ (1 − terminated) min(Q'₁, Q'₂)(s', ã).

    Only a termination stops the bootstrap: a time-limit truncation still has a next-state value.
    """
    return reward + gamma * (1.0 - terminated) * torch.minimum(next_q1, next_q2)


def soft_q_target(reward: torch.Tensor, terminated: torch.Tensor, next_q1: torch.Tensor, next_q2: torch.Tensor,
                  next_log_prob: torch.Tensor, temperature: torch.Tensor, gamma: float) -> torch.Tensor:
    """SAC's target y = r + γ (1 − terminated) (min(Q'₁, Q'₂)(s', a') − α log π(a'|s')), a' ~ π(·|s')."""
    return reward + gamma * (1.0 - terminated) * (torch.minimum(next_q1, next_q2) - temperature * next_log_prob)


def one_step_target(reward: torch.Tensor, terminated: torch.Tensor, next_q: torch.Tensor,
                    gamma: float) -> torch.Tensor:
    """DDPG's target y = r + γ (1 − terminated) Q'(s', μ'(s'))."""
    return reward + gamma * (1.0 - terminated) * next_q


def q_learning_target(reward: torch.Tensor, terminated: torch.Tensor, next_q_values: torch.Tensor,
                      gamma: float) -> torch.Tensor:
    """DQN's target y = r + γ (1 − terminated) max_a Q'(s', a); a truncated s' is still bootstrapped."""
    return reward + gamma * (1.0 - terminated) * next_q_values.max(dim=-1).values
