"""The target functions of baselines/common/targets.py (TD3's clipped double Q and smoothed action, DDPG's
one-step target) with hand-computed numbers; tests/baselines/test_updates.py checks that the agents use them."""

import torch

from baselines.common.targets import clipped_double_q_target, one_step_target, smoothed_target_action


def test_target_takes_the_min_of_the_twins_and_bootstraps_after_truncation():
    # s' after a time-limit truncation is not terminal: terminated = 0 → bootstrap.
    reward = torch.tensor([1.0, -2.0])
    terminated = torch.tensor([0.0, 0.0])
    q1, q2 = torch.tensor([10.0, 3.0]), torch.tensor([8.0, 5.0])
    target = clipped_double_q_target(reward, terminated, q1, q2, gamma=0.9)
    # 1 + 0.9 * min(10, 8) = 8.2 ; -2 + 0.9 * min(3, 5) = 0.7
    torch.testing.assert_close(target, torch.tensor([8.2, 0.7]))


def test_target_does_not_bootstrap_after_termination():
    target = clipped_double_q_target(torch.tensor([1.5]), torch.tensor([1.0]), torch.tensor([100.0]),
                                     torch.tensor([90.0]), gamma=0.99)
    torch.testing.assert_close(target, torch.tensor([1.5]))


def test_smoothing_noise_is_clipped_and_the_action_kept_in_bounds():
    target_action = torch.tensor([0.2, 0.9, -0.5])
    noise = torch.tensor([0.7, 0.3, -0.1])      # the first is clipped to 0.5
    low, high = torch.tensor([-1.0] * 3), torch.tensor([1.0] * 3)
    action = smoothed_target_action(target_action, noise, noise_clip=0.5, low=low, high=high)
    # 0.2 + 0.5 = 0.7 ; 0.9 + 0.3 = 1.2 → 1.0 ; -0.5 - 0.1 = -0.6
    torch.testing.assert_close(action, torch.tensor([0.7, 1.0, -0.6]))


def test_ddpg_target_uses_its_single_critic():
    target = one_step_target(torch.tensor([1.0, 1.0]), torch.tensor([0.0, 1.0]), torch.tensor([4.0, 4.0]), 0.5)
    torch.testing.assert_close(target, torch.tensor([3.0, 1.0]))
