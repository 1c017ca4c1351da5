"""Aggregate statistics with hand-computed answers."""

import numpy as np
import pandas as pd

import pytest

from suite.report.aggregate import iqm, normalise, performance_profile, probability_of_improvement, run_scores


def test_iqm_trims_a_quarter_from_each_end():
    assert iqm(np.array([100.0, 1, 2, 3, 4, 5, 6, -100])) == 3.5     # middle of 8: 2, 3, 4, 5


def test_normalisation_maps_untrained_to_0_and_best_run_to_1():
    scores = pd.DataFrame({"env": ["a", "a"], "algo": ["x", "y"], "seed": [0, 0], "score": [50.0, 100.0],
                           "untrained": [0.0, 0.0]})
    normalised, left_out = normalise(scores)
    assert normalised["normalised"].tolist() == [0.5, 1.0] and left_out == []


def test_normalised_scores_come_from_one_quantity_worst_below_zero_best_at_one():
    """CliffWalking-like: untrained greedy −200 on every run; the best run −13, a worse one −17, one that
    ends worse than untrained (−250, a longer time limit) lies below 0."""
    evaluations = pd.DataFrame(
        [{"env": "cliff", "algo": algo, "seed": 0, "step": step, "return_mean": value}
         for algo, curve in {"dqn": [-200, -13, -13, -13], "ac": [-200, -17, -17, -17],
                             "bad": [-200, -250, -250, -250]}.items() for step, value in enumerate(curve)])
    normalised, left_out = normalise(run_scores(evaluations))
    values = dict(zip(normalised["algo"], normalised["normalised"]))
    assert values["dqn"] == 1.0 and values["ac"] == pytest.approx(183 / 187) and values["bad"] == pytest.approx(-50 / 187)
    assert left_out == []


def test_a_task_where_every_run_ties_is_left_out_and_named():
    evaluations = pd.DataFrame(
        [{"env": env, "algo": algo, "seed": 0, "step": step, "return_mean": value}
         for env, curves in {"acrobot": {"x": [-500, -500, -500], "y": [-500, -500, -500]},
                             "cartpole": {"x": [10, 200, 500], "y": [10, 100, 100]}}.items()
         for algo, curve in curves.items() for step, value in enumerate(curve)])
    normalised, left_out = normalise(run_scores(evaluations))
    assert left_out == ["acrobot"] and set(normalised["env"]) == {"cartpole"}
    assert normalised["normalised"].max() == 1.0


def test_probability_of_improvement_counts_pairs_and_ties():
    frame = pd.DataFrame({"env": ["a"] * 4, "algo": ["x", "x", "y", "y"], "normalised": [0.5, 1.0, 0.5, 0.2]})
    # pairs (x, y): (.5,.5) tie ½, (.5,.2) 1, (1,.5) 1, (1,.2) 1 → 3.5 / 4
    assert probability_of_improvement(frame, "x", "y") == 0.875


def test_performance_profile_is_the_fraction_of_runs_above_each_threshold():
    frame = pd.DataFrame({"env": ["a"] * 4, "algo": ["x"] * 4, "normalised": [0.1, 0.4, 0.6, 0.9]})
    profile = performance_profile(frame, np.array([0.0, 0.5, 1.0]))
    assert profile["x"].tolist() == [1.0, 0.5, 0.0]


def test_a_per_task_comparison_resolves_only_a_difference_larger_than_the_seeds_spread():
    from suite.report.compare import per_task
    scores = pd.DataFrame(
        [{"env": "far", "algo": "x", "seed": s, "score": 100.0 + s} for s in range(5)]
        + [{"env": "far", "algo": "y", "seed": s, "score": 10.0 + s} for s in range(5)]
        + [{"env": "near", "algo": "x", "seed": s, "score": v} for s, v in enumerate([1, 9, 5, 3, 7])]
        + [{"env": "near", "algo": "y", "seed": s, "score": v} for s, v in enumerate([2, 8, 6, 4, 5])])
    table = per_task(scores, "x", "y").set_index("env")
    assert table.loc["far", "difference"] == 90.0 and table.loc["far", "verdict"] == "better"
    assert table.loc["far", "p_improvement"] == 1.0 and table.loc["far", "mann_whitney_p"] < 0.05
    # near: means 5 and 5; pairs with x > y: 0 + 5 + 2 (and a tie, ½) + 1 + 4 = 12.5 of 25
    assert table.loc["near", "difference"] == 0.0 and table.loc["near", "verdict"] == "not resolved"
    assert table.loc["near", "p_improvement"] == 0.5


