"""How many seeds a question needs: the power of the suite's own verdict rule, estimated by simulation
(after Colas, Sigaud & Oudeyer 2018, "How Many Random Seeds?").

A question is one row of a family of tests (a claim, a per-task comparison, a factorial effect): method
against baseline on one task. Its power at n seeds is the probability that `compare`'s verdict rule
resolves it in the direction observed so far, applied to the whole family at once (Holm's adjustment
couples the rows: a hopeless row in a family costs the others power), when every method of the family
has n seeds.

The model of a method's final scores is a bootstrap of its observed ones, smoothed only where a score is
unique (Silverman's bandwidth) and kept inside the observed range: a score that repeats (a task's bound that
every seed reaches, CartPole's 500; a return where seeds stay stuck, MountainCar's −200; CliffWalking's −13
and −17) is drawn exactly, so simulated seeds tie where real ones do, and nothing is drawn past what was
seen. A method whose observed scores are all equal draws that score every time: a pair tied throughout has
power 0 at any number of seeds, and says so. In each simulated family a method-task is drawn once and shared
by every row that compares it (Holm's adjustment and the rows' shared methods couple them as in the real
family). The power at n is every method at n seeds, fewer than those stored included (what a pilot of n
would have given); `calibration` checks the model against the stored seeds themselves (n-seed subsets, the
report's rule). The verdict's bootstrap interval is recomputed in every simulated family with INTERVAL_DRAWS
resamples (the report's own uses `compare.BOOTSTRAP`), the rank test is the report's exact one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from suite.report import compare, factorial
from suite.report.metrics import of_method

if TYPE_CHECKING:                                   # a type only: the power analysis reads what it is given
    from suite.matrix.experiment import Experiment

SIMULATIONS = 500
"""Simulated families per number of seeds: the power's standard error is at most 0.5/√500 ≈ 0.022."""
INTERVAL_DRAWS = 400
"""Bootstrap resamples of each simulated interval."""
MODEL = ("a bootstrap of each method's observed final scores, smoothed where a score is unique and kept inside "
         "the observed range (repeated scores drawn exactly); each method-task drawn once per simulated family")
TIED = "tied: every score of both methods is equal, no number of seeds resolves it"
NOT_MEASURED = "not measured: no finished runs of both methods"


@dataclass(frozen=True)
class Question:
    """One row of a family: on `env`, `method` against `baseline`."""
    family: str
    env: str
    method: str
    baseline: str


