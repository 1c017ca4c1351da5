"""Aggregate statistics with hand-computed answers."""

import numpy as np
import pandas as pd

import pytest

from suite.report.aggregate import iqm, normalise, performance_profile, probability_of_improvement, run_scores


def test_iqm_trims_a_quarter_from_each_end():
    assert iqm(np.array([100.0, 1, 2, 3, 4, 5, 6, -100])) == 3.5     # middle of 8: 2, 3, 4, 5


def test_iqm_trims_as_rliable_int_n_over_4_from_each_end_and_is_the_mean_under_4():
    """15 runs: 3 trimmed each end, 9 kept (rliable's trim_mean(·, 0.25)); 3 runs: nothing trimmed."""
    values = np.array([1000.0, -1000.0, 500.0, -500.0, 300.0, -300.0] + list(range(9)))
    assert iqm(values) == 4.0
    assert iqm(np.array([0.0, 1.0, 11.0])) == 4.0


ANCHORS = pd.DataFrame({"zero_return": [-200.0, 0.0], "reference_return": [-13.0, 500.0]},
                       index=pd.Index(["cliff", "pole"], name="env"))


def _evaluations(curves: dict) -> pd.DataFrame:
    """{(env, algo, seed): [return at step 0, at step 1, ...]} → evaluation rows."""
    return pd.DataFrame([{"env": env, "algo": algo, "seed": seed, "step": step * 1000, "return_mean": value}
                         for (env, algo, seed), curve in curves.items() for step, value in enumerate(curve)])


def test_normalisation_maps_the_fixed_zero_and_reference_points_to_0_and_1():
    """CliffWalking-like anchors −200 and −13: −13 is 1, −17 is 183/187, −250 (worse than the 0 point) is
    −50/187; CartPole-like 0 and 500: 600 (beyond the reference) is 1.2."""
    scores = pd.DataFrame({"env": ["cliff"] * 3 + ["pole"], "algo": ["dqn", "ac", "bad", "dqn"], "seed": 0,
                           "score": [-13.0, -17.0, -250.0, 600.0]})
    normalised, left_out = normalise(scores, ANCHORS)
    values = dict(zip(zip(normalised.env, normalised.algo), normalised.normalised))
    assert values["cliff", "dqn"] == 1.0 and values["cliff", "ac"] == pytest.approx(183 / 187)
    assert values["cliff", "bad"] == pytest.approx(-50 / 187) and values["pole", "dqn"] == pytest.approx(1.2)
    assert left_out == []


def test_adding_a_method_leaves_every_other_methods_normalised_scores_and_iqm_unchanged():
    """The claims report's normalisation took its 1 point from the best run of the experiment: adding an
    ablation moved amtd's and td3's IQM (0.513 → 0.486). With fixed points (the suite's own references)
    a new method, here one far better than the others, changes nothing of theirs."""
    from suite.report.aggregate import summary
    runs = {("Walker2d-v5", "amtd", s): [0, 900 + 100 * s, 1000 + 150 * s, 1100 + 90 * s, 1200 + 300 * s] for s in range(5)}
    runs |= {("Walker2d-v5", "td3", s): [0, 800 + 50 * s, 950 + 60 * s, 1000 + 70 * s, 900 + 400 * s] for s in range(5)}
    runs |= {("Hopper-v5", "td3", s): [0, 500 + 80 * s, 700, 900 - 20 * s, 800 + 30 * s] for s in range(5)}
    extra = {("Walker2d-v5", "amtd-random", s): [0, 3000, 4000, 5000 + s, 6000 + s] for s in range(3)}
    before = summary(normalise(run_scores(_evaluations(runs)))[0]).set_index("algo")
    after = summary(normalise(run_scores(_evaluations(runs | extra)))[0]).set_index("algo")
    assert after.loc["amtd-random", "iqm"] > 1
    for algo in ("amtd", "td3"):
        assert after.loc[algo, ["iqm", "ci_low", "ci_high"]].tolist() == before.loc[algo, ["iqm", "ci_low", "ci_high"]].tolist()


def test_the_final_score_is_the_last_three_evaluations_after_step_0():
    """Acrobot at the smoke budget: two evaluations, −500 untrained and −138 trained. The final score is
    −138 (not mean(−500, −138) = −319, which mixed the untrained policy in); with five evaluations it is the
    mean of the last three (not the last two, not all four trained ones), in step order whatever the row order."""
    curves = _evaluations({("acrobot", "dqn", 0): [-500, -138],
                           ("pole", "ac", 0): [10, 100, 200, 300, 500]})
    scores = run_scores(curves.sample(frac=1, random_state=3)).set_index("env")["score"]
    assert scores["acrobot"] == -138.0
    assert scores["pole"] == pytest.approx((200 + 300 + 500) / 3)


def test_a_run_with_only_the_untrained_evaluation_has_no_final_score():
    scores = run_scores(_evaluations({("pole", "ac", 0): [10.0], ("pole", "ac", 1): [10.0, 30.0]}))
    assert scores["seed"].tolist() == [1] and scores["score"].tolist() == [30.0]


def test_a_task_without_fixed_points_is_left_out_and_named():
    scores = pd.DataFrame({"env": ["pole", "MyTask-v0"], "algo": ["x", "x"], "seed": 0, "score": [250.0, 3.0]})
    normalised, left_out = normalise(scores, ANCHORS)
    assert left_out == ["MyTask-v0"] and normalised["normalised"].tolist() == [0.5]


def test_the_shipped_references_cover_every_registered_environment():
    """Each registered task has both points, the 1 point above the 0 point, and a source for each."""
    from suite.envs.registry import environments
    from suite.report.aggregate import references
    table = references()
    assert set(environments()) <= set(table.index)
    assert (table["reference_return"] > table["zero_return"]).all()
    assert table[["zero_source", "reference_source", "measured_commit"]].notna().all().all()


def test_probability_of_improvement_counts_pairs_and_ties():
    frame = pd.DataFrame({"env": ["a"] * 4, "algo": ["x", "x", "y", "y"], "normalised": [0.5, 1.0, 0.5, 0.2]})
    # pairs (x, y): (.5,.5) tie ½, (.5,.2) 1, (1,.5) 1, (1,.2) 1 → 3.5 / 4
    assert probability_of_improvement(frame, "x", "y") == 0.875


def test_performance_profile_is_the_fraction_of_runs_above_each_threshold():
    frame = pd.DataFrame({"env": ["a"] * 4, "algo": ["x"] * 4, "normalised": [0.1, 0.4, 0.6, 0.9]})
    profile = performance_profile(frame, np.array([0.0, 0.5, 1.0]))
    assert profile["x"].tolist() == [1.0, 0.5, 0.0]
