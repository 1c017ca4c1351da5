"""The per-task comparisons and the claims' verdicts (suite/report/compare.py), with hand-computed answers."""

import numpy as np
import pandas as pd
import pytest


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


def test_holm_multiplies_the_ith_smallest_p_by_m_minus_i_and_keeps_the_order():
    """p = .01, .04, .03, NaN: .01·3 = .03; .03·2 = .06; .04·1 = .04, raised to .06 to stay ordered; NaN
    is no test and does not count in m."""
    from suite.report.compare import holm
    adjusted = holm(np.array([0.01, 0.04, 0.03, np.nan]))
    assert adjusted[:3].tolist() == pytest.approx([0.03, 0.06, 0.06]) and np.isnan(adjusted[3])
    assert holm(np.array([0.6, 0.9])).tolist() == [1.0, 1.0]


def test_the_verdict_is_taken_on_the_holm_adjusted_p_of_the_tables_family():
    """x = y + 3.5 over 5 seeds: p = 0.0159, better alone. Beside 2 unresolved tasks (m = 3) Holm gives
    0.048: still better; beside 3 (m = 4), 0.063: not resolved."""
    from suite.report.compare import adjusted, per_task
    y = [0.0, 1.0, 2.0, 3.0, 4.0]
    rows = lambda env, algo, scores: [{"env": env, "algo": algo, "seed": s, "score": v} for s, v in enumerate(scores)]
    far = rows("far", "x", [v + 3.5 for v in y]) + rows("far", "y", y)
    near = lambda env: rows(env, "x", [1, 9, 5, 3, 7]) + rows(env, "y", [2, 8, 6, 4, 5])
    three = adjusted(per_task(pd.DataFrame(far + near("n1") + near("n2")), "x", "y")).set_index("env")
    four = adjusted(per_task(pd.DataFrame(far + near("n1") + near("n2") + near("n3")), "x", "y")).set_index("env")
    assert three.loc["far", "holm_p"] == pytest.approx(3 * 0.015873, abs=1e-5) and three.loc["far", "verdict"] == "better"
    assert four.loc["far", "holm_p"] == pytest.approx(4 * 0.015873, abs=1e-5)
    assert four.loc["far", "verdict"] == "not resolved"


def test_a_family_whose_seeds_can_never_reach_the_level_after_holm_is_recognised():
    """5 against 5 seeds: the smallest p is 2/252 = 0.0079; 6 tests give 0.048 (resolvable), 7 give 0.056 (not)."""
    from suite.report.compare import family_can_resolve
    family = lambda m: pd.DataFrame({"seeds": [5] * m, "baseline_seeds": [5] * m, "mann_whitney_p": [0.5] * m})
    assert family_can_resolve(family(6)) and not family_can_resolve(family(7))
    # 3 tests of 3 against 7 seeds: 3 × 2/C(10, 3) = 0.05 exactly, which is not under the level
    edge = pd.DataFrame({"seeds": [3] * 3, "baseline_seeds": [7] * 3, "mann_whitney_p": [0.5] * 3})
    assert not family_can_resolve(edge)


def test_a_family_keeps_its_tests_order_and_adjusts_only_over_the_measured_ones():
    """Three tests, in order: far (x = y + 3.5, p = 0.0159), one whose baseline has no run, near (p ≥ 0.5). m is
    2, not 3: far's Holm p is 2 × 0.0159, still `better`; the unmeasured row keeps its place with 0 seeds."""
    from suite.report.compare import NOT_MEASURED, family
    y = [0.0, 1.0, 2.0, 3.0, 4.0]
    rows = lambda env, algo, scores: [{"env": env, "algo": algo, "seed": s, "score": v} for s, v in enumerate(scores)]
    scores = pd.DataFrame(rows("far", "x", [v + 3.5 for v in y]) + rows("far", "y", y) + rows("lone", "x", y)
                          + rows("near", "x", [1, 9, 5, 3, 7]) + rows("near", "y", [2, 8, 6, 4, 5]))
    table = family(scores, [("far", "x", "y"), ("lone", "x", "y"), ("near", "x", "y")])
    assert table["env"].tolist() == ["far", "lone", "near"]
    assert table["holm_p"].iloc[0] == pytest.approx(2 * 0.015873, abs=1e-5) and table["verdict"].iloc[0] == "better"
    assert (table["seeds"].iloc[1], table["verdict"].iloc[1]) == (0, NOT_MEASURED) and np.isnan(table["holm_p"].iloc[1])
    assert table["verdict"].iloc[2] == "not resolved"
    assert family(pd.DataFrame(columns=["env", "algo", "seed", "score"]), [("t", "x", "y")])["verdict"].tolist() == [NOT_MEASURED]


