"""Aggregate statistics with hand-computed answers."""

import numpy as np
import pandas as pd

from suite.report.aggregate import iqm, normalise, performance_profile, probability_of_improvement


def test_iqm_trims_a_quarter_from_each_end():
    assert iqm(np.array([100.0, 1, 2, 3, 4, 5, 6, -100])) == 3.5     # middle of 8: 2, 3, 4, 5


def test_normalisation_maps_untrained_to_0_and_best_run_to_1():
    scores = pd.DataFrame({"env": ["a", "a"], "algo": ["x", "y"], "seed": [0, 0], "score": [50.0, 100.0],
                           "untrained": [0.0, 0.0]})
    assert normalise(scores)["normalised"].tolist() == [0.5, 1.0]


def test_probability_of_improvement_counts_pairs_and_ties():
    frame = pd.DataFrame({"env": ["a"] * 4, "algo": ["x", "x", "y", "y"], "normalised": [0.5, 1.0, 0.5, 0.2]})
    # pairs (x, y): (.5,.5) tie ½, (.5,.2) 1, (1,.5) 1, (1,.2) 1 → 3.5 / 4
    assert probability_of_improvement(frame, "x", "y") == 0.875


def test_performance_profile_is_the_fraction_of_runs_above_each_threshold():
    frame = pd.DataFrame({"env": ["a"] * 4, "algo": ["x"] * 4, "normalised": [0.1, 0.4, 0.6, 0.9]})
    profile = performance_profile(frame, np.array([0.0, 0.5, 1.0]))
    assert profile["x"].tolist() == [1.0, 0.5, 0.0]
