"""The numbers computed from evaluation curves (Max Average Return, the mean and spread over seeds, the area
under a curve), for the report's tables and figures and the tuner's objective.

Curves of several seeds are compared only at the points (steps, or episodes on discrete tasks) that every
seed reached, so a seed whose curve is shorter shortens the average instead of biasing it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

SPREAD_DDOF = 1
"""Every spread the report shows is the sample standard deviation over seeds (the seeds are a sample of the
method's outcomes); with one seed it is undefined and shown as none."""


@dataclass(frozen=True)
class Cell:
    """One Table 1 entry: the Max Average Return, the std across seeds at its point, where, and over what."""

    value: float
    std: float
    at_step: int
    seeds: int
    budget: int


def of_method(frame: pd.DataFrame, env: str, method: str) -> pd.DataFrame:
    """The rows of one method on one task: the one filter every table, figure and statistic uses."""
    return frame[(frame.env == env) & (frame.algo == method)]


def seed_table(curves: pd.DataFrame, x: str, y: str = "return_mean") -> pd.DataFrame:
    """`y` with one column per seed and one row per `x` that every seed reached, in order of `x`."""
    return curves.pivot_table(index=x, columns="seed", values=y).sort_index().dropna()


def mean_and_std(curves: pd.DataFrame, x: str, y: str) -> pd.DataFrame:
    """Mean and sample std over seeds at every x that all seeds reached, the seeds' lowest and highest value
    there, and the number of seeds."""
    table = seed_table(curves, x, y)
    return pd.DataFrame({"mean": table.mean(axis=1), "std": table.std(axis=1, ddof=SPREAD_DDOF),
                         "low": table.min(axis=1), "high": table.max(axis=1), "seeds": table.shape[1]})


def max_average_return(curves: pd.DataFrame, x: str = "step") -> Cell | None:
    """Max Average Return (method.md §3, the TD3 paper's protocol): average the seeds' evaluation curves
    point by point, take the maximum over evaluation points (the untrained point, x = 0, excluded), and
    the standard deviation across seeds at that point.

    `curves`: the runs' evaluations per row (seed, step, episode, return_mean) of one env × method, aligned
    on `x`: environment steps (continuous tasks), or episodes (discrete ones, budgeted and evaluated in
    episodes, whose step counts differ from seed to seed). None where no trained point is shared."""
    if curves.empty:
        return None
    table = seed_table(curves, x)
    table = table[table.index > 0]
    if table.empty:
        return None
    mean = table.mean(axis=1)
    best = mean.idxmax()
    return Cell(float(mean.loc[best]), float(table.loc[best].std(ddof=SPREAD_DDOF)), int(best), table.shape[1],
                int(curves[x].max()))


def area_under_curve(curve: list[dict], x: str) -> float:
    """Trapezoidal area under one evaluation curve over its span: the average return over training, in
    return units (a single point is its own value)."""
    xs = np.array([point[x] for point in curve], dtype=float)
    ys = np.array([point["return_mean"] for point in curve], dtype=float)
    if len(xs) < 2 or xs[-1] == xs[0]:
        return float(ys.mean())
    return float(np.trapezoid(ys, xs) / (xs[-1] - xs[0]))


def curves_frame(curves: list[list[dict]]) -> pd.DataFrame:
    """Evaluation curves as stored rows (one list per seed) → one frame with a `seed` column."""
    return pd.DataFrame([{**point, "seed": seed} for seed, curve in enumerate(curves) for point in curve])
