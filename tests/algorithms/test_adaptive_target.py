"""The adaptive multi-step target with hand-computed numbers (γ = 0.5 keeps the arithmetic short)."""

import torch

from algorithms.adaptive_target import adaptive_target, lookahead_weights, multi_step_backups
from baselines.common.targets import clipped_double_q_target

GAMMA = 0.5


def test_weights_halve_with_each_lookahead():
    torch.testing.assert_close(lookahead_weights(3), torch.tensor([1.0, 0.5, 0.25]))


def test_backups_over_gaps_bootstrap_from_the_mean_of_the_twins():
    # tuple i: G_i = 2, Δ_i = 1 ; tuple i+1: G = 4, Δ = 2 ; Q̄' at s_{t_{i+1}} = 8, at s_{t_{i+2}} = 16
    backups = multi_step_backups(torch.tensor([[2.0, 4.0]]), torch.tensor([[1, 2]]), torch.tensor([[8.0, 16.0]]),
                                 torch.tensor([[0.0, 0.0]]), GAMMA)
    # R2 = 2 + 0.5^1 * 8 = 6 ; R3 = 2 + 0.5*4 + 0.5^3 * 16 = 6
    torch.testing.assert_close(backups, torch.tensor([[6.0, 6.0]]))


def test_no_bootstrap_past_a_termination_inside_the_lookahead():
    # the episode terminates at the end of segment i+1: R3 = 2 + 0.5*4 = 4 (no value added)
    backups = multi_step_backups(torch.tensor([[2.0, 4.0]]), torch.tensor([[1, 2]]), torch.tensor([[8.0, 16.0]]),
                                 torch.tensor([[0.0, 1.0]]), GAMMA)
    torch.testing.assert_close(backups, torch.tensor([[6.0, 4.0]]))


def test_average_of_backups_weighted_by_lambda():
    # R1 = 3, R2 = 6, R3 = 12 : (1*3 + .5*6 + .25*12) / 1.75 = 9 / 1.75
    target = adaptive_target(torch.tensor([3.0]), torch.tensor([[6.0, 12.0]]), torch.tensor([[1, 1]]),
                             torch.tensor([[1, 1]]))
    torch.testing.assert_close(target, torch.tensor([9.0 / 1.75]))


def test_a_switch_off_and_a_truncated_backup_drop_out_of_the_average():
    one_step, backups = torch.tensor([3.0, 3.0]), torch.tensor([[6.0, 12.0], [6.0, float("nan")]])
    # row 0: the classifier switches R3 off → (3 + .5*6) / 1.5 = 4
    # row 1: R3 would reach past a truncation (unavailable, its value undefined) → also 4
    target = adaptive_target(one_step, backups, available=torch.tensor([[1, 1], [1, 0]]),
                             switches=torch.tensor([[1, 0], [1, 1]]))
    torch.testing.assert_close(target, torch.tensor([4.0, 4.0]))


def test_with_every_backup_off_the_target_is_td3s():
    reward, terminated = torch.tensor([1.0, 2.0]), torch.tensor([0.0, 1.0])
    q1, q2 = torch.tensor([4.0, 4.0]), torch.tensor([6.0, 6.0])
    one_step = clipped_double_q_target(reward, terminated, q1, q2, GAMMA)
    target = adaptive_target(one_step, torch.zeros(2, 2), torch.zeros(2, 2), torch.ones(2, 2))
    torch.testing.assert_close(target, torch.tensor([3.0, 2.0]))
