"""Beyond the paper: final scores normalised per task and aggregated per kind of task (IQM with stratified-
bootstrap intervals, performance profiles, probability of improvement), after rliable."""

from __future__ import annotations

from pathlib import Path

from suite.report import aggregate, figures
from suite.report.findings import aggregates
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


def _anchors_table(record: Record) -> list[str]:
    """The fixed 0 and 1 points of the experiment's tasks and where each comes from."""
    anchors = aggregate.references()
    rows = [f"| {record.task_names.get(env, env)} | {anchors.loc[env, 'zero_return']:g} | "
            f"{anchors.loc[env, 'zero_source']} | {anchors.loc[env, 'reference_return']:g} | "
            f"{anchors.loc[env, 'reference_source']} |" for env in record.experiment.envs() if env in anchors.index]
    if not rows:
        return []
    return (["The normalisation's fixed points (the random policies: "
             f"{int(anchors['random_episodes'].iloc[0])} episodes each, seeds {anchors['random_seeds'].iloc[0]}, "
             f"measured at commit {str(anchors['measured_commit'].iloc[0])[:12]} by "
             "`scripts/measure_score_references.py`):", "",
             "| task | 0 | from | 1 | from |", "|---|---|---|---|---|"] + rows + [""])


shows = of_the_experiment


def write(record: Record, out: Path) -> Part:
    found, names = aggregates(record), record.md_names
    if found.summary.empty and found.left_out:
        tasks = ", ".join(record.task_names.get(e, e) for e in found.left_out)
        return Part(["## Beyond the paper: aggregate scores", "",
                     "No aggregate: normalising a final score needs a task's fixed 0 and 1 points, and "
                     f"suite/data/score_references.csv has none for {tasks} (`scripts/measure_score_references.py` "
                     "measures them); every other section stands without them.", ""])
    found.summary.to_csv(out / "aggregate.csv", index=False)
    figures.aggregate_figure(found.groups, record.names, record.colours, found.thresholds, out / "fig_aggregate",
                             record.experiment.method_names())
    lines = ["## Beyond the paper: aggregate scores", "", aggregate.__doc__.strip().replace("\n", " "), "",
             "![aggregate](fig_aggregate.png) ([PDF](fig_aggregate.pdf))", ""]
    lines += _anchors_table(record)
    if not found.summary.empty:
        lines += ["| group | method | runs (n) | tasks | IQM (the mean where n < 4) | 95% CI |", "|---|---|---|---|---|---|"]
        lines += [f"| {r.group} | {names[r.algo]} | {r.runs} | {r.tasks} | {r.iqm:.3f}"
                  f"{'' if r.runs >= 4 else ' (mean)'} | [{r.ci_low:.3f}, {r.ci_high:.3f}] |"
                  for r in found.summary.itertuples()]
        lines.append("")
        if found.summary.groupby("group")["tasks"].nunique().gt(1).any():
            lines += ["The methods of a group were not all run on the same tasks: compare IQMs only between methods "
                      "with the same tasks (the per-task comparisons below set methods side by side on one task).", ""]
    if found.left_out:
        lines += [f"Left out of the aggregate (no fixed 0 and 1 points for it in suite/data/score_references.csv): "
                  f"{', '.join(record.task_names.get(e, e) for e in found.left_out)}.", ""]
    lines += [f"- P({names[better]} > {names[baseline]}): {'n/a (missing runs)' if p is None else f'{p:.3f}'}"
              for (better, baseline), p in found.improvements.items()]
    files = [out / "aggregate.csv", out / "fig_aggregate.png", out / "fig_aggregate.pdf"]
    return Part(lines, files)
