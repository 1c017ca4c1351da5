"""A two-factor design on one task (an experiment's `[factorial]`): the grid of final scores, the effect
of each factor at each level of the other, and what they say about the corner-to-corner difference.

An effect is the difference of final scores between two adjacent levels of one factor with the other
held fixed, judged by `compare.per_task` (bootstrap interval and Mann-Whitney test, Holm-adjusted over the
design's effects). Which factor
"explains" a difference is read off the resolved effects only: where none is resolved, the budget and
the seeds cannot tell.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from suite.matrix.experiment import Factorial
from suite.report import compare

DIAGNOSTIC = "target/adaptive_minus_one_step"
"""amtd's per-episode batch mean of (adaptive target − one-step target), in episodes.csv of runs since it
was added."""
LATE = 0.1
"""The diagnostic is averaged over each run's last 10% of episodes (the most trained critics)."""


def grid(scores: pd.DataFrame, design: Factorial) -> pd.DataFrame:
    """One row per cell: its levels, method, seeds, and the mean and sample standard deviation (ddof 1) of the
    runs' final scores (NaN without runs; the std NaN with one run)."""
    task = scores[scores.env == design.env] if not scores.empty else scores
    rows = []
    for i, row_level in enumerate(design.rows.levels):
        for j, column_level in enumerate(design.columns.levels):
            method = design.cells[i][j]
            values = task[task.algo == method]["score"].to_numpy(float) if not task.empty else np.array([])
            rows.append({"row": row_level, "column": column_level, "method": method, "seeds": len(values),
                         "mean": values.mean() if len(values) else np.nan,
                         "std": compare.spread(values)})
    return pd.DataFrame(rows)


def effects(scores: pd.DataFrame, design: Factorial) -> pd.DataFrame:
    """Each factor's effect between adjacent levels, at every level of the other factor: compare.per_task's
    row for (the higher level's method, the lower level's), with the factor and the levels named."""
    pairs = _adjacent_pairs(design)
    found = compare.family(scores, effect_tests(design))
    named = pd.DataFrame([{"factor": factor, "from_level": low, "to_level": high, "held_at": held}
                          for factor, low, high, held, *_ in pairs])
    return pd.concat([named, found.drop(columns="env")], axis=1)


def effect_tests(design: Factorial) -> list[tuple[str, str, str]]:
    """(env, method, baseline) of each effect, in `effects`' order: the family Holm is taken over."""
    return [(design.env, method, baseline) for *_, baseline, method in _adjacent_pairs(design)]


def _adjacent_pairs(design: Factorial) -> list[tuple]:
    """(factor, lower level, higher level, the other factor's level, lower's method, higher's method)."""
    pairs = []
    for j, held in enumerate(design.columns.levels):
        for i in range(len(design.rows.levels) - 1):
            pairs.append((design.rows.name, design.rows.levels[i], design.rows.levels[i + 1], held,
                          design.cells[i][j], design.cells[i + 1][j]))
    for i, held in enumerate(design.rows.levels):
        for j in range(len(design.columns.levels) - 1):
            pairs.append((design.columns.name, design.columns.levels[j], design.columns.levels[j + 1], held,
                          design.cells[i][j], design.cells[i][j + 1]))
    return pairs


def diagnostic(episodes: pd.DataFrame, design: Factorial) -> dict[str, float | None]:
    """Per cell's method: the mean over its runs of DIAGNOSTIC over their last LATE of episodes; None where
    no run of it recorded the column (a one-step target, or runs older than the diagnostic)."""
    values: dict[str, float | None] = {}
    task = episodes[episodes.env == design.env] if not episodes.empty else episodes
    for method in (m for row in design.cells for m in row):
        runs = task[task.algo == method] if not task.empty else task
        if runs.empty or DIAGNOSTIC not in runs or runs[DIAGNOSTIC].isna().all():
            values[method] = None
            continue
        late = [run[DIAGNOSTIC].iloc[int(len(run) * (1 - LATE)):].mean()
                for _, run in runs.sort_values("episode").groupby("seed") if run[DIAGNOSTIC].notna().any()]
        values[method] = float(np.nanmean(late))
    return values


