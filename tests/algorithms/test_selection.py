"""Interval selection and thinned trajectories with hand-computed numbers."""

import pytest
import torch

from algorithms.selection import (argmax_in_intervals, first_in_intervals, interval_for_episode, normalised_term,
                                  random_in_intervals, selection_score)
from algorithms.thinning import gaps_and_accumulated_rewards


def test_argmax_per_interval_with_a_short_last_interval():
    scores = torch.tensor([0.1, 0.9, 0.3, 0.2, 0.5, 0.8, 0.7, 0.6, 0.4, 1.0])
    # K = 4: [0..3] → 1, [4..7] → 5, [8..9] (short) → 9
    assert argmax_in_intervals(scores, 4).tolist() == [1, 5, 9]
    assert argmax_in_intervals(scores, 1).tolist() == list(range(10))


def test_ablations_pick_one_step_inside_each_interval():
    assert first_in_intervals(10, 4).tolist() == [0, 4, 8]
    picks = random_in_intervals(10, 4, torch.Generator().manual_seed(0))
    assert [lo <= p < hi for p, (lo, hi) in zip(picks.tolist(), [(0, 4), (4, 8), (8, 10)])] == [True] * 3


def test_schedule_cycles_through_the_interval_list():
    assert [interval_for_episode((8, 4, 2, 1), e) for e in range(6)] == [8, 4, 2, 1, 8, 4]


def test_the_raw_score_is_squared_td_error_plus_beta_policy_term():
    score = selection_score(torch.tensor([4.0, 1.0]), torch.tensor([0.5, 1.0]), beta=0.1, norm="none")
    torch.testing.assert_close(score.total, torch.tensor([4.05, 1.1]))
    torch.testing.assert_close(score.td, torch.tensor([4.0, 1.0]))
    torch.testing.assert_close(score.policy, torch.tensor([0.05, 0.1]))


def test_mean_normalisation_puts_both_terms_on_one_scale():
    td, policy = torch.tensor([1.0, 3.0, 0.0, 4.0]), torch.tensor([2000.0, 0.0, 6000.0, 0.0])
    # ⟨δ²⟩ = 2, ⟨P⟩ = 2000: N(δ²) = [.5, 1.5, 0, 2], N(P) = [1, 0, 3, 0]
    torch.testing.assert_close(selection_score(td, policy, beta=1.0, norm="mean").total, torch.tensor([1.5, 1.5, 3.0, 2.0]))
    torch.testing.assert_close(selection_score(td, policy, beta=0.5, norm="mean").total, torch.tensor([1.0, 1.5, 1.5, 2.0]))


def test_rank_normalisation_is_the_dense_rank_in_zero_one_with_ties_shared():
    torch.testing.assert_close(normalised_term(torch.tensor([5.0, 1e-3, 5.0, 70.0]), "rank"),
                               torch.tensor([0.5, 0.0, 0.5, 1.0]))
    td, policy = torch.tensor([1.0, 3.0, 2.0]), torch.tensor([300.0, 100.0, 200.0])
    torch.testing.assert_close(selection_score(td, policy, beta=1.0, norm="rank").total, torch.tensor([1.0, 1.0, 1.0]))
    torch.testing.assert_close(selection_score(td, policy, beta=2.0, norm="rank").total, torch.tensor([2.0, 1.0, 1.5]))


def test_the_end_points_keep_one_term_alone():
    td, policy = torch.tensor([1.0, 3.0, 2.0]), torch.tensor([300.0, 100.0, 200.0])
    for norm in ("rank", "mean", "none"):
        torch.testing.assert_close(selection_score(td, policy, 7.0, norm, "td").total,
                                   selection_score(td, policy, 0.0, norm).total)
        torch.testing.assert_close(selection_score(td, policy, 7.0, norm, "policy").total, normalised_term(policy, norm))


def test_degenerate_terms_normalise_to_zero_instead_of_dividing_by_nothing():
    for norm in ("rank", "mean"):
        assert normalised_term(torch.zeros(5), norm).tolist() == [0.0] * 5               # warm-up: no policy term
        assert normalised_term(torch.full((4,), 1e-20), norm).tolist() == [0.0] * 4      # a saturated actor
        assert torch.isfinite(normalised_term(torch.tensor([3.0]), norm)).all()          # a one-step episode
    assert normalised_term(torch.full((3,), 2.0), "rank").tolist() == [0.0] * 3          # a constant term
    # the TD error alone decides where the policy term is zero over the episode
    assert argmax_in_intervals(selection_score(torch.tensor([1.0, 5.0, 2.0, 0.5]), torch.zeros(4), 1.0, "mean").total,
                               4).tolist() == [1]


