"""One-step TD(0) actor-critic: the paper's "vanilla actor-critic" for discrete actions.

A softmax actor and a state-value critic, one hidden layer of 20 units each (the paper's discrete setup),
and a target critic moved by τ after each update. Two schedules (`schedule`; the measurements behind the
default are in docs/method.md, "The discrete actor-critic's schedule"):

- `step` (the default): the paper's "in every time step t, the actor-critic algorithm updates parameters
  ... with temporal difference": one TD(0) update on each transition as it arrives, with the paper's
  learning rates under A2C's RMSprop and gradient clipping (what made it reach CliffWalking's optimum on
  every seed, as A2C does; Adam without clipping stays on the safe detour);
- `episode`: at each episode end, `epochs` passes over that episode's transitions in consecutive batches
  of `batch_size` (an earlier reading of the paper, kept to compare; passes 2 and on use samples of an older
  policy).

Both learn on-policy from the current episode only: replaying old transitions without importance weights
lets −log π(a|s)·δ of actions the policy has since abandoned grow without bound (the suite's first
version collapsed so on CartPole). `transitions_to_learn_from` (episode schedule) and `learn_online`
(step schedule) are where the active variant (`active-ac`) keeps only the selected step of each
interval; with every step kept it is this agent.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F

from baselines.common.batch import Batch
from baselines.common.episode import EpisodeBuffer
from baselines.common.networks import adam, gradient_step, rmsprop, soft_update
from baselines.common.policies import SoftmaxPolicy, StateValue, td0_target
from suite.core.agent import EnvInfo, Transition
from suite.core.config import param


Schedule = Literal["step", "episode"]
Optimizer = Literal["adam", "rmsprop"]
OPTIMIZERS = {"adam": adam, "rmsprop": rmsprop}


@dataclass(frozen=True)
class ACConfig:
    hidden: tuple[int, ...] = param((20,), "hidden layers of actor and critic (paper: one layer of 20)", low=1)
    actor_lr: float = param(1e-3, "learning rate of the actor (paper)", low=0, low_open=True)
    critic_lr: float = param(1e-2, "learning rate of the critic (paper)", low=0, low_open=True)
    schedule: Schedule = param("step", "step: one TD(0) update on each transition as it arrives (the paper's "
                               "vanilla actor-critic; the default, measured: docs/method.md); episode: at each "
                               "episode end, `epochs` passes over the episode in batches of `batch_size` (an "
                               "earlier reading of the paper)")
    batch_size: int = param(100, "transitions per gradient step under the episode schedule (paper)", low=1)
    epochs: int = param(4, "passes over each episode's transitions at its end, episode schedule (docs/method.md)",
                        low=1)
    gamma: float = param(0.99, "discount factor", low=0, high=1)
    tau: float = param(0.1, "Polyak rate of the critic's target network (the paper's 0.001, and why not: "
                            "docs/method.md, readings)", low=0, high=1)
    entropy_coef: float = param(0.0, "weight of the entropy bonus in the actor loss", low=0)
    optimizer: Optimizer = param("rmsprop", "optimiser of actor and critic: rmsprop (as A2C; the default, "
                                            "measured: docs/method.md) or adam (the paper's)")
    actor_max_grad_norm: float = param(0.5, "clip the actor's gradient to this L2 norm before its step "
                                            "(0: no clipping; A2C clips its gradient at 0.5)", low=0)
    critic_max_grad_norm: float = param(0.5, "clip the critic's gradient to this L2 norm before its step "
                                             "(0: no clipping)", low=0)


class ActorCriticNets(torch.nn.Module):
    def __init__(self, obs_dim: int, n_actions: int, hidden: tuple[int, ...]):
        super().__init__()
        self.actor = SoftmaxPolicy(obs_dim, n_actions, hidden)
        self.critic = StateValue(obs_dim, hidden)
        self.critic_target = copy.deepcopy(self.critic)

    def td_target(self, batch: Batch, gamma: float) -> torch.Tensor:
        """r + γ(1−term)V'(s′), V' the target critic (no gradient)."""
        with torch.no_grad():
            return td0_target(batch.reward, batch.terminated, self.critic_target(batch.next_obs), gamma)

    @torch.no_grad()
    def td_error(self, batch: Batch, gamma: float) -> torch.Tensor:
        """δ = r + γ(1−term)V'(s′) − V(s): the one δ that trains the networks (`actor_critic_update`, as the
        target minus the critic's value) and scores the steps for active selection."""
        return self.td_target(batch, gamma) - self.critic(batch.obs)


