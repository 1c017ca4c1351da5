"""The skeleton every off-policy actor-critic agent shares (DDPG, TD3, active multi-step TD, SAC).

`OffPolicyAgent` owns the replay buffer, the training schedule, the actor's step and the target updates,
and the state hand-over; how the actor is built and acts is a hook, so a stochastic actor (SAC's) uses
the same skeleton as a deterministic one. `DeterministicPolicyAgent` is the deterministic actor with
Gaussian exploration and a target copy that DDPG, TD3 and active multi-step TD share. A subclass
overrides the hooks `OffPolicyAgent` lists (at the least `update`, how one gradient update goes, and
`actor_loss`, what its actor descends).
"""

from __future__ import annotations

import abc
import copy
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from baselines.common.batch import Batch
from baselines.common.metrics import mean_metrics
from baselines.common.networks import DeterministicActor, TwinCritic, adam, frozen, gradient_step, soft_update
from baselines.common.replay import ReplayBuffer, replay_capacity
from suite.core.agent import EnvInfo, Transition
from suite.core.config import param
from suite.core.errors import UsageError
from suite.core.seeding import derive_seed

Schedule = Literal["per-episode", "per-step"]

DEFAULT_SCHEDULE: Schedule = "per-episode"
"""The one place the continuous algorithms' training schedule is chosen. Per-episode (at each episode
end, as many updates as the episode had steps) is the 2018 TD3 reference loop that produced the
numbers the paper's Table 1 quotes, and the loop the paper's method was built on."""


@dataclass(frozen=True)
class OffPolicyConfig:
    actor_hidden: tuple[int, ...] = param((400, 300), "actor hidden layer sizes (TD3 paper)", low=1)
    critic_hidden: tuple[int, ...] = param((400, 300), "critic hidden layer sizes (TD3 paper)", low=1)
    actor_lr: float = param(1e-3, "Adam learning rate of the actor", low=0, low_open=True)
    critic_lr: float = param(1e-3, "Adam learning rate of the critic(s)", low=0, low_open=True)
    batch_size: int = param(100, "minibatch size per update", low=1)
    gamma: float = param(0.99, "discount factor", low=0, high=1)
    tau: float = param(0.005, "target network Polyak rate", low=0, high=1)
    buffer_size: int = param(1_000_000, "replay capacity in transitions", low=1)
    schedule: Schedule = param(DEFAULT_SCHEDULE, "per-episode: at each episode end, one update per step of the "
                               "episode (2018 TD3 code); per-step: one update after every step")

    def check(self) -> None:
        if self.batch_size > self.buffer_size:
            raise UsageError(f"batch_size={self.batch_size} exceeds buffer_size={self.buffer_size}: the agent updates "
                             "once its replay holds a minibatch, which it never would")

    def steps_before_learning(self) -> int:
        """The fewest environment steps before the first update: a minibatch of stored transitions."""
        return self.batch_size


@dataclass(frozen=True)
class DeterministicPolicyConfig(OffPolicyConfig):
    exploration_noise: float = param(0.1, "std of the Gaussian exploration noise, in units of the action half-range",
                                     low=0)