def test_the_cannot_resolve_sentence_states_the_family_size_and_its_floor():
    from suite.report.compare import cannot_resolve
    table = pd.DataFrame({"seeds": [5] * 7 + [0], "baseline_seeds": [5] * 7 + [0], "mann_whitney_p": [0.5] * 7 + [np.nan]})
    assert "with 7 effects and these seeds" in cannot_resolve(table, "effect") and "7 × 0.0079 = 0.056" in cannot_resolve(table, "effect")


def test_the_verdict_needs_the_whole_interval_on_one_side_of_zero_and_p_under_alpha():
    """Hand-set intervals and p: each boundary (an interval touching zero, p equal to α) is no verdict."""
    from suite.report.compare import ALPHA, verdict
    assert verdict(0.5, 3.0, 5, 5, 0.01) == "better" and verdict(-3.0, -0.5, 5, 5, 0.01) == "worse"
    assert verdict(0.0, 3.0, 5, 5, 0.01) == "not resolved" and verdict(-3.0, 0.0, 5, 5, 0.01) == "not resolved"
    assert verdict(-3.0, 0.5, 5, 5, 0.01) == "not resolved" and verdict(1.0, 3.0, 5, 5, ALPHA) == "not resolved"


def test_a_worse_method_is_called_worse_after_the_holm_adjustment():
    from suite.report.compare import adjusted, per_task
    rows = lambda env, algo, scores: [{"env": env, "algo": algo, "seed": s, "score": v} for s, v in enumerate(scores)]
    table = adjusted(per_task(pd.DataFrame(rows("t", "x", [0.0, 1, 2, 3, 4]) + rows("t", "y", [10.0, 11, 12, 13, 14])),
                              "x", "y"))
    assert table["verdict"].tolist() == ["worse"] and table["holm_p"].iloc[0] == table["mann_whitney_p"].iloc[0]


def test_the_sample_spread_of_two_values_and_none_of_one():
    from suite.report.compare import spread
    assert spread(np.array([1.0, 3.0])) == pytest.approx(np.sqrt(2)) and np.isnan(spread(np.array([5.0])))


def test_per_task_rows_skip_a_task_one_method_lacks_and_test_only_two_or_more_seeds_each():
    """Tasks in order a (x only), b (2 vs 1 seeds), c (1 vs 2), d (2 vs 2): a has no row, b and c no rank test
    (one seed has no rank), d has one; every column the report reads is there."""
    from suite.report.compare import per_task
    rows = lambda env, algo, scores: [{"env": env, "algo": algo, "seed": s, "score": v} for s, v in enumerate(scores)]
    scores = pd.DataFrame(rows("a", "x", [1.0, 2.0]) + rows("b", "x", [5.0, 6.0]) + rows("b", "y", [1.0])
                          + rows("c", "x", [5.0]) + rows("c", "y", [1.0, 2.0])
                          + rows("d", "x", [5.0, 6.0]) + rows("d", "y", [1.0, 2.0]))
    table = per_task(scores, "x", "y")
    assert table["env"].tolist() == ["b", "c", "d"]
    assert set(table.columns) == {"env", "method", "baseline", "seeds", "baseline_seeds", "mean", "std", "baseline_mean",
                                  "baseline_std", "difference", "ci_low", "ci_high", "p_improvement", "mann_whitney_p",
                                  "verdict"}
    p = table.set_index("env")["mann_whitney_p"]
    assert np.isnan(p["b"]) and np.isnan(p["c"]) and p["d"] == pytest.approx(1 / 3)
    d = table.set_index("env").loc["d"]
    assert (d.method, d.baseline, d["mean"], d.baseline_mean, d.baseline_std) == ("x", "y", 5.5, 1.5, pytest.approx(np.sqrt(0.5)))


def test_the_bootstrap_interval_is_the_same_every_time_it_is_computed():
    """Seeded: a report rebuilt from the same runs shows the same interval (unseeded, it would move)."""
    from suite.report.compare import difference_interval
    rng = np.random.default_rng(7)
    x, y = rng.normal(size=6), rng.normal(size=6)
    assert difference_interval(x, y) == difference_interval(x, y)


