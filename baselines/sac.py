"""SAC: a tanh-Gaussian actor, twin critics and an entropy temperature learnt toward a target entropy
(Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications"), with Stable-Baselines3's
defaults: [256, 256] networks, Adam 3·10⁻⁴ for all three, batch 256, τ = 0.005, one update per step,
α from 1 toward the target entropy −dim A. Not one of the paper's methods: a baseline beside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from baselines.common.batch import Batch
from baselines.common.networks import SquashedGaussianActor, Temperature, adam, gradient_step
from baselines.common.off_policy import OffPolicyAgent, OffPolicyConfig, Schedule
from baselines.common.targets import soft_q_target
from suite.core.config import param


@dataclass(frozen=True)
class SACConfig(OffPolicyConfig):
    actor_hidden: tuple[int, ...] = param((256, 256), "actor hidden layer sizes (Stable-Baselines3)", low=1)
    critic_hidden: tuple[int, ...] = param((256, 256), "critic hidden layer sizes (Stable-Baselines3)", low=1)
    actor_lr: float = param(3e-4, "Adam learning rate of the actor", low=0, low_open=True)
    critic_lr: float = param(3e-4, "Adam learning rate of the critics", low=0, low_open=True)
    batch_size: int = param(256, "minibatch size per update", low=1)
    schedule: Schedule = param("per-step", "per-step: one update after every step (Stable-Baselines3's "
                               "train_freq 1); per-episode: at each episode end, one update per step of the episode")
    temperature_lr: float = param(3e-4, "Adam learning rate of log α", low=0, low_open=True)
    initial_temperature: float = param(1.0, "α before the first update", low=0, low_open=True)
    random_steps: int | None = param(None, "uniformly random actions before the policy acts; none: the "
                                     "environment's (envs.toml), the profile's cap applying to either", low=0)


class SAC(OffPolicyAgent):
    Config = SACConfig

    def __init__(self, config: SACConfig, info):
        super().__init__(config, info)
        self.target_entropy = -float(self.act_dim)
        self.temperature = Temperature(config.initial_temperature).to(self.device)
        self.temperature_optimizer = adam(self.temperature.parameters(), config.temperature_lr)

    def build_actor(self) -> torch.nn.Module:
        space = self.info.action_space
        return SquashedGaussianActor(self.obs_dim, self.act_dim, self.config.actor_hidden, space.low, space.high)

    def build_actor_target(self) -> None:
        return None

    @torch.no_grad()
    def policy_action(self, state: torch.Tensor, explore: bool) -> np.ndarray:
        """Exploring, a draw of π(·|s) (its ε from the agent's generator); otherwise its mode."""
        if not explore:
            return self.actor(state)[0].cpu().numpy()
        noise = torch.as_tensor(self.rng.standard_normal(self.act_dim), dtype=torch.float32, device=self.device)
        return self.actor.sample(state, noise[None])[0][0].cpu().numpy()

    def critic_target_values(self, batch: Batch) -> torch.Tensor:
        """The soft target of every row, a' drawn from the current actor (SAC keeps no actor target)."""
        with torch.no_grad():
            next_action, next_log_prob = self.actor.sample(batch.next_obs)
            next_q1, next_q2 = self.critic_target(batch.next_obs, next_action)
            return soft_q_target(batch.reward, batch.terminated, next_q1, next_q2, next_log_prob,
                                 self.temperature.value(), self.config.gamma)

    def actor_loss(self, batch: Batch) -> torch.Tensor:
        """α log π(a|s) − min(Q₁, Q₂)(s, a), a a reparameterised draw, averaged over the batch."""
        action, log_prob = self.actor.sample(batch.obs)
        q1, q2 = self.critic(batch.obs, action)
        return (self.temperature.value() * log_prob - torch.minimum(q1, q2)).mean()

    def temperature_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """−log α · (log π + target entropy), averaged: α grows while the policy's entropy is under the target."""
        with torch.no_grad():
            _, log_prob = self.actor.sample(obs)
        return -(self.temperature.log_value * (log_prob + self.target_entropy)).mean()

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        target = self.critic_target_values(batch)
        q1, q2 = self.critic(batch.obs, batch.action)
        critic_loss = 0.5 * (F.mse_loss(q1, target) + F.mse_loss(q2, target))
        gradient_step(self.critic_optimizer, critic_loss)
        actor_loss = self.update_actor_and_targets(batch)
        temperature_loss = self.temperature_loss(batch.obs)
        gradient_step(self.temperature_optimizer, temperature_loss)
        return {"losses/critic": critic_loss.detach(), "losses/actor": actor_loss,
                "losses/temperature": temperature_loss.detach(), "values/temperature": self.temperature.value()[0],
                "values/q1": q1.detach().mean(), "td/abs_error": (target - q1.detach()).abs().mean()}

    def modules(self) -> dict[str, torch.nn.Module | torch.optim.Optimizer]:
        return {**super().modules(), "temperature": self.temperature,
                "temperature_optimizer": self.temperature_optimizer}
