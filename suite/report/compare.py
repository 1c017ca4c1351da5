"""Per-task comparison of two methods from few seeds: is the difference larger than the seeds' spread?

For each task, over the runs' final scores (the mean of their last three evaluations, as the aggregate):
each method's mean and standard deviation, the difference of the means with a 95% bootstrap interval
(seeds resampled within each method), the probability of improvement P(X > Y) (ties ½) and the two-sided
Mann-Whitney U p-value (exact, ties included: `rank_test_p`), and that p adjusted by Holm's step-down method over the table's family of tests
(every row of one table). The verdict (better / worse) needs both: the interval excludes zero and the
rank test agrees (Holm-adjusted p < 0.05). With 3-5 seeds the percentile bootstrap alone is too narrow (it resamples a handful
of values), and the rank test alone ignores how far apart they are; under 3 seeds of either method there is
no verdict. With 3 against 3 the smallest p is 0.10 (ties can only raise it), so 4 seeds of each (or 3 against
5) are the fewest that can resolve a difference, before the adjustment: a family of m tests multiplies the
smallest p by m (5 against 5 seeds: 0.0079, so 7 or more tests of 5 against 5 can resolve nothing).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pandas as pd
from scipy import stats

from suite.report.metrics import SPREAD_DDOF

BOOTSTRAP = 5000
EXACT_MAX_RUNS = 200
"""Up to this many scores in all, `rank_test_p` counts every split (in integers up to INTEGER_MAX_RUNS, where
C(60, 30) ≈ 1.2·10¹⁷ still fits an int64; in float64 above, exact to rounding: the counts' table is then at
most 101 × 40,201 values). Above it, the normal approximation with the tie and continuity corrections."""
INTEGER_MAX_RUNS = 60
ROWS_EXACT_MAX_RUNS = INTEGER_MAX_RUNS
"""Above this many scores a row of `rank_test_p_rows` with ties takes the normal approximation: a power
simulation tests thousands of rows, each tie pattern would need its own table, and at these sizes the
approximation's error (about 10⁻³ near p = 0.05 at 31 against 31) is far below the simulation's own."""


@cache
def _rank_sum_null(blocks: tuple[int, ...], n: int) -> tuple[np.ndarray, float]:
    """How many of the C(N, n) ways to give n of N pooled scores to the first method give each doubled rank
    sum, where the pooled scores form tie blocks of these sizes in rank order (midranks, doubled so that
    they are integers): a subset-sum count over the blocks, choosing k of a block's equal ranks C(size, k)
    ways. Returns the count per doubled sum and C(N, n) (integers up to INTEGER_MAX_RUNS scores, floats above)."""
    total = sum(blocks)
    dtype = np.int64 if total <= INTEGER_MAX_RUNS else np.float64
    counts = np.zeros((n + 1, total * (total + 1) + 1), dtype=dtype)
    counts[0, 0] = 1
    first = 1
    for size in blocks:
        doubled = 2 * first + size - 1                      # 2 × the block's midrank
        grown = np.zeros_like(counts)
        for k in range(min(size, n) + 1):
            shift = k * doubled
            grown[k:, shift:] += dtype(math.comb(size, k)) * counts[:n + 1 - k, :counts.shape[1] - shift]
        counts = grown
        first += size
    return counts[n], math.comb(total, n) if dtype is np.int64 else float(math.comb(total, n))


def _normal_p(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The two-sided Mann-Whitney p of every row of x against y by the normal approximation, ties and
    continuity corrected (scipy's asymptotic method)."""
    return stats.mannwhitneyu(x, y, alternative="two-sided", method="asymptotic", axis=-1).pvalue


