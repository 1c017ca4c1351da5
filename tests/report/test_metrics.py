"""The curve statistics and the aggregate's summary, on hand-made asymmetric data whose answers differ
between a mean and a median, the last three and the last two evaluations, step 0 and the first trained one."""

import numpy as np
import pandas as pd
import pytest

from suite.report.aggregate import (performance_profile, probability_of_improvement, run_scores,
                                    stratified_bootstrap_ci, summary)
from suite.report.metrics import Cell, area_under_curve, max_average_return, mean_and_std


def curves(table: dict[int, list[float]], step: int = 5000) -> pd.DataFrame:
    return pd.DataFrame([{"seed": seed, "step": i * step, "episode": i, "return_mean": r}
                         for seed, returns in table.items() for i, r in enumerate(returns)])


def test_max_average_return_is_the_best_point_of_the_mean_curve_not_of_the_median_and_never_step_0():
    """Seeds at each point: (0, 0, 900) → mean 300 (median 0), (100, 100, 100) → 100. The mean curve peaks at
    300 at step 5000; a median curve would pick 100 at 10000. Step 0 (1000 on every seed) never counts."""
    cell = max_average_return(curves({0: [1000, 0, 100], 1: [1000, 0, 100], 2: [1000, 900, 100]}))
    assert cell == Cell(300.0, pytest.approx(np.std([0, 0, 900], ddof=1)), 5000, 3, 10000)


def test_a_shorter_curve_limits_the_mean_to_the_points_every_seed_reached():
    cell = max_average_return(curves({0: [0, 500, 600, 900], 1: [0, 700, 800]}))
    assert (cell.value, cell.at_step, cell.seeds) == (700.0, 10000, 2) and cell.std == pytest.approx(141.4213562)


def test_mean_and_std_are_over_seeds_with_the_sample_spread():
    table = mean_and_std(curves({0: [0, 1], 1: [0, 5], 2: [0, 9]}), "step", "return_mean")
    assert table.loc[5000, "mean"] == 5.0 and table.loc[5000, "std"] == 4.0 and table["seeds"].iloc[0] == 3


def test_the_area_under_a_curve_is_its_trapezoidal_mean():
    assert area_under_curve([{"step": 0, "return_mean": 0.0}, {"step": 10, "return_mean": 10.0},
                             {"step": 30, "return_mean": 10.0}], "step") == pytest.approx((50 + 200) / 30)
    assert area_under_curve([{"step": 5, "return_mean": 7.0}], "step") == 7.0


def test_only_step_0_is_untrained_and_an_all_untrained_store_gives_an_empty_frame_with_its_columns():
    frame = pd.DataFrame({"env": "t", "algo": "x", "seed": 0, "step": [0, 1, 2], "return_mean": [100.0, 4.0, 6.0]})
    assert run_scores(frame)["score"].tolist() == [5.0]
    empty = run_scores(frame[frame.step == 0])
    assert empty.empty and list(empty.columns) == ["env", "algo", "seed", "score"]


def test_the_summary_has_the_iqm_the_median_and_the_mean_of_skewed_scores():
    """Normalised scores 0, 0, 0, 1, 5 of one method on one task: median 0, mean 1.2, IQM (one trimmed from
    each end: 0, 0, 1) 1/3."""
    frame = pd.DataFrame({"env": "t", "algo": "x", "normalised": [0.0, 0.0, 0.0, 1.0, 5.0]})
    row = summary(frame).iloc[0]
    assert (row.algo, row.runs, row.tasks) == ("x", 5, 1)
    assert row["median"] == 0.0 and row["mean"] == pytest.approx(1.2) and row["iqm"] == pytest.approx(1 / 3)


def test_a_score_equal_to_a_threshold_does_not_exceed_it():
    frame = pd.DataFrame({"env": "t", "algo": "x", "normalised": [0.5, 1.0]})
    assert performance_profile(frame, np.array([0.5, 1.0]))["x"].tolist() == [0.5, 0.0]


def test_the_probability_of_improvement_counts_only_tasks_both_methods_ran():
    """Task a has runs of x only; on b every x beats every y: P = 1 (a task with one method has no pairs).
    Without a shared task there is no probability at all."""
    frame = pd.DataFrame({"env": ["a", "a", "b", "b"], "algo": ["x", "x", "x", "y"], "normalised": [0.1, 0.2, 0.9, 0.1]})
    assert probability_of_improvement(frame, "x", "y") == 1.0
    assert probability_of_improvement(frame[frame.env == "a"], "x", "y") is None


def test_the_stratified_bootstrap_interval_is_a_95_percent_interval():
    """The interval of the mean of 400 standard-normal draws is about ± 1.96 standard errors (a 93% or 97%
    interval would be ± 1.81 or ± 2.17)."""
    values = np.random.default_rng(1).normal(size=400)
    frame = pd.DataFrame({"env": "t", "normalised": values})
    low, high = stratified_bootstrap_ci(frame, statistic=np.mean, reps=20000)
    half = 1.96 * values.std(ddof=1) / np.sqrt(len(values))
    assert low == pytest.approx(values.mean() - half, abs=0.02 * half + 0.003)
    assert high == pytest.approx(values.mean() + half, abs=0.02 * half + 0.003)


def test_the_area_of_a_curve_that_starts_late_is_divided_by_its_own_span():
    """Points at steps 10, 30, 40 with returns 0, 0, 30: trapezoids 0 + 150 over a span of 30 = 5 (the plain
    mean of the returns would be 10; dividing by 40 + 10 would give 3)."""
    assert area_under_curve([{"step": 10, "return_mean": 0.0}, {"step": 30, "return_mean": 0.0},
                             {"step": 40, "return_mean": 30.0}], "step") == pytest.approx(5.0)


def test_on_episodes_every_point_after_the_untrained_one_counts_even_the_first():
    """A discrete task evaluated every episode: the point at episode 1 is trained and is the best."""
    frame = pd.DataFrame({"seed": 0, "episode": [0, 1, 2], "step": [0, 20, 45], "return_mean": [500.0, 90.0, 10.0]})
    cell = max_average_return(frame, "episode")
    assert (cell.value, cell.at_step) == (90.0, 1)


def test_mean_and_std_read_the_column_they_are_given():
    frame = curves({0: [0, 1], 1: [0, 5]}).assign(smoothed=lambda f: f.return_mean * 10)
    assert mean_and_std(frame, "step", "smoothed").loc[5000, "mean"] == 30.0


def test_stored_curves_become_one_frame_with_a_seed_column_per_curve():
    from suite.report.metrics import curves_frame
    frame = curves_frame([[{"step": 0, "return_mean": 1.0}], [{"step": 0, "return_mean": 2.0}, {"step": 5, "return_mean": 3.0}]])
    assert frame[["seed", "step", "return_mean"]].values.tolist() == [[0, 0, 1.0], [1, 0, 2.0], [1, 5, 3.0]]
