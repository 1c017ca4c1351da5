"""Aggregate statistics across tasks for few seeds (after rliable, Agarwal et al. 2021), with scipy.

rliable itself is not used: version 1.2.0 installs, but its `arch` dependency fails to import with the
pandas 3 this project pins. scipy gives the trimmed mean (IQM) and the Mann-Whitney U statistic
(probability of improvement); the stratified bootstrap is a few lines here.

Per run, the score is its final performance: the mean of its last three evaluation returns (every task,
discrete ones included: the evaluation is the exploration-free policy, as in Table 1). Scores are
normalised per task from the same quantity: 0 is the untrained policy (the mean step-0 evaluation of
that task's runs), 1 the best run's score on that task among the compared methods; a normalised score
is at most 1, and below 0 where a run ends worse than the untrained policy. A task on which every run
scores within 10⁻⁶ of the untrained policy's score, or all runs tie, cannot tell methods apart: it is
left out of the aggregate and named. Over all runs of a method: the interquartile mean (IQM) with a
stratified-bootstrap 95% confidence interval (seeds resampled within each task; with one seed per task
the interval has zero width: there is nothing to resample), the probability of improvement of one method
over another, and performance profiles.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

BOOTSTRAP = 2000


def run_scores(evaluations: pd.DataFrame) -> pd.DataFrame:
    """One row per run: env, algo, seed, score (its last three evaluations) and untrained (its step-0 one)."""
    rows = []
    for (env, algo, seed), curve in evaluations.groupby(["env", "algo", "seed"]):
        curve = curve.sort_values("step")
        rows.append({"env": env, "algo": algo, "seed": seed, "score": curve["return_mean"].tail(3).mean(),
                     "untrained": curve["return_mean"].iloc[0]})
    return pd.DataFrame(rows)


INDISTINGUISHABLE = 1e-6


def normalise(scores: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Scores mapped per task to 0 (untrained) … 1 (the best run), and the tasks left out because no run
    differs from the untrained policy or all runs tie."""
    frame = scores.copy()
    low = frame.groupby("env")["untrained"].transform("mean")
    high = frame.groupby("env")["score"].transform("max")
    spread = frame.groupby("env")["score"].transform(lambda s: s.max() - s.min())
    flat = ((high - low).abs() <= INDISTINGUISHABLE) | (spread <= INDISTINGUISHABLE)
    left_out = sorted(set(frame.loc[flat, "env"]))
    frame = frame[~flat].copy()
    frame["normalised"] = (frame["score"] - low[~flat]) / (high[~flat] - low[~flat])
    return frame, left_out


def iqm(values: np.ndarray) -> float:
    """Mean of the middle 50% of the values (25% trimmed from each end)."""
    return float(stats.trim_mean(np.asarray(values, dtype=float), 0.25))


def stratified_bootstrap_ci(frame: pd.DataFrame, statistic=iqm, reps: int = BOOTSTRAP, seed: int = 0):
    """95% interval of `statistic` over runs, resampling runs with replacement inside each task."""
    rng = np.random.default_rng(seed)
    groups = [g["normalised"].to_numpy() for _, g in frame.groupby("env")]
    draws = [statistic(np.concatenate([g[rng.integers(len(g), size=len(g))] for g in groups])) for _ in range(reps)]
    return float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))


def probability_of_improvement(frame: pd.DataFrame, better: str, baseline: str) -> float | None:
    """P(X > Y), X a run of `better` and Y of `baseline` on the same task (ties count ½), averaged over tasks."""
    per_task = []
    for _, task in frame.groupby("env"):
        x = task[task.algo == better]["normalised"].to_numpy()
        y = task[task.algo == baseline]["normalised"].to_numpy()
        if len(x) and len(y):
            per_task.append(stats.mannwhitneyu(x, y).statistic / (len(x) * len(y)))
    return float(np.mean(per_task)) if per_task else None


def summary(frame: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for algo, runs in frame.groupby("algo"):
        low, high = stratified_bootstrap_ci(runs)
        rows.append({"algo": algo, "runs": len(runs), "tasks": runs["env"].nunique(),
                     "iqm": iqm(runs["normalised"]), "ci_low": low, "ci_high": high,
                     "median": float(runs["normalised"].median()), "mean": float(runs["normalised"].mean())})
    return pd.DataFrame(rows)


def performance_profile(frame: pd.DataFrame, thresholds: np.ndarray) -> dict[str, np.ndarray]:
    """Fraction of a method's runs whose normalised score exceeds each threshold."""
    return {algo: (runs["normalised"].to_numpy()[:, None] > thresholds[None, :]).mean(axis=0)
            for algo, runs in frame.groupby("algo")}