def rank_test_p(x: np.ndarray, y: np.ndarray) -> float:
    """The two-sided Mann-Whitney p, exact with ties: the share of all C(n + m, n) splits of the pooled scores
    (midranks) whose rank sum lies at least as far from its mean as the observed one. scipy's default falls
    back to a normal approximation as soon as two scores tie (0.047 for 3 against 3 where the exact p is
    0.100); this never does, up to EXACT_MAX_RUNS scores (then it does, with the tie correction)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    pooled = np.concatenate([x, y])
    if len(pooled) > EXACT_MAX_RUNS:
        return float(_normal_p(x, y))
    _, blocks = np.unique(pooled, return_counts=True)
    doubled_sum = int(round(2 * stats.rankdata(pooled)[:len(x)].sum()))
    counts, splits = _rank_sum_null(tuple(int(b) for b in blocks), len(x))
    centre2 = len(x) * (len(pooled) + 1)                    # 2 × the rank sum's mean
    far = np.abs(np.arange(len(counts)) - centre2) >= abs(doubled_sum - centre2)
    return min(1.0, counts[far].sum().item() / splits)


@cache
def _untied_tail(n: int, total: int) -> np.ndarray:
    """Without ties: the two-sided p of every distance d of the doubled rank sum from its mean (index d)."""
    counts, splits = _rank_sum_null((1,) * total, n)
    distance = np.abs(np.arange(len(counts)) - n * (total + 1))
    at_distance = np.bincount(distance, weights=counts.astype(float), minlength=len(counts))
    return np.cumsum(at_distance[::-1])[::-1] / splits


def rank_test_p_rows(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """`rank_test_p` of every row of x (rows × n) against the same row of y (rows × m): at once where a row
    has no ties (one exact null distribution serves them all), one by one where it has (by the normal
    approximation above ROWS_EXACT_MAX_RUNS scores)."""
    pooled = np.concatenate([x, y], axis=1)
    n, total = x.shape[1], pooled.shape[1]
    if total > EXACT_MAX_RUNS:
        return _normal_p(x, y)
    order = np.argsort(pooled, axis=1, kind="stable")
    tied = (np.diff(np.take_along_axis(pooled, order, axis=1), axis=1) == 0).any(axis=1)
    ranks = np.empty_like(order)
    np.put_along_axis(ranks, order, np.arange(1, total + 1)[None, :].repeat(len(pooled), 0), axis=1)
    centre2 = n * (total + 1)
    p = np.minimum(1.0, _untied_tail(n, total)[np.abs(2 * ranks[:, :n].sum(axis=1) - centre2)])
    rows = np.flatnonzero(tied)
    if total > ROWS_EXACT_MAX_RUNS:
        p[rows] = _normal_p(x[rows], y[rows])
    else:
        for row in rows:
            p[row] = rank_test_p(x[row], y[row])
    return p


def difference_interval(x: np.ndarray, y: np.ndarray, reps: int = BOOTSTRAP, seed: int = 0) -> tuple[float, float]:
    """95% percentile-bootstrap interval of mean(x) − mean(y), resampling each method's seeds."""
    rng = np.random.default_rng(seed)
    draws = (x[rng.integers(len(x), size=(reps, len(x)))].mean(axis=1)
             - y[rng.integers(len(y), size=(reps, len(y)))].mean(axis=1))
    return float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))


MIN_SEEDS = 3
"""Seeds each method needs before a verdict: one seed's interval has zero width, and with two against two the
bootstrap has three distinct means per method and the Mann-Whitney p is at least 1/3."""
TOO_FEW_SEEDS = f"not resolved (under {MIN_SEEDS} seeds of a method)"
ALPHA = 0.05
"""The rank test's level: a difference the interval resolves counts only where p < ALPHA too."""


def smallest_p(seeds: int, baseline_seeds: int) -> float:
    """The least two-sided Mann-Whitney p that so many seeds can give without ties (every x above every y):
    2 / C(n + m, n), e.g. 0.10 for 3 against 3, so fewer seeds can never resolve a difference at ALPHA."""
    return 2 / math.comb(seeds + baseline_seeds, seeds)


def verdict(low: float, high: float, seeds: int, baseline_seeds: int, p_value: float, alpha: float = ALPHA) -> str:
    """better / worse where the interval excludes zero and the Mann-Whitney p is under `alpha`, from at least
    MIN_SEEDS seeds of each method."""
    if min(seeds, baseline_seeds) < MIN_SEEDS:
        return TOO_FEW_SEEDS
    if not p_value < alpha:
        return "not resolved"
    if low > 0:
        return "better"
    if high < 0:
        return "worse"
    return "not resolved"


