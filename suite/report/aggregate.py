"""Aggregate statistics across tasks for few seeds (after rliable, Agarwal et al. 2021), with scipy.

rliable itself is not used: version 1.2.0 installs, but its `arch` dependency fails to import with the
pandas 3 this project pins. scipy gives the trimmed mean (IQM) and the Mann-Whitney U statistic
(probability of improvement); the stratified bootstrap is a few lines here.

Per run, the score is its final performance: the mean of its last three evaluations (continuous) or
its last 10 training episodes (discrete). Scores are normalised per task: 0 is the untrained policy
(the mean step-0 evaluation of that task's runs), 1 the best run on that task among the compared
methods. Over all runs of a method: the interquartile mean (IQM) with a stratified-bootstrap 95%
confidence interval (seeds resampled within each task), the probability of improvement of one method
over another, and performance profiles.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

BOOTSTRAP = 2000


def run_scores(evaluations: pd.DataFrame, episodes: pd.DataFrame, discrete: bool) -> pd.DataFrame:
    """One row per run: env, algo, seed, score, untrained (its step-0 evaluation)."""
    rows = []
    for (env, algo, seed), curve in evaluations.groupby(["env", "algo", "seed"]):
        curve = curve.sort_values("step")
        if discrete:
            train = episodes[(episodes.env == env) & (episodes.algo == algo) & (episodes.seed == seed)]
            score = train.sort_values("episode")["return"].tail(10).mean()
        else:
            score = curve["return_mean"].tail(3).mean()
        rows.append({"env": env, "algo": algo, "seed": seed, "score": score,
                     "untrained": curve["return_mean"].iloc[0]})
    return pd.DataFrame(rows)


def normalise(scores: pd.DataFrame) -> pd.DataFrame:
    frame = scores.copy()
    low = frame.groupby("env")["untrained"].transform("mean")
    high = frame.groupby("env")["score"].transform("max")
    span = (high - low).where((high - low).abs() > 1e-12, 1.0)
    frame["normalised"] = (frame["score"] - low) / span
    return frame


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