def test_gaps_and_accumulated_rewards_on_a_ten_step_trajectory():
    rewards = torch.arange(1.0, 11.0)            # r_t = t + 1 for t = 0..9
    selected = torch.tensor([1, 5, 9])
    gaps, accumulated = gaps_and_accumulated_rewards(rewards, selected, gamma=0.9)
    assert gaps.tolist() == [4, 4, 1]
    # G₁ = r1 + .9 r2 + .81 r3 + .729 r4 = 2 + 2.7 + 3.24 + 3.645 = 11.585
    # G₂ = r5 + .9 r6 + .81 r7 + .729 r8 = 6 + 6.3 + 6.48 + 6.561 = 25.341 ; G₃ = r9 = 10
    torch.testing.assert_close(accumulated, torch.tensor([11.585, 25.341, 10.0]))


def test_with_every_step_selected_the_accumulated_reward_is_the_reward():
    rewards = torch.tensor([1.0, -2.0, 3.0])
    gaps, accumulated = gaps_and_accumulated_rewards(rewards, torch.arange(3), gamma=0.99)
    assert gaps.tolist() == [1, 1, 1]
    torch.testing.assert_close(accumulated, rewards)


def test_agreement_counts_only_intervals_where_the_term_is_not_zero():
    from algorithms.selection import agreement
    # K = 2: intervals [0, 1], [2, 3], [4, 5]; the first two are warm-up (zero), the third has its argmax at 5
    term = torch.tensor([0.0, 0.0, 0.0, 0.0, 1.0, 3.0])
    assert agreement(term, torch.tensor([0, 3, 5]), 2) == 1.0
    assert agreement(term, torch.tensor([0, 3, 4]), 2) == 0.0
    assert agreement(torch.zeros(6), torch.tensor([0, 2, 4]), 2) is None


def test_an_agents_selection_keeps_the_argmax_of_its_score_per_interval_and_traces_its_parts():
    """ActiveSelection.choose as amtd and active-ac call it: K = 2 over 5 steps, mean-normalised, β = 0.5.
    ⟨δ²⟩ = 2, ⟨P⟩ = 4: N(δ²) = [.5, 2, 0, 1.5, 1], β·N(P) = [.5, 0, 1, .125, .875], L = [1, 2, 1, 1.625, 1.875]:
    kept 1 of [0, 1], 3 of [2, 3] and 4 (alone), gaps to the next kept step (or the end) 2, 1, 1."""
    from algorithms.selection import ActiveSelection, SelectionConfig
    selection = ActiveSelection(SelectionConfig(intervals=(2,), beta=0.5, score_norm="mean"), seed=0)
    td, policy = torch.tensor([1.0, 4.0, 0.0, 3.0, 2.0]), torch.tensor([4.0, 0.0, 8.0, 1.0, 7.0])
    chosen = selection.choose(5, lambda: (td, policy))
    assert chosen.selected.tolist() == [1, 3, 4] and chosen.interval == 2
    torch.testing.assert_close(chosen.trace.score, torch.tensor([1.0, 2.0, 1.0, 1.625, 1.875]))
    torch.testing.assert_close(chosen.trace.policy_score, torch.tensor([0.5, 0.0, 1.0, 0.125, 0.875]))
    assert chosen.diagnostics["selection/kept"] == 3.0 and chosen.diagnostics["selection/mean_gap"] == 4 / 3
    # δ²'s argmax per interval is 1, 3, 4 (every kept step); the policy term's is 0, 2, 4 (one of three)
    assert chosen.diagnostics == pytest.approx({"selection/interval": 2.0, "selection/kept": 3.0,
                                                "selection/mean_gap": 4 / 3, "selection/td_term": 2.0,
                                                "selection/policy_term": 4.0, "selection/agree_td": 1.0,
                                                "selection/agree_policy": 1 / 3})
    for config, kept in ((SelectionConfig(intervals=(2,), score_terms="policy"), [0, 2, 4]),
                         (SelectionConfig(intervals=(2,), selection="first"), [0, 2, 4]),
                         (SelectionConfig(intervals=(2,), beta=0.0), [1, 3, 4])):
        assert ActiveSelection(config, seed=0).choose(5, lambda: (td, policy)).selected.tolist() == kept, config