def section(design: Factorial, scores: pd.DataFrame, episodes: pd.DataFrame, display: dict[str, str],
            budget: str) -> list[str]:
    """The report's Markdown for the design: the grid, the effects, the diagnostic (where a run of it recorded
    one: not in a design without an adaptive target) and one paragraph."""
    cells, found, late = grid(scores, design), effects(scores, design), diagnostic(episodes, design)
    columns = design.columns.levels
    lines = [f"## The factorial: {design.rows.name} × {design.columns.name}", "",
             f"Final score (the mean of each run's last three evaluations) per cell, mean ± sample standard "
             f"deviation (ddof 1) over its seeds, at {budget}.", "",
             f"| {design.rows.name} \\ {design.columns.name} | " + " | ".join(columns) + " |",
             "|---|" + "---|" * len(columns)]
    for row_level in design.rows.levels:
        texts = []
        for column_level in columns:
            c = cells[(cells.row == row_level) & (cells.column == column_level)].iloc[0]
            value = ("no finished run" if not c.seeds else f"{c['mean']:.1f}" + ("" if np.isnan(c['std'])
                                                                                 else f" ± {c['std']:.1f}"))
            texts.append(f"{display.get(c.method, c.method)}: {value} ({c.seeds} seed{'' if c.seeds == 1 else 's'})")
        lines.append(f"| {row_level} | " + " | ".join(texts) + " |")
    lines += ["", f"Each factor's effect between adjacent levels with the other held fixed (difference of final "
              f"scores, 95% bootstrap interval, Mann-Whitney p and its Holm adjustment over the table's "
              f"{len(found)} effects; the verdict rule of the comparisons below, on the adjusted p), at {budget}:", ""]
    if not compare.family_can_resolve(found):
        lines += [compare.cannot_resolve(found, "effect"), ""]
    lines += ["| factor | from → to | at | seeds | difference [95% CI] | Mann-Whitney p (Holm) | verdict |",
              "|---|---|---|---|---|---|---|"]
    for e in found.itertuples():
        if not e.seeds or not e.baseline_seeds:
            lines.append(f"| {e.factor} | {e.from_level} → {e.to_level} | {e.held_at} | — | — | — | {e.verdict} |")
            continue
        p_value = "—" if pd.isna(e.mann_whitney_p) else f"{e.mann_whitney_p:.3f} ({e.holm_p:.3f})"
        lines.append(f"| {e.factor} | {e.from_level} → {e.to_level} | {e.held_at} | {e.seeds} vs "
                     f"{e.baseline_seeds} | {e.difference:+.1f} [{e.ci_low:+.1f}, {e.ci_high:+.1f}] | {p_value} | "
                     f"{e.verdict} |")
    if any(v is not None for v in late.values()):              # a design of methods with an adaptive target
        lines += ["", f"The diagnostic `{DIAGNOSTIC}` (the batch mean of adaptive target − one-step target, over "
                  f"each run's last {LATE:.0%} of episodes, averaged over runs): "
                  + "; ".join(f"{display.get(m, m)} {'not recorded' if v is None else f'{v:+.3f}'}"
                              for m, v in late.items())
                  + " (not recorded: a one-step target has no adaptive one, and runs made before the diagnostic "
                  "lack the column)."]
    return lines + ["", _reading(design, cells, found, budget, display), ""]


def _reading(design: Factorial, cells: pd.DataFrame, found: pd.DataFrame, budget: str,
             display: dict[str, str]) -> str:
    """One paragraph: the corner-to-corner difference, each factor's share along both paths, and which
    factor the resolved effects point to."""
    first, last = design.rows.levels, design.columns.levels
    mean = lambda r, c: cells[(cells.row == r) & (cells.column == c)]["mean"].iloc[0]
    corners = [mean(first[0], last[0]), mean(first[-1], last[-1])]
    if any(np.isnan(v) for v in corners):
        return ("Which factor explains the difference: not yet measured (a corner of the grid has no finished "
                "run).")
    origin, corner = (display.get(m, m) for m in (design.cells[0][0], design.cells[-1][-1]))
    text = (f"From {origin} to {corner} the final score changes by "
            f"{corners[1] - corners[0]:+.1f}.")
    rows, columns = design.rows, design.columns
    alone = [(f"{rows.name} {first[0]} → {first[-1]} at {last[0]}", mean(first[-1], last[0])),
             (f"{columns.name} {last[0]} → {last[-1]} at {first[0]}", mean(first[0], last[-1]))]
    shares = [f"{what} {value - corners[0]:+.1f}" for what, value in alone if not np.isnan(value)]
    if shares:
        text += " One factor alone, from that corner: " + "; ".join(shares) + "."
    resolved = found[found.verdict.isin(["better", "worse"])]
    factors = sorted(set(resolved.factor))
    if not factors:
        measured = found[found["seeds"].gt(0) & found["baseline_seeds"].gt(0)]
        apart = measured[(measured.ci_low > 0) | (measured.ci_high < 0)] if not measured.empty else measured
        sizes = ("" if apart.empty else " Effects whose bootstrap interval excludes zero, without a verdict (the "
                 "rank test does not reach the level): " + "; ".join(
                     f"{r.factor} {r.from_level} → {r.to_level} at {r.held_at} {r.difference:+.1f} "
                     f"[{r.ci_low:+.1f}, {r.ci_high:+.1f}], {r.seeds} vs {r.baseline_seeds} seeds"
                     for r in apart.itertuples()) + "; every other effect's interval includes zero.")
        return text + (f" No effect is resolved at {budget} with these seeds: this budget cannot tell which "
                       "factor explains the difference." + sizes)
    listed = "; ".join(f"{r.factor} {r.from_level} → {r.to_level} at {r.held_at}: {r.verdict} "
                       f"({r.difference:+.1f}, Holm-adjusted p = {r.holm_p:.3f}, {r.seeds} vs {r.baseline_seeds} seeds)"
                       for r in resolved.itertuples())
    who = (f"the {factors[0]} factor" if len(factors) == 1 else "both factors")
    return text + f" Resolved effects at {budget}: {listed}. At this budget the difference is explained by {who}."
