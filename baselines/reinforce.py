"""REINFORCE (Williams 1992): Monte-Carlo policy gradient on returns-to-go, with an optional learned
state-value baseline (on by default) and an optional entropy bonus."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from baselines.common.episode import EpisodeBuffer
from baselines.common.networks import adam, gradient_step
from baselines.common.policies import SoftmaxPolicy, StateValue, returns_to_go
from suite.core.agent import EnvInfo, Transition
from suite.core.config import param


@dataclass(frozen=True)
class ReinforceConfig:
    hidden: tuple[int, ...] = param((64,), "hidden layers of policy and baseline", low=1)
    policy_lr: float = param(1e-2, "Adam learning rate of the policy", low=0, low_open=True)
    baseline: bool = param(True, "subtract a learned state value V(s) from the return")
    value_lr: float = param(1e-2, "Adam learning rate of the baseline", low=0, low_open=True)
    gamma: float = param(0.99, "discount factor", low=0, high=1)
    normalize_advantages: bool = param(True, "standardise the episode's advantages before the step")
    entropy_coef: float = param(0.0, "weight of the entropy bonus", low=0)


class Reinforce:
    Config = ReinforceConfig

    def __init__(self, config: ReinforceConfig, info: EnvInfo):
        self.config = config
        self.device = info.device
        obs_dim = int(np.prod(info.observation_space.shape))
        self.policy = SoftmaxPolicy(obs_dim, int(info.action_space.n), config.hidden).to(self.device)
        self.value = StateValue(obs_dim, config.hidden).to(self.device)
        self.policy_optimizer = adam(self.policy.parameters(), config.policy_lr)
        self.value_optimizer = adam(self.value.parameters(), config.value_lr)
        self.episode = EpisodeBuffer()
        self.updates = 0

    def act(self, obs: np.ndarray, explore: bool) -> int:
        return self.policy.act(torch.as_tensor(obs, dtype=torch.float32, device=self.device), explore)

    def observe(self, transition: Transition) -> None:
        self.episode.add(transition)

    def end_episode(self) -> dict[str, float]:
        batch = self.episode.tensors(self.device)
        self.episode.clear()
        returns = returns_to_go(batch.reward, self.config.gamma)
        metrics = {}
        advantage = returns
        if self.config.baseline:
            value = self.value(batch.obs)
            value_loss = F.mse_loss(value, returns)
            gradient_step(self.value_optimizer, value_loss)
            advantage = returns - value.detach()
            metrics["losses/value"] = float(value_loss.detach())
        if self.config.normalize_advantages and advantage.numel() > 1:
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        distribution = self.policy.distribution(batch.obs)
        entropy = distribution.entropy().mean()
        policy_loss = -(distribution.log_prob(batch.action) * advantage).mean() - self.config.entropy_coef * entropy
        gradient_step(self.policy_optimizer, policy_loss)
        self.updates += 1
        return {**metrics, "updates": float(self.updates), "losses/policy": float(policy_loss.detach()), "policy/entropy": float(entropy.detach())}

    def policy_modules(self) -> dict[str, torch.nn.Module]:
        """What acting without exploration needs (stored alone as the run's policy.pt)."""
        return {"policy": self.policy}

    def state_dict(self) -> dict:
        return {"policy": self.policy.state_dict(), "value": self.value.state_dict(),
                "policy_optimizer": self.policy_optimizer.state_dict(),
                "value_optimizer": self.value_optimizer.state_dict(), "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.policy.load_state_dict(state["policy"])
        self.value.load_state_dict(state["value"])
        self.policy_optimizer.load_state_dict(state["policy_optimizer"])
        self.value_optimizer.load_state_dict(state["value_optimizer"])
        self.updates = state.get("updates", 0)     # a count for the log only: older checkpoints did not keep it
