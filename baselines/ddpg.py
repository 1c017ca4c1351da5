"""DDPG as the TD3 paper's "our DDPG": one critic, no smoothing, actor and targets updated every step.

Same [400, 300] networks, Adam 1e-3, batch 100 and τ = 0.005 as TD3, so that TD3's three changes are
the only difference between the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from baselines.common.batch import Batch
from baselines.common.networks import Critic, gradient_step
from baselines.common.off_policy import DeterministicPolicyAgent, DeterministicPolicyConfig
from baselines.common.targets import one_step_target


@dataclass(frozen=True)
class DDPGConfig(DeterministicPolicyConfig):
    pass


class DDPG(DeterministicPolicyAgent):
    Config = DDPGConfig

    def build_critic(self) -> torch.nn.Module:
        return Critic(self.obs_dim, self.act_dim, self.config.critic_hidden)

    def td_target(self, batch: Batch) -> torch.Tensor:
        """r + γ(1−term)·Q'(s′, μ'(s′)), the target networks' one-step target (a hook; no gradient)."""
        with torch.no_grad():
            next_q = self.critic_target(batch.next_obs, self.actor_target(batch.next_obs)).squeeze(-1)
            return one_step_target(batch.reward, batch.terminated, next_q, self.config.gamma)

    def actor_loss(self, batch: Batch) -> torch.Tensor:
        """−Q(s, μ(s)) averaged over the batch (a hook; called with the critic frozen)."""
        return -self.critic(batch.obs, self.actor(batch.obs)).mean()

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        target = self.td_target(batch)
        q = self.critic(batch.obs, batch.action).squeeze(-1)
        critic_loss = F.mse_loss(q, target)
        gradient_step(self.critic_optimizer, critic_loss)
        actor_loss = self.update_actor_and_targets(batch)
        return {"losses/critic": critic_loss.detach(), "losses/actor": actor_loss,
                "values/q": q.detach().mean(), "td/abs_error": (target - q.detach()).abs().mean()}
