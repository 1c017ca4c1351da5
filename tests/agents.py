"""Small seeded agents and hand-set inputs that the algorithm and baseline tests share: one place, so that no
test module imports another."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from algorithms.amtd import AMTD, AMTDConfig
from baselines.common.batch import Batch
from suite.core import config as cfg
from suite.core.agent import EnvInfo, Transition
from suite.methods.registry import algorithm


# -- continuous agents (the off-policy baselines and amtd) --
OBS, ACT = 3, 2
BOX = gym.spaces.Box(-2.0, 2.0, (ACT,), np.float32)          # a half-range of 2: a forgotten scale shows


def continuous_agent(algo: str, tmp_path, space=BOX, obs_dim=OBS, **overrides):
    entry = algorithm(algo)
    small = {"actor_hidden": [8], "critic_hidden": [8], "batch_size": 4} if entry.kind == "continuous" else {}
    config = cfg.with_overrides(entry.config_class()(), {**small, **overrides})
    info = EnvInfo(observation_space=gym.spaces.Box(-1, 1, (obs_dim,), np.float32), action_space=space,
                   random_steps=0, seed=0, device="cpu", workdir=tmp_path / algo, max_transitions=64)
    torch.manual_seed(0)
    return entry.agent_class()(config, info)


def transitions(count: int, truncate_last: bool = False, terminate_last: bool = False, seed: int = 0):
    rng = np.random.default_rng(seed)
    for t in range(count):
        last = t == count - 1
        yield Transition(rng.uniform(-1, 1, OBS).astype(np.float32), rng.uniform(-2, 2, ACT).astype(np.float32),
                         float(rng.normal()), rng.uniform(-1, 1, OBS).astype(np.float32),
                         terminated=terminate_last and last, truncated=truncate_last and last)


# -- discrete agents (the actor-critic and active-ac) --
DISCRETE_OBS = 4


def discrete_agent(algo: str, tmp_path, **overrides):
    entry = algorithm(algo)
    config = cfg.with_overrides(entry.config_class()(), {"hidden": [8], **overrides})
    info = EnvInfo(observation_space=gym.spaces.Box(0, 1, (DISCRETE_OBS,), np.float32),
                   action_space=gym.spaces.Discrete(3), random_steps=0, seed=0, device="cpu", workdir=tmp_path)
    torch.manual_seed(0)
    return entry.agent_class()(config, info)


def constant(module: torch.nn.Module, value: float) -> None:
    """Every weight 0 and the output bias `value`: V(s) = value for every s."""
    with torch.no_grad():
        for parameter in module.parameters():
            parameter.zero_()
        list(module.parameters())[-1].fill_(value)


def transition(t: int, terminated: bool = False) -> Transition:
    obs = np.eye(DISCRETE_OBS, dtype=np.float32)[t % DISCRETE_OBS]
    next_obs = np.eye(DISCRETE_OBS, dtype=np.float32)[(t + 1) % DISCRETE_OBS]
    return Transition(obs, t % 3, 0.5, next_obs, terminated, False)


def hand_set(agent) -> Batch:
    """V ≡ 2, V' ≡ 1, and two transitions of reward 0.5, the second one terminal."""
    constant(agent.nets.critic, 2.0)
    constant(agent.nets.critic_target, 1.0)
    return Batch(obs=torch.eye(DISCRETE_OBS)[:2], action=torch.tensor([0, 1]), reward=torch.tensor([0.5, 0.5]),
                 next_obs=torch.eye(DISCRETE_OBS)[1:3], terminated=torch.tensor([0.0, 1.0]))


# -- amtd with a hand-filled thinned replay --
AMTD_GAMMA = 0.5


def constant_critic(critic, value):
    with torch.no_grad():
        for p in critic.parameters():
            p.zero_()
        critic.body[-1].bias.fill_(value)


def agent_with_two_episodes(tmp_path: Path, **overrides) -> AMTD:
    """Q'₁ ≡ 2, Q'₂ ≡ 4 (min 2, mean 3); episode 1 (terminated): tuples 0-2; episode 2 (truncated): 3-4."""
    info = EnvInfo(gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)), 0, 0, "cpu", tmp_path)
    config = AMTDConfig(gamma=AMTD_GAMMA, lookahead=3, critic_hidden=(1,), actor_hidden=(4,), **overrides)
    agent = AMTD(config, info)
    constant_critic(agent.critic_target.critic1, 2.0)
    constant_critic(agent.critic_target.critic2, 4.0)
    rows = [  # action, terminated, G, Δ, episode, episode terminated
        (1.0, 0, 1.5, 2, 1, 1), (0.0, 0, 1.75, 3, 1, 1), (1.0, 1, 1.0, 1, 1, 1),
        (0.0, 0, 1.5, 2, 2, 0), (0.0, 0, 1.5, 2, 2, 0)]
    for action, terminated, g, gap, episode, episode_terminated in rows:
        agent.buffer.add(obs=np.zeros(2), action=[action], reward=1.0, next_obs=np.zeros(2), terminated=terminated,
                         accumulated=g, gap=gap, episode=episode, episode_terminated=episode_terminated)
    return agent


def targets(agent: AMTD) -> torch.Tensor:
    return agent.critic_target_values(agent.buffer.sequences(torch.arange(5), agent.config.lookahead)).values