def test_the_rank_test_p_is_exact_with_ties_as_a_hand_enumeration_gives():
    """x = [1, 2], y = [2, 3]: midranks 1, 2.5 | 2.5, 4; the six splits give x rank sums 3.5, 3.5, 5, 5, 6.5,
    6.5 about a mean of 5, and four lie as far as the observed 3.5: p = 4/6. scipy's default (a normal
    approximation once scores tie) gives another number, and 3 against 3 with ties can never go under 0.10."""
    from scipy import stats
    from suite.report.compare import rank_test_p
    assert rank_test_p([1.0, 2.0], [2.0, 3.0]) == pytest.approx(4 / 6)
    assert stats.mannwhitneyu([1.0, 2.0], [2.0, 3.0]).pvalue != pytest.approx(4 / 6)
    tied = rank_test_p([-13.0, -13.0, -20.0], [-200.0, -200.0, -200.0])
    assert tied == pytest.approx(0.1) and stats.mannwhitneyu([-13.0, -13.0, -20.0], [-200.0] * 3).pvalue < 0.1
    assert rank_test_p([5.0, 5.0, 5.0], [5.0, 5.0, 5.0]) == 1.0


def test_the_rank_test_p_is_scipys_exact_p_without_ties():
    from scipy import stats
    from suite.report.compare import rank_test_p
    rng = np.random.default_rng(0)
    for n, m in ((3, 3), (5, 3), (7, 9)):
        x, y = rng.normal(size=n), rng.normal(0.5, 1, size=m)
        assert rank_test_p(x, y) == pytest.approx(stats.mannwhitneyu(x, y, method="exact").pvalue, abs=1e-12)


def test_the_rank_test_p_stays_exact_past_what_an_int64_can_count():
    """40 against 40 (C(80, 40) ≈ 1.1·10²³ splits): untied, scipy's exact p; two tie blocks (scores 0 and 1),
    the rank sum is linear in how many ones x holds, a hypergeometric count, so the exact p is the
    hypergeometric mass at least as far from its mean as the observed 30 ones of x (45 ones among 80)."""
    from scipy import stats
    from suite.report.compare import INTEGER_MAX_RUNS, rank_test_p
    rng = np.random.default_rng(3)
    x, y = rng.normal(0.6, 1, 40), rng.normal(0, 1, 40)
    assert 80 > INTEGER_MAX_RUNS
    assert rank_test_p(x, y) == pytest.approx(stats.mannwhitneyu(x, y, method="exact").pvalue, rel=1e-9)
    x, y = np.r_[np.ones(30), np.zeros(10)], np.r_[np.ones(15), np.zeros(25)]
    ones = stats.hypergeom(80, 45, 40)
    k = np.arange(41)
    exact = ones.pmf(k)[np.abs(k - ones.mean()) >= abs(30 - ones.mean()) - 1e-9].sum()
    assert rank_test_p(x, y) == pytest.approx(exact, rel=1e-9)
    assert rank_test_p(x, y) != pytest.approx(stats.mannwhitneyu(x, y, method="asymptotic").pvalue, rel=1e-3)


def test_many_rows_of_many_seeds_are_tested_exactly_without_ties_and_by_the_normal_approximation_with():
    """A power simulation at 41 against 41 seeds: untied rows take the exact p, tied rows scipy's asymptotic
    one (ties and continuity corrected), and past EXACT_MAX_RUNS every row does, as one comparison does."""
    from scipy import stats
    from suite.report.compare import EXACT_MAX_RUNS, rank_test_p_rows, rank_test_p
    rng = np.random.default_rng(4)
    x, y = rng.normal(0.5, 1, (6, 41)), rng.normal(0, 1, (6, 41))
    x[3:] = np.round(x[3:], 1)
    y[3:] = np.round(y[3:], 1)
    p = rank_test_p_rows(x, y)
    exact = [stats.mannwhitneyu(a, b, method="exact").pvalue for a, b in zip(x[:3], y[:3])]
    np.testing.assert_allclose(p[:3], exact, rtol=1e-9)
    np.testing.assert_allclose(p[3:], stats.mannwhitneyu(x[3:], y[3:], method="asymptotic", axis=1).pvalue)
    assert all(abs(p[i] - rank_test_p(x[i], y[i])) < 2e-3 for i in range(3, 6))
    many = EXACT_MAX_RUNS // 2 + 1
    a, b = rng.normal(0.3, 1, many), rng.normal(0, 1, many)
    assert rank_test_p(a, b) == pytest.approx(stats.mannwhitneyu(a, b, method="asymptotic").pvalue, rel=1e-12)
