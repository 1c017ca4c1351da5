"""Aggregate statistics across tasks for few seeds (after rliable, Agarwal et al. 2021), with scipy.

rliable itself is not used: version 1.2.0 installs, but its `arch` dependency fails to import with the
pandas 3 this project pins. scipy gives the trimmed mean (IQM, as rliable computes it) and the Mann-Whitney
U statistic (probability of improvement); the stratified bootstrap is a few lines here.

Per run, the score is its final score: the mean of its last three evaluations after the untrained one
(step 0 never counts; a run with fewer trained evaluations averages those it has). Scores are normalised
per task between two fixed points that do not depend on which methods an experiment holds
(`suite/data/score_references.csv`, written by `scripts/measure_score_references.py`): 0 is a
uniform-random policy's mean return (CliffWalking: −200, a walk that never reaches the goal nor falls),
1 the published TD3 Max Average Return at the paper's budget on the continuous tasks (the paper's Table
1), else gymnasium's `reward_threshold` (CartPole, Acrobot, MountainCar), else the task's best possible
return (CliffWalking −13). A normalised score lies above 1 where a run beats the reference and below 0
where it ends worse than the random policy. A task without references is left out of the aggregate and
named. Over all runs of a method: the interquartile mean (IQM: the mean of the runs left after trimming
int(n/4) from each end, as rliable's `scipy.stats.trim_mean(·, 0.25)`; with under 4 runs nothing is
trimmed and it is the mean), with a stratified-bootstrap 95% confidence interval (seeds resampled within
each task; with one seed per task the interval has zero width: there is nothing to resample), the
probability of improvement of one method over another, and performance profiles.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd
from scipy import stats

BOOTSTRAP = 2000
FINAL_EVALUATIONS = 3
"""A run's final score averages this many of its last evaluations, the untrained one (step 0) excluded."""


def final_score(returns: pd.Series, steps: pd.Series) -> float:
    """The mean of the last FINAL_EVALUATIONS evaluation returns after step 0 (NaN if none is trained)."""
    order = np.argsort(steps.to_numpy(), kind="stable")
    trained = returns.to_numpy(dtype=float)[order][steps.to_numpy()[order] > 0]
    return float(trained[-FINAL_EVALUATIONS:].mean()) if len(trained) else float("nan")


def run_scores(evaluations: pd.DataFrame) -> pd.DataFrame:
    """One row per run with a trained evaluation: env, algo, seed, score (its final score)."""
    rows = []
    for (env, algo, seed), curve in evaluations.groupby(["env", "algo", "seed"]):
        score = final_score(curve["return_mean"], curve["step"])
        if not np.isnan(score):
            rows.append({"env": env, "algo": algo, "seed": seed, "score": score})
    return pd.DataFrame(rows, columns=["env", "algo", "seed", "score"])


def references() -> pd.DataFrame:
    """The fixed 0 and 1 points per task, with where each comes from (suite/data/score_references.csv)."""
    with resources.files("suite.data").joinpath("score_references.csv").open() as handle:
        return pd.read_csv(handle).set_index("env")


def normalise(scores: pd.DataFrame, anchors: pd.DataFrame | None = None) -> tuple[pd.DataFrame, list[str]]:
    """Scores mapped per task to 0 (`zero_return`) … 1 (`reference_return`) of `anchors` (default:
    `references()`), and the tasks left out because they have none."""
    anchors = references() if anchors is None else anchors
    known = scores["env"].isin(anchors.index)
    left_out = sorted(set(scores.loc[~known, "env"]))
    frame = scores[known].copy()
    if frame.empty:                 # no task with references: nothing to normalise (and nothing to subtract)
        return frame.assign(normalised=pd.Series(dtype=float)), left_out
    low = frame["env"].map(anchors["zero_return"]).astype(float)
    high = frame["env"].map(anchors["reference_return"]).astype(float)
    frame["normalised"] = (frame["score"].astype(float) - low) / (high - low)
    return frame, left_out


def iqm(values: np.ndarray) -> float:
    """Mean of the middle 50% of the values (int(n/4) trimmed from each end; the mean where n < 4)."""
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