def model_draws(observed: np.ndarray, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """Draws of the model of `observed`: a bootstrap, each draw of a score that occurs once smoothed by
    Silverman's bandwidth and clipped to the observed range, each draw of a repeated score exact."""
    observed = np.asarray(observed, dtype=float)
    picked = observed[rng.integers(len(observed), size=shape)]
    values, counts = np.unique(observed, return_counts=True)
    if len(values) == 1:
        return picked
    spread = observed.std(ddof=1)
    quartiles = np.subtract(*np.percentile(observed, [75, 25])) / 1.34
    bandwidth = 0.9 * (min(spread, quartiles) if quartiles > 0 else spread) * len(observed) ** -0.2
    smoothed = np.clip(picked + bandwidth * rng.standard_normal(shape), values[0], values[-1])
    return np.where(np.isin(picked, values[counts > 1]), picked, smoothed)


def _intervals(x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The 95% percentile-bootstrap interval of mean(x) − mean(y) of every simulated family (rows)."""
    rows = np.arange(len(x))[:, None, None]
    means = lambda v: v[rows, rng.integers(v.shape[1], size=(len(v), INTERVAL_DRAWS, v.shape[1]))].mean(axis=2)
    draws = means(x) - means(y)
    return np.percentile(draws, 2.5, axis=1), np.percentile(draws, 97.5, axis=1)


def _holm_rows(p: np.ndarray) -> np.ndarray:
    """Holm's adjustment along each row of a (families × tests) array."""
    order = np.argsort(p, axis=1, kind="stable")
    m = p.shape[1]
    ranked = np.take_along_axis(p, order, axis=1) * (m - np.arange(m))
    ranked = np.minimum(1.0, np.maximum.accumulate(ranked, axis=1))
    adjusted = np.empty_like(p)
    np.put_along_axis(adjusted, order, ranked, axis=1)
    return adjusted


def simulate(observed: list[tuple[np.ndarray, np.ndarray]], seeds: list[tuple[int, int]],
             simulations: int = SIMULATIONS, seed: int = 0, keys: list[tuple] | None = None) -> np.ndarray:
    """Which tests of each simulated family the verdict rule resolves (simulations × tests): test i draws
    seeds[i] = (n, m) scores of its method and baseline from their models (`model_draws`; one draw per
    method-task and number of seeds where `keys[i]` = (method key, baseline key) names them, shared by the
    rows that compare it), and counts where its interval lies on the side of zero of its observed difference
    (on either side where that is 0: any verdict is then a false one) and its p, Holm-adjusted over the
    family, is under `compare.ALPHA`."""
    rng = np.random.default_rng(seed)
    p_values = np.ones((simulations, len(observed)))
    agrees = np.zeros((simulations, len(observed)), dtype=bool)
    drawn: dict[tuple, np.ndarray] = {}

    def draws(key, seen: np.ndarray, count: int) -> np.ndarray:
        if key is None:
            return model_draws(seen, (simulations, count), rng)
        if (key, count) not in drawn:
            drawn[(key, count)] = model_draws(seen, (simulations, count), rng)
        return drawn[(key, count)]
    for i, ((x_seen, y_seen), (n, m)) in enumerate(zip(observed, seeds)):
        x_key, y_key = keys[i] if keys is not None else (None, None)
        x, y = draws(x_key, x_seen, n), draws(y_key, y_seen, m)
        if min(n, m) < compare.MIN_SEEDS:
            continue
        low, high = _intervals(x, y, rng)
        sign = np.sign(np.mean(x_seen) - np.mean(y_seen))
        agrees[:, i] = (low > 0) if sign > 0 else (high < 0) if sign < 0 else (low > 0) | (high < 0)
        p_values[:, i] = compare.rank_test_p_rows(x, y)
    return agrees & (_holm_rows(p_values) < compare.ALPHA)


def family_power(observed: list[tuple[np.ndarray, np.ndarray]], seeds: list[tuple[int, int]],
                 simulations: int = SIMULATIONS, seed: int = 0, keys: list[tuple] | None = None) -> np.ndarray:
    """Each test's power: the share of simulated families in which `simulate` resolves it."""
    return simulate(observed, seeds, simulations, seed, keys).mean(axis=0)


def questions(experiment: Experiment, scores: pd.DataFrame) -> list[Question]:
    """The experiment's families as the report tests them: each family of claims, the per-task comparisons
    (one family: every task where both methods of a pair have runs) and the factorial's effects."""
    asked = [Question(f"claims: {c.family}", c.env, c.method, c.baseline) for c in experiment.claims]
    envs = sorted(set(scores.env))
    asked += [Question("comparisons", env, better, baseline) for better, baseline in experiment.compare
              for env in envs if len(_scores(scores, env, better)) and len(_scores(scores, env, baseline))]
    if experiment.factorial is not None:
        asked += [Question("factorial effects", env, method, baseline)
                  for env, method, baseline in factorial.effect_tests(experiment.factorial)]
    return asked


def _scores(scores: pd.DataFrame, env: str, method: str) -> np.ndarray:
    return of_method(scores, env, method)["score"].to_numpy(float)


def analyse(scores: pd.DataFrame, questions: list[Question], max_seeds: int, target: float,
            run_hours, simulations: int = SIMULATIONS) -> pd.DataFrame:
    """One row per question: seeds now, observed difference, power now and at every n up to `max_seeds`
    (each family simulated at once, every method at n seeds), the smallest n reaching `target` (None past
    `max_seeds`) and the core-hours of the extra seeds (`run_hours(env, method)`: one run's)."""
    rows = []
    for family in dict.fromkeys(q.family for q in questions):
        asked = [q for q in questions if q.family == family]
        seen = [(_scores(scores, q.env, q.method), _scores(scores, q.env, q.baseline)) for q in asked]
        measured = [i for i, (x, y) in enumerate(seen) if len(x) and len(y)]
        observed = [seen[i] for i in measured]
        keys = [((asked[i].env, asked[i].method), (asked[i].env, asked[i].baseline)) for i in measured]
        stored = [(len(x), len(y)) for x, y in observed]
        now = family_power(observed, stored, simulations, keys=keys) if measured else []
        at = {n: family_power(observed, [(n, n)] * len(observed), simulations, keys=keys)
              for n in range(compare.MIN_SEEDS, max_seeds + 1)} if measured else {}
        for i, question in enumerate(asked):
            x, y = seen[i]
            row = {"family": family, "env": question.env, "method": question.method, "baseline": question.baseline,
                   "seeds": len(x), "baseline_seeds": len(y)}
            if i not in measured:
                rows.append({**row, "difference": None, "power_now": None, "power_at": {}, "seeds_needed": None,
                             "core_hours": None, "note": NOT_MEASURED})
                continue
            j = measured.index(i)
            power_at = {n: float(values[j]) for n, values in at.items()}
            needed = next((n for n, p in power_at.items() if n >= min(len(x), len(y)) and p >= target), None)
            tied = np.all(np.concatenate([x, y]) == x[0])
            hours = None if needed is None else (
                max(0, needed - len(x)) * run_hours(question.env, question.method)
                + max(0, needed - len(y)) * run_hours(question.env, question.baseline))
            rows.append({**row, "difference": float(x.mean() - y.mean()), "power_now": float(now[j]),
                         "power_at": power_at, "seeds_needed": needed, "core_hours": hours,
                         "note": TIED if tied else ""})
    table = pd.DataFrame(rows, columns=["family", "env", "method", "baseline", "seeds", "baseline_seeds",
                                        "difference", "power_now", "power_at", "seeds_needed", "core_hours", "note"])
    return table.astype({"seeds_needed": "Int64"})


def calibration(scores: pd.DataFrame, questions: list[Question], n: int, subsets: int = 200,
                simulations: int = SIMULATIONS, seed: int = 0) -> pd.DataFrame:
    """The model checked against the stored seeds: per question whose methods both have more than n seeds,
    the predicted power at n seeds a method (the model of every stored seed) beside the observed rate at
    which the report's own rule (`compare.family`, the whole family at once) resolves it, in the direction of
    every stored seed, on `subsets` draws of n of each method-task's stored seeds (one draw per method-task
    per subset, shared by the rows that compare it)."""
    rng = np.random.default_rng(seed)
    rows = []
    for family in dict.fromkeys(q.family for q in questions):
        asked = [q for q in questions if q.family == family
                 and min(len(_scores(scores, q.env, q.method)), len(_scores(scores, q.env, q.baseline))) > n]
        if not asked:
            continue
        seen = [(_scores(scores, q.env, q.method), _scores(scores, q.env, q.baseline)) for q in asked]
        keys = [((q.env, q.method), (q.env, q.baseline)) for q in asked]
        predicted = family_power(seen, [(n, n)] * len(asked), simulations, keys=keys)
        cells = list(dict.fromkeys(key for pair in keys for key in pair))
        resolved = np.zeros(len(asked))
        tests = [(q.env, q.method, q.baseline) for q in asked]
        for _ in range(subsets):
            drawn = []
            for env, method in cells:
                values = _scores(scores, env, method)
                drawn += [{"env": env, "algo": method, "seed": i, "score": v}
                          for i, v in enumerate(rng.choice(values, size=n, replace=False))]
            verdicts = compare.family(pd.DataFrame(drawn), tests).verdict.to_numpy()
            for i, (x, y) in enumerate(seen):
                sign = np.sign(x.mean() - y.mean())
                resolved[i] += verdicts[i] == ("better" if sign > 0 else "worse") if sign != 0 else \
                    verdicts[i] in ("better", "worse")
        rows += [{"family": family, "env": q.env, "method": q.method, "baseline": q.baseline,
                  "seeds": len(seen[i][0]), "baseline_seeds": len(seen[i][1]), "n": n,
                  "predicted": float(predicted[i]), "observed": resolved[i] / subsets} for i, q in enumerate(asked)]
    return pd.DataFrame(rows, columns=["family", "env", "method", "baseline", "seeds", "baseline_seeds", "n",
                                       "predicted", "observed"])


def render_calibration(table: pd.DataFrame, display: dict[str, str], env_names: dict[str, str]) -> str:
    """The calibration table as Markdown, with the family totals (expected against observed resolutions)."""
    lines = ["| family | task | method vs baseline | stored seeds | n | predicted power | observed on subsets |",
             "|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        lines.append(f"| {r.family} | {env_names.get(r.env, r.env)} | {display.get(r.method, r.method)} vs "
                     f"{display.get(r.baseline, r.baseline)} | {r.seeds} vs {r.baseline_seeds} | {r.n} | "
                     f"{r.predicted:.3f} | {r.observed:.3f} |")
    totals = table.groupby("family", sort=False)[["predicted", "observed"]].sum()
    lines += ["", "Resolutions expected against observed per family: " + "; ".join(
        f"{family} {row.predicted:.2f} against {row.observed:.2f}" for family, row in totals.iterrows())]
    return "\n".join(lines)


def render(table: pd.DataFrame, display: dict[str, str], env_names: dict[str, str], target: float,
           max_seeds: int) -> list[str]:
    """The table as Markdown, a row per question, grouped by family."""
    lines = [f"| family | task | method vs baseline | seeds | difference | power now | at 5 | at 10 | seeds for "
             f"{target:g} | core-hours |", "|---|---|---|---|---|---|---|---|---|---|"]
    cell = lambda value: "—" if value is None or pd.isna(value) else f"{value:.2f}"
    for r in table.itertuples():
        needed = (f"more than {max_seeds}" if pd.isna(r.seeds_needed) else str(int(r.seeds_needed))) \
            if not r.note.startswith("not measured") else "—"
        note = f" ({r.note})" if r.note else ""
        lines.append(f"| {r.family} | {env_names.get(r.env, r.env)} | {display.get(r.method, r.method)} vs "
                     f"{display.get(r.baseline, r.baseline)} | {r.seeds} vs {r.baseline_seeds} | "
                     f"{'—' if r.difference is None or pd.isna(r.difference) else f'{r.difference:+.1f}'} | "
                     f"{cell(r.power_now)} | {cell(r.power_at.get(5))} | {cell(r.power_at.get(10))} | "
                     f"{needed}{note} | {cell(r.core_hours)} |")
    return lines


def records(table: pd.DataFrame) -> list[dict]:
    """The table as JSON-ready objects, one per question (power_at keyed by the number of seeds)."""
    def clean(value):
        if value is None or (np.isscalar(value) and pd.isna(value)):
            return None
        return value.item() if isinstance(value, np.generic) else value
    return [{**{k: clean(v) for k, v in row.items() if k != "power_at"},
             "power_at": {str(n): p for n, p in row["power_at"].items()}} for row in table.to_dict("records")]


REPORT_TARGET, REPORT_MAX_SEEDS = 0.8, 10
"""What the report's section asks: power 0.8 within 10 seeds a method (`suite power` asks for more)."""


def section(experiment: Experiment, scores: pd.DataFrame, run_hours, display: dict[str, str],
            env_names: dict[str, str], out: Path) -> tuple[list[str], list[Path]]:
    """The report's "What more seeds would resolve" section and power.csv (a column per number of seeds)."""
    asked = questions(experiment, scores)
    if not asked:
        return [], []
    table = analyse(scores, asked, REPORT_MAX_SEEDS, REPORT_TARGET, run_hours)
    wide = table.drop(columns="power_at").join(pd.DataFrame(
        [{f"power_at_{n}": p for n, p in row.items()} for row in table.power_at], index=table.index))
    wide.to_csv(out / "power.csv", index=False)
    lines = ["## What more seeds would resolve", "",
             f"The probability that each verdict below resolves, in the direction measured so far, with more seeds "
             f"({SIMULATIONS} simulated families per number of seeds; the model of each method's final scores: "
             f"{MODEL}; each family simulated at once, since Holm's adjustment couples its tests). *seeds for "
             f"{REPORT_TARGET:g}*: the fewest seeds per method at which the power reaches {REPORT_TARGET:g} (at least "
             f"the seeds stored); *core-hours*: what the extra seeds cost at the dry-run's rates. `suite power "
             f"--experiment {experiment.name}` goes further (`--max-seeds`, `--target`, `--format json`).", "",
             *render(table, display, env_names, REPORT_TARGET, REPORT_MAX_SEEDS), ""]
    return lines, [out / "power.csv"]