def holm(p_values: np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values (NaN stays NaN and is not counted): the i-th
    smallest of m is multiplied by m − i + 1, made non-decreasing in that order, and capped at 1."""
    p = np.asarray(p_values, dtype=float)
    adjusted = np.full_like(p, np.nan)
    tested = np.flatnonzero(~np.isnan(p))
    order = tested[np.argsort(p[tested], kind="stable")]
    m = len(order)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[index]))
        adjusted[index] = running
    return adjusted


def adjusted(table: pd.DataFrame, alpha: float = ALPHA, multiplicity: str = "holm") -> pd.DataFrame:
    """`table` (rows of `per_task`) as one family: its Holm-adjusted p (the p itself with multiplicity "none")
    and the verdicts taken on it at `alpha`."""
    if table.empty:
        return table
    table = table.copy()
    p = table["mann_whitney_p"].to_numpy(dtype=float)
    table["holm_p"] = holm(p) if multiplicity == "holm" else p
    table["verdict"] = [verdict(r.ci_low, r.ci_high, r.seeds, r.baseline_seeds, r.holm_p, alpha)
                        for r in table.itertuples()]
    return table


def _floor(table: pd.DataFrame) -> tuple[int, float]:
    """The family's tests m and the smallest p any of them could give, were every seed of one method above
    every seed of the other (1 with no test)."""
    tested = table[table["mann_whitney_p"].notna()]
    return len(tested), min((smallest_p(r.seeds, r.baseline_seeds) for r in tested.itertuples()), default=1.0)


def family_can_resolve(table: pd.DataFrame) -> bool:
    """Whether any row of the family could reach ALPHA after Holm's adjustment: m × the smallest p that its
    seeds allow."""
    tests, best = _floor(table)
    return tests * best < ALPHA


def cannot_resolve(table: pd.DataFrame, unit: str) -> str:
    """The sentence a report prints above a family that `family_can_resolve` says can resolve nothing."""
    tests, best = _floor(table)
    return (f"**This family cannot resolve anything:** with {tests} {unit}{'' if tests == 1 else 's'} and these "
            f"seeds, the smallest Holm-adjusted p any of them could reach (every seed of one method above every seed "
            f"of the other) is {tests} × {best:.4f} = {tests * best:.3f}, not under {ALPHA:g}; every verdict below "
            "is *not resolved* whatever the runs did. Read the sizes, their intervals and P(method > baseline), or "
            "run more seeds.")


def spread(values: np.ndarray) -> float:
    """The sample standard deviation (NaN for one value)."""
    return float(values.std(ddof=SPREAD_DDOF)) if len(values) > 1 else float("nan")


COLUMNS = ["env", "method", "baseline", "seeds", "baseline_seeds", "mean", "std", "baseline_mean", "baseline_std",
           "difference", "ci_low", "ci_high", "p_improvement", "mann_whitney_p", "verdict"]
"""A `per_task` row's fields."""


def per_task(scores: pd.DataFrame, better: str, baseline: str) -> pd.DataFrame:
    """One row per task where both methods have runs: the statistics above for `better` against `baseline`,
    the verdict on the unadjusted p (`adjusted` takes it over a family)."""
    rows = []
    for env, task in scores.groupby("env"):
        x = task[task.algo == better]["score"].to_numpy(dtype=float)
        y = task[task.algo == baseline]["score"].to_numpy(dtype=float)
        if not len(x) or not len(y):
            continue
        low, high = difference_interval(x, y)
        p_value = rank_test_p(x, y) if len(x) > 1 and len(y) > 1 else np.nan
        rows.append({"env": env, "method": better, "baseline": baseline, "seeds": len(x), "baseline_seeds": len(y),
                     "mean": x.mean(), "std": spread(x), "baseline_mean": y.mean(),
                     "baseline_std": spread(y), "difference": x.mean() - y.mean(), "ci_low": low,
                     "ci_high": high,
                     "p_improvement": float((x[:, None] > y[None, :]).mean() + 0.5 * (x[:, None] == y[None, :]).mean()),
                     "mann_whitney_p": p_value, "verdict": verdict(low, high, len(x), len(y), p_value)})
    return pd.DataFrame(rows, columns=COLUMNS)


NOT_MEASURED = "no finished runs of both yet"


def family(scores: pd.DataFrame, tests: list[tuple[str, str, str]], alpha: float = ALPHA,
           multiplicity: str = "holm") -> pd.DataFrame:
    """One `per_task` row per (task, method, baseline) of `tests`, in their order, taken as one family: Holm
    over the rows where both methods have runs (none with multiplicity "none") and the verdicts on it at
    `alpha`; a row without runs of both has 0 seeds and the verdict NOT_MEASURED (a report's claims table, a
    factorial's effects)."""
    rows = []
    for env, method, baseline in tests:
        task = scores[scores.env == env] if not scores.empty else scores
        result = per_task(task, method, baseline) if not task.empty else pd.DataFrame()
        rows.append(result.iloc[0].to_dict() if not result.empty else
                    {"env": env, "method": method, "baseline": baseline, "seeds": 0, "baseline_seeds": 0,
                     "verdict": NOT_MEASURED})
    frame = pd.DataFrame(rows, columns=[*COLUMNS, "holm_p"])
    measured = frame["seeds"].gt(0) & frame["baseline_seeds"].gt(0)
    if measured.any():
        frame.loc[measured, ["holm_p", "verdict"]] = adjusted(frame[measured], alpha, multiplicity)[["holm_p", "verdict"]]
    return frame