class OffPolicyAgent(abc.ABC):
    """Acts through its actor, stores transitions, and trains on the configured schedule.

    A subclass overrides these hooks (each returns what it computes; the build hooks are called once, in
    __init__, in this order, so that the networks' initial weights come from the seed in one order):
      build_actor() → the actor module     build_actor_target() → its target copy, or None (SAC has none)
      build_critic() → the critic module   build_buffer() → the replay buffer
      policy_action(state, explore) → a    the action before clipping to the bounds (`act` clips)
      store(transition)                    after every step, in `observe`: what goes into the buffer
      sample_batch() → a batch             before every update
      update(batch) → metrics              one gradient step (loss tensors, not floats: no host sync)
      actor_loss(batch) → loss             what update_actor_and_targets descends, the critic frozen
      update_targets()                     after each actor step: every target network τ toward its network
      end_episode() → metrics              the agent protocol's; the default is
                                           learn_at_episode_end(take_episode_steps())
    """

    Config = OffPolicyConfig

    def __init__(self, config: OffPolicyConfig, info: EnvInfo):
        self.config = config
        self.info = info
        self.device = info.device
        space = info.action_space
        obs_dim, act_dim = int(np.prod(info.observation_space.shape)), int(np.prod(space.shape))
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.low = torch.as_tensor(space.low, dtype=torch.float32, device=self.device)
        self.high = torch.as_tensor(space.high, dtype=torch.float32, device=self.device)
        self.action_scale = (self.high - self.low) / 2
        self._np_low, self._np_high = space.low.astype(np.float32), space.high.astype(np.float32)
        self.actor = self.build_actor().to(self.device)
        self.actor_target = self.build_actor_target()
        self.actor_optimizer = adam(self.actor.parameters(), config.actor_lr)
        self.critic = self.build_critic().to(self.device)
        self.critic_target = copy.deepcopy(self.critic)
        self.critic_optimizer = adam(self.critic.parameters(), config.critic_lr)
        self.rng = np.random.default_rng(derive_seed(info.seed, "agent"))
        self.buffer = self.build_buffer()
        self.env_steps = 0
        self.episode_steps = 0
        self.updates = 0
        self.pending_metrics: list[dict[str, torch.Tensor]] = []

    # -- construction hooks ------------------------------------------------------------------
    @abc.abstractmethod
    def build_actor(self) -> torch.nn.Module:
        """The actor (moved to the device by the caller)."""

    def build_actor_target(self) -> torch.nn.Module | None:
        """A target copy of the actor, τ-averaged after each actor step (None: the algorithm has none)."""
        return copy.deepcopy(self.actor)

    def build_critic(self) -> torch.nn.Module:
        return TwinCritic(self.obs_dim, self.act_dim, self.config.critic_hidden)

    def build_buffer(self) -> ReplayBuffer:
        capacity = replay_capacity(self.config.buffer_size, self.info.max_transitions)
        return ReplayBuffer(self.info.workdir / "replay", capacity, {
            "obs": ((self.obs_dim,), np.float32), "action": ((self.act_dim,), np.float32),
            "reward": ((), np.float32), "next_obs": ((self.obs_dim,), np.float32),
            "terminated": ((), np.float32)})

    # -- the agent protocol ------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        state = torch.as_tensor(obs, dtype=torch.float32, device=self.device).reshape(1, -1)
        return np.clip(self.policy_action(state, explore), self._np_low, self._np_high).astype(np.float32)

    @abc.abstractmethod
    def policy_action(self, state: torch.Tensor, explore: bool) -> np.ndarray:
        """The action for one state (a 1 × obs_dim tensor), exploring or not, before clipping to the bounds;
        exploration noise drawn from `self.rng`, whose state the checkpoint carries."""

    def observe(self, transition: Transition) -> None:
        self.store(transition)
        self.env_steps += 1
        self.episode_steps += 1
        if self.config.schedule == "per-step" and self.env_steps >= max(self.info.random_steps, self.config.batch_size):
            self.pending_metrics.append(self.train(1))

    def store(self, transition: Transition) -> None:
        self.buffer.add(obs=transition.obs, action=transition.action, reward=transition.reward,
                        next_obs=transition.next_obs, terminated=float(transition.terminated))

    def end_episode(self) -> dict[str, float]:
        return self.learn_at_episode_end(self.take_episode_steps())

    def take_episode_steps(self) -> int:
        """The steps of the episode that just ended (the counter starts again for the next one)."""
        steps, self.episode_steps = self.episode_steps, 0
        return steps

    def learn_at_episode_end(self, updates: int) -> dict[str, float]:
        """`updates` gradient steps under the per-episode schedule (none before a batch is stored), and the
        mean of every update's metrics since the last episode end."""
        if self.config.schedule == "per-episode" and self.buffer.size >= self.config.batch_size:
            self.pending_metrics.append(self.train(updates))
        metrics = mean_metrics(self.pending_metrics)
        self.pending_metrics.clear()
        metrics["updates"] = float(self.updates)
        return metrics

    def train(self, iterations: int) -> dict[str, torch.Tensor]:
        """`iterations` gradient updates; metrics summed as tensors so the loop never waits on the host."""
        totals: dict[str, torch.Tensor] = {}
        counts: dict[str, int] = {}
        for _ in range(iterations):
            batch = self.sample_batch()
            for name, value in self.update(batch).items():
                totals[name] = totals[name] + value if name in totals else value
                counts[name] = counts.get(name, 0) + 1
            self.updates += 1
        return {name: totals[name] / counts[name] for name in totals}

    def sample_batch(self) -> Batch:
        return Batch.of(self.buffer.sample(self.config.batch_size, self.device))

    @abc.abstractmethod
    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One gradient step on `batch`; returns loss tensors (not floats: no host sync here)."""

    def update_actor_and_targets(self, batch: Batch) -> torch.Tensor:
        """One actor step down `actor_loss` (the critic frozen), then `update_targets`; returns the actor's
        loss. The step DDPG, TD3 and SAC take (SAC's loss holds its log π and temperature)."""
        with frozen(self.critic):
            actor_loss = self.actor_loss(batch)
        gradient_step(self.actor_optimizer, actor_loss)
        self.update_targets()
        return actor_loss.detach()

    def update_targets(self) -> None:
        """The critic's target, then the actor's where there is one, τ toward their networks."""
        soft_update(self.critic_target, self.critic, self.config.tau)
        if self.actor_target is not None:
            soft_update(self.actor_target, self.actor, self.config.tau)

    @abc.abstractmethod
    def actor_loss(self, batch: Batch) -> torch.Tensor:
        """The actor's loss on `batch` (DDPG's −Q, TD3's −Q1, SAC's α log π − min Q), the critic frozen."""

    def policy_modules(self) -> dict[str, torch.nn.Module]:
        """What acting without exploration needs (stored alone as the run's policy.pt)."""
        return {"actor": self.actor}

    # -- state -------------------------------------------------------------------------------
    def modules(self) -> dict[str, torch.nn.Module | torch.optim.Optimizer]:
        return {"actor": self.actor, **({"actor_target": self.actor_target} if self.actor_target is not None else {}),
                "critic": self.critic, "critic_target": self.critic_target, "actor_optimizer": self.actor_optimizer,
                "critic_optimizer": self.critic_optimizer}

    def state_dict(self) -> dict:
        return {"modules": {name: m.state_dict() for name, m in self.modules().items()},
                "rng": self.rng.bit_generator.state, "buffer": self.buffer.state_dict(),
                "counters": {"env_steps": self.env_steps, "episode_steps": self.episode_steps,
                             "updates": self.updates}}

    def load_state_dict(self, state: dict) -> None:
        for name, module in self.modules().items():
            module.load_state_dict(state["modules"][name])
        self.rng.bit_generator.state = state["rng"]
        self.buffer.load_state_dict(state["buffer"])
        for name, value in state["counters"].items():
            setattr(self, name, value)



class DeterministicPolicyAgent(OffPolicyAgent):
    """μ(s), tanh-squashed to the bounds, exploring with μ(s) + N(0, σ²) (σ: `exploration_noise` half-ranges),
    and a target copy of the actor: DDPG's, TD3's and active multi-step TD's actor."""

    Config = DeterministicPolicyConfig

    def __init__(self, config: DeterministicPolicyConfig, info: EnvInfo):
        super().__init__(config, info)
        self.last_exploration = np.zeros(self.act_dim, np.float32)
        """The exploration noise added to the last exploring action, before clipping to the bounds."""

    def build_actor(self) -> torch.nn.Module:
        space = self.info.action_space
        return DeterministicActor(self.obs_dim, self.act_dim, self.config.actor_hidden, space.low, space.high)

    @torch.no_grad()
    def policy_action(self, state: torch.Tensor, explore: bool) -> np.ndarray:
        action = self.actor(state)[0].cpu().numpy()
        if explore:
            noise = self.rng.normal(0.0, self.config.exploration_noise, size=action.shape)
            self.last_exploration = noise.astype(np.float32) * ((self._np_high - self._np_low) / 2)
            action = action + self.last_exploration
        return action