def test_under_three_seeds_of_either_method_resolve_nothing_however_far_apart():
    """One seed's interval has zero width, two against two give p >= 1/3: 'better' from them would be a claim
    about a draw or two (the claims report called 2-vs-2 seeds on Walker2d 'supported'). Three against three,
    however far apart, give p = 0.10 at best: the interval excludes zero, the rank test does not agree, so no
    verdict; four against four, every x above every y, give p = 0.029: better."""
    from suite.report.compare import TOO_FEW_SEEDS, per_task
    rows = lambda env, algo, scores: [{"env": env, "algo": algo, "seed": s, "score": v} for s, v in enumerate(scores)]
    scores = pd.DataFrame(rows("one", "x", [100.0]) + rows("one", "y", [10.0])
                          + rows("two", "x", [100.0, 101.0]) + rows("two", "y", [10.0, 11.0])
                          + rows("three", "x", [100.0, 101.0, 102.0]) + rows("three", "y", [10.0, 11.0, 12.0])
                          + rows("four", "x", [100.0, 101.0, 102.0, 103.0]) + rows("four", "y", [10.0, 11.0, 12.0, 13.0]))
    table = per_task(scores, "x", "y").set_index("env")
    assert (table.loc["one", "ci_low"], table.loc["one", "ci_high"]) == (90.0, 90.0)
    assert table.loc["one", "verdict"] == TOO_FEW_SEEDS and table.loc["two", "verdict"] == TOO_FEW_SEEDS
    assert table.loc["three", "ci_low"] > 0 and table.loc["three", "mann_whitney_p"] == pytest.approx(0.1)
    assert table.loc["three", "verdict"] == "not resolved"
    assert table.loc["four", "mann_whitney_p"] == pytest.approx(2 / 70) and table.loc["four", "verdict"] == "better"


def test_an_interval_that_excludes_zero_needs_the_rank_test_to_agree():
    """y = 0, 1, 2, 3, 4 and x = y + 2.5 (5 seeds each): the bootstrap interval of the difference, [+0.7, +4.3],
    excludes zero, but P(x > y) = 0.88 gives a Mann-Whitney p of 0.056: no verdict. x = y + 3.5: p = 0.016, better."""
    from suite.report.compare import per_task
    y = [0.0, 1.0, 2.0, 3.0, 4.0]
    rows = lambda env, algo, scores: [{"env": env, "algo": algo, "seed": s, "score": v} for s, v in enumerate(scores)]
    scores = pd.DataFrame(rows("near", "x", [v + 2.5 for v in y]) + rows("near", "y", y)
                          + rows("far", "x", [v + 3.5 for v in y]) + rows("far", "y", y))
    table = per_task(scores, "x", "y").set_index("env")
    near, far = table.loc["near"], table.loc["far"]
    assert (near.ci_low, near.ci_high) == (pytest.approx(0.7), pytest.approx(4.3)) and near.p_improvement == 0.88
    assert near.mann_whitney_p == pytest.approx(0.0556, abs=1e-4) and near.verdict == "not resolved"
    assert far.mann_whitney_p == pytest.approx(0.0159, abs=1e-4) and far.verdict == "better"


def test_the_smallest_p_is_that_of_every_seed_above_every_other():
    """2 / C(n + m, n): 0.10 for 3 against 3, 2/70 for 4 against 4, 2/56 for 5 against 3, as scipy's exact test gives."""
    from scipy import stats
    from suite.report.compare import smallest_p
    for n, m, hand in ((3, 3, 0.1), (4, 4, 2 / 70), (5, 3, 2 / 56)):
        exact = stats.mannwhitneyu(np.arange(n) + 100.0, np.arange(m), alternative="two-sided").pvalue
        assert smallest_p(n, m) == pytest.approx(hand) == pytest.approx(exact)