def actor_critic_update(nets: ActorCriticNets, actor_optimizer, critic_optimizer, batch: Batch,
                        config: ACConfig) -> dict[str, torch.Tensor]:
    """One TD(0) step on a batch of transitions: critic to r + γ(1−term)V'(s′), actor along δ·∇log π, then
    the target critic by τ."""
    target = nets.td_target(batch, config.gamma)
    value = nets.critic(batch.obs)
    critic_loss = F.mse_loss(value, target)
    advantage = (target - value).detach()                     # δ, as `ActorCriticNets.td_error`
    distribution = nets.actor.distribution(batch.obs)
    entropy = distribution.entropy().mean()
    actor_loss = -(distribution.log_prob(batch.action) * advantage).mean() - config.entropy_coef * entropy
    gradient_step(critic_optimizer, critic_loss, nets.critic, config.critic_max_grad_norm)
    gradient_step(actor_optimizer, actor_loss, nets.actor, config.actor_max_grad_norm)
    soft_update(nets.critic_target, nets.critic, config.tau)
    return {"losses/critic": critic_loss.detach(), "losses/actor": actor_loss.detach(),
            "policy/entropy": entropy.detach(), "td/abs_error": advantage.abs().mean()}


class ActorCritic:
    Config = ACConfig

    def __init__(self, config: ACConfig, info: EnvInfo):
        self.config = config
        self.device = info.device
        obs_dim = int(np.prod(info.observation_space.shape))
        self.nets = ActorCriticNets(obs_dim, int(info.action_space.n), config.hidden).to(self.device)
        optimizer = OPTIMIZERS[config.optimizer]
        self.actor_optimizer = optimizer(self.nets.actor.parameters(), config.actor_lr)
        self.critic_optimizer = optimizer(self.nets.critic.parameters(), config.critic_lr)
        self.episode = EpisodeBuffer()
        self.pending: dict[str, list[torch.Tensor]] = {}
        """Metrics of the updates since the episode started, averaged at its end."""
        self.updates = 0

    def act(self, obs: np.ndarray, explore: bool) -> int:
        return self.nets.actor.act(torch.as_tensor(obs, dtype=torch.float32, device=self.device), explore)

    def observe(self, transition: Transition) -> None:
        self.episode.add(transition)
        if self.config.schedule == "step":
            self.learn_online()

    def learn_online(self) -> None:
        """The step schedule, after each transition: TD(0) on it (a hook: active-ac learns per interval)."""
        self.update(self.episode.tensors(self.device, start=len(self.episode) - 1), steps=1)

    def update(self, batch: Batch, steps: int) -> None:
        """`steps` TD(0) updates on `batch`, their metrics kept for the episode's log."""
        for _ in range(steps):
            for name, value in actor_critic_update(self.nets, self.actor_optimizer, self.critic_optimizer,
                                                   batch, self.config).items():
                self.pending.setdefault(name, []).append(value)
            self.updates += 1

    def transitions_to_learn_from(self, episode: Batch) -> tuple[Batch, dict[str, float]]:
        """The transitions an episode contributes (all of them here) and diagnostics about the choice."""
        return episode, {}

    def gradient_steps(self, episode_length: int, kept: int) -> int:
        """Gradient steps at an episode's end: `epochs` passes over its transitions in batches."""
        return self.config.epochs * math.ceil(kept / self.config.batch_size)

    def learn_at_episode_end(self) -> dict[str, float]:
        """The episode schedule: `gradient_steps` updates over the kept transitions, in consecutive batches."""
        episode = self.episode.tensors(self.device)
        kept, diagnostics = self.transitions_to_learn_from(episode)
        size, batch_size = kept.size, self.config.batch_size
        batches = math.ceil(size / batch_size)
        for step in range(self.gradient_steps(episode.size, size)):
            start = (step % batches) * batch_size   # consecutive batches, cycling over the transitions
            self.update(kept.rows(slice(start, start + batch_size)), steps=1)
        return diagnostics

    def finish_online_episode(self) -> dict[str, float]:
        """The step schedule's episode end: nothing left to learn here (active-ac's last interval is)."""
        return {}

    def end_episode(self) -> dict[str, float]:
        diagnostics = (self.learn_at_episode_end() if self.config.schedule == "episode"
                       else self.finish_online_episode())
        self.episode.clear()
        metrics = {name: float(torch.stack(values).mean()) for name, values in self.pending.items()}
        self.pending.clear()
        return {**metrics, "updates": float(self.updates), **diagnostics}

    def policy_modules(self) -> dict[str, torch.nn.Module]:
        """What acting without exploration needs (stored alone as the run's policy.pt)."""
        return {"actor": self.nets.actor}

    def state_dict(self) -> dict:
        return {"nets": self.nets.state_dict(), "actor_optimizer": self.actor_optimizer.state_dict(),
                "critic_optimizer": self.critic_optimizer.state_dict(), "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.nets.load_state_dict(state["nets"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.updates = state.get("updates", 0)     # a count for the log only: older checkpoints did not keep it
