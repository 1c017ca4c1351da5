"""The discrete baselines' targets with hand-computed numbers."""

import torch

from baselines.common.policies import returns_to_go, td0_target
from baselines.common.targets import q_learning_target
from baselines.dqn import DQNConfig, epsilon_at


def test_returns_to_go_discount_each_later_reward():
    rewards = torch.tensor([1.0, 0.0, 2.0, -1.0])
    # G3 = -1 ; G2 = 2 + 0.5*(-1) = 1.5 ; G1 = 0 + 0.5*1.5 = 0.75 ; G0 = 1 + 0.5*0.75 = 1.375
    torch.testing.assert_close(returns_to_go(rewards, 0.5), torch.tensor([1.375, 0.75, 1.5, -1.0]))


def test_td0_target_bootstraps_until_termination():
    reward, terminated = torch.tensor([1.0, 1.0]), torch.tensor([0.0, 1.0])
    next_value = torch.tensor([4.0, 4.0])
    # bootstrap: 1 + 0.9*4 = 4.6; terminated: 1
    torch.testing.assert_close(td0_target(reward, terminated, next_value, 0.9), torch.tensor([4.6, 1.0]))


def test_dqn_target_stops_at_termination_but_bootstraps_after_truncation():
    next_q = torch.tensor([[1.0, 3.0], [1.0, 3.0]])
    # row 0: the episode was truncated (terminated = 0): 0.5 + 0.9*max(1, 3) = 3.2 ; row 1 terminated: 0.5
    target = q_learning_target(torch.tensor([0.5, 0.5]), torch.tensor([0.0, 1.0]), next_q, 0.9)
    torch.testing.assert_close(target, torch.tensor([3.2, 0.5]))


def test_epsilon_decays_linearly_then_stays():
    config = DQNConfig(epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_steps=100)
    assert epsilon_at(0, config) == 1.0
    assert abs(epsilon_at(50, config) - 0.55) < 1e-12
    assert abs(epsilon_at(1000, config) - 0.1) < 1e-12
