"""DQN (Mnih et al. 2015) with a replay buffer, a periodically copied target network, ε-greedy
exploration with a linear decay, the Huber loss and gradient-norm clipping.

Defaults are rl-baselines3-zoo's tuned CartPole-v1 DQN (their `dqn.yml`): [256, 256], Adam 2.3e-3,
batch 64, 10⁵ buffer, learning from step 1,000, 128 gradient steps every 256 environment steps, target
copied every 10 steps, ε from 1 to 0.04 over the first 8,000 steps (16% of their 5·10⁴).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from baselines.common.batch import Batch
from baselines.common.metrics import mean_metrics
from baselines.common.networks import adam, gradient_step, mlp
from baselines.common.replay import ReplayBuffer, replay_capacity
from baselines.common.targets import q_learning_target
from suite.core.agent import EnvInfo, Transition
from suite.core.config import param
from suite.core.errors import UsageError
from suite.core.seeding import derive_seed


@dataclass(frozen=True)
class DQNConfig:
    hidden: tuple[int, ...] = param((256, 256), "hidden layers of the Q-network", low=1)
    lr: float = param(2.3e-3, "Adam learning rate", low=0, low_open=True)
    batch_size: int = param(64, "minibatch size", low=1)
    buffer_size: int = param(100_000, "replay capacity in transitions", low=1)
    learning_starts: int = param(1000, "environment steps before the first update", low=0)
    train_every: int = param(256, "environment steps between training phases", low=1)
    gradient_steps: int = param(128, "gradient steps per training phase", low=1)
    target_update_every: int = param(10, "environment steps between copies of the target network", low=1)
    gamma: float = param(0.99, "discount factor", low=0, high=1)
    epsilon_start: float = param(1.0, "initial exploration rate", low=0, high=1)
    epsilon_end: float = param(0.04, "final exploration rate", low=0, high=1)
    epsilon_decay_steps: int = param(8000, "steps of the linear decay from start to end", low=1)
    max_grad_norm: float = param(10.0, "gradient-norm clip", low=0, low_open=True)

    def check(self) -> None:
        if self.batch_size > self.buffer_size:
            raise UsageError(f"batch_size={self.batch_size} exceeds buffer_size={self.buffer_size}: a minibatch "
                             "larger than the replay memory")

    def steps_before_learning(self) -> int:
        """The first training phase's step (the first multiple of train_every from learning_starts on), and
        at least a minibatch of transitions (one larger than every transition a run stores is never useful)."""
        first = max(math.ceil(self.learning_starts / self.train_every), 1) * self.train_every
        return max(first, self.batch_size)


def epsilon_at(step: int, config: DQNConfig) -> float:
    """Linear decay from epsilon_start to epsilon_end over epsilon_decay_steps, then constant."""
    fraction = min(step / config.epsilon_decay_steps, 1.0)
    return config.epsilon_start + fraction * (config.epsilon_end - config.epsilon_start)


class DQN:
    Config = DQNConfig

    def __init__(self, config: DQNConfig, info: EnvInfo):
        self.config = config
        self.device = info.device
        obs_dim = int(np.prod(info.observation_space.shape))
        self.n_actions = int(info.action_space.n)
        self.q = mlp(obs_dim, config.hidden, self.n_actions).to(self.device)
        self.q_target = copy.deepcopy(self.q)
        self.optimizer = adam(self.q.parameters(), config.lr)
        capacity = replay_capacity(config.buffer_size, info.max_transitions)
        self.buffer = ReplayBuffer(info.workdir / "replay", capacity, {
            "obs": ((obs_dim,), np.float32), "action": ((), np.int64), "reward": ((), np.float32),
            "next_obs": ((obs_dim,), np.float32), "terminated": ((), np.float32)})
        self.rng = np.random.default_rng(derive_seed(info.seed, "agent"))
        self.env_steps = 0
        self.updates = 0
        self.pending: list[dict[str, torch.Tensor]] = []

    def act(self, obs: np.ndarray, explore: bool) -> int:
        if explore and self.rng.random() < epsilon_at(self.env_steps, self.config):
            return int(self.rng.integers(self.n_actions))
        with torch.no_grad():
            return int(self.q(torch.as_tensor(obs, dtype=torch.float32, device=self.device)).argmax())

    def observe(self, transition: Transition) -> None:
        self.buffer.add(obs=transition.obs, action=transition.action, reward=transition.reward,
                        next_obs=transition.next_obs, terminated=float(transition.terminated))
        self.env_steps += 1
        if self.env_steps >= self.config.learning_starts and self.env_steps % self.config.train_every == 0:
            for _ in range(self.config.gradient_steps):
                self.pending.append(self.update(Batch.of(self.buffer.sample(self.config.batch_size, self.device))))
        if self.env_steps % self.config.target_update_every == 0:
            self.q_target.load_state_dict(self.q.state_dict())

    def td_target(self, batch: Batch) -> torch.Tensor:
        """r + γ(1−term)·max_a Q'(s′, a), Q' the target network (a hook: Double DQN lets the online network
        pick the action that Q' values)."""
        with torch.no_grad():
            return q_learning_target(batch.reward, batch.terminated, self.q_target(batch.next_obs), self.config.gamma)

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        target = self.td_target(batch)
        q = self.q(batch.obs).gather(1, batch.action.unsqueeze(1)).squeeze(1)
        loss = F.smooth_l1_loss(q, target)
        gradient_step(self.optimizer, loss, self.q, self.config.max_grad_norm)
        self.updates += 1
        return {"losses/td": loss.detach(), "values/q": q.detach().mean()}

    def end_episode(self) -> dict[str, float]:
        metrics = {"explore/epsilon": epsilon_at(self.env_steps, self.config), "updates": float(self.updates),
                   **mean_metrics(self.pending)}
        self.pending.clear()
        return metrics

    def policy_modules(self) -> dict[str, torch.nn.Module]:
        """What acting without exploration needs (stored alone as the run's policy.pt)."""
        return {"q": self.q}

    def state_dict(self) -> dict:
        return {"q": self.q.state_dict(), "q_target": self.q_target.state_dict(),
                "optimizer": self.optimizer.state_dict(), "rng": self.rng.bit_generator.state,
                "buffer": self.buffer.state_dict(), "env_steps": self.env_steps, "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.q.load_state_dict(state["q"])
        self.q_target.load_state_dict(state["q_target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.rng.bit_generator.state = state["rng"]
        self.buffer.load_state_dict(state["buffer"])
        self.env_steps = state["env_steps"]
        self.updates = state.get("updates", 0)     # a count for the log only: older checkpoints did not keep it
