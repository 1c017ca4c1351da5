"""Per task, the pairs the experiment compares: the difference of final scores with its interval and the
rank test, Holm-adjusted over the table; then every run's final score, seed by seed."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from suite.report import compare
from suite.report.findings import comparisons
from suite.report.metrics import of_method
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment
from suite.report.words import plural, plus_minus


def _final_scores_table(record: Record, scores: pd.DataFrame) -> list[str]:
    """Every finished run's final score, per task and method in the experiment's order: with 3-5 seeds a reader
    should see the seeds themselves, not only their mean (one seed that fails moves a mean a long way)."""
    if scores.empty:
        return []
    lines = ["", "### Each run's final score", "", "The mean of each run's last three evaluations, the number the "
             "comparisons above are computed from (also `final_scores.csv`).", "",
             "| task | method | final score per seed |", "|---|---|---|"]
    for env in record.experiment.envs():
        for method in record.experiment.method_names():
            runs = of_method(scores, env, method).sort_values("seed")
            if not runs.empty:
                lines.append(f"| {record.task_names.get(env, env)} | {record.md_names[method]} | "
                             + ", ".join(f"seed {r.seed}: {r.score:.1f}" for r in runs.itertuples()) + " |")
    return lines


shows = of_the_experiment


def write(record: Record, out: Path) -> Part:
    table, names, tasks = comparisons(record), record.md_names, record.task_names
    scores = record.planned(record.scores)
    table.to_csv(out / "comparisons.csv", index=False)
    scores.to_csv(out / "final_scores.csv", index=False)
    lines = []
    if not table.empty:
        lines += ["", "### Per task: the difference of final scores", "", compare.__doc__.strip().replace("\n", " "),
                  f"The family here is this table's {plural(len(table), 'row')}.", ""]
        if not compare.family_can_resolve(table):
            lines += [compare.cannot_resolve(table, "test"), ""]
        lines += ["| task | method | baseline | seeds | mean ± sample std | baseline mean ± sample std | difference [95% CI] | "
                  "P(method > baseline) | Mann-Whitney p | Holm-adjusted p | verdict |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {tasks.get(r.env, r.env)} | {names[r.method]} | {names[r.baseline]} | "
                  f"{r.seeds} vs {r.baseline_seeds} | {plus_minus(r.mean, r.std)} | {plus_minus(r.baseline_mean, r.baseline_std)} "
                  f"| {r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] | "
                  f"{r.p_improvement:.2f} | {'—' if pd.isna(r.mann_whitney_p) else f'{r.mann_whitney_p:.3f}'} | "
                  f"{'—' if pd.isna(r.holm_p) else f'{r.holm_p:.3f}'} | {r.verdict} |"
                  for r in table.itertuples()]
    lines += _final_scores_table(record, scores)
    return Part(lines, [out / "comparisons.csv", out / "final_scores.csv"])
