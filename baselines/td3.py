"""TD3: twin critics, target policy smoothing, delayed policy updates (Fujimoto et al., 2018)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F

from baselines.common.batch import Batch
from baselines.common.networks import gradient_step
from baselines.common.off_policy import DeterministicPolicyAgent, DeterministicPolicyConfig
from baselines.common.targets import clipped_double_q_target, smoothed_target_action
from suite.core.config import param


@dataclass(frozen=True)
class TD3Config(DeterministicPolicyConfig):
    policy_noise: float = param(0.2, "std of the target policy smoothing noise (action half-range units)", low=0)
    noise_clip: float = param(0.5, "clip of the target smoothing noise (action half-range units)", low=0)
    policy_delay: int = param(2, "critic updates per actor and target update", low=1)


class Target(NamedTuple):
    """The critics' regression target, and metrics about how it was formed (amtd's: which backups were on)."""

    values: torch.Tensor
    metrics: dict[str, torch.Tensor] = {}


class TD3(DeterministicPolicyAgent):
    Config = TD3Config

    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        """ã = μ'(s') plus clipped Gaussian smoothing noise, inside the action bounds."""
        target_action = self.actor_target(next_obs)
        noise = torch.randn_like(target_action) * self.config.policy_noise * self.action_scale
        return smoothed_target_action(target_action, noise, self.config.noise_clip * self.action_scale,
                                      self.low, self.high)

    def critic_target_values(self, batch: Batch) -> Target:
        """The critics' regression target for every row of `batch` (a hook: amtd's is its adaptive target)."""
        with torch.no_grad():
            next_q1, next_q2 = self.critic_target(batch.next_obs, self.target_action(batch.next_obs))
            return Target(clipped_double_q_target(batch.reward, batch.terminated, next_q1, next_q2, self.config.gamma))

    def actor_loss(self, batch: Batch) -> torch.Tensor:
        """−Q1(s, μ(s)) averaged over the batch: the deterministic policy gradient's loss (a hook; called with
        the critic frozen)."""
        return -self.critic.q1(batch.obs, self.actor(batch.obs)).mean()

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        target, target_metrics = self.critic_target_values(batch)
        q1, q2 = self.critic(batch.obs, batch.action)
        critic_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        gradient_step(self.critic_optimizer, critic_loss)
        metrics = {"losses/critic": critic_loss.detach(), "values/q1": q1.detach().mean(),
                   "td/abs_error": (target - q1.detach()).abs().mean()}
        if (self.updates + 1) % self.config.policy_delay == 0:
            metrics["losses/actor"] = self.update_actor_and_targets(batch)
        return {**metrics, **target_metrics}
