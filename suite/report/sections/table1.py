"""The paper's Table 1 measured (Max Average Return per task and method, Markdown, LaTeX and CSV) and as
published, never mixed."""

from __future__ import annotations

from pathlib import Path

from suite.report import tables
from suite.report.findings import cells_per_table
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


def _untrained(record: Record) -> list[str]:
    """Per task, the untrained policy's evaluation (step 0) beside the best trained cell, and how many runs end
    below their own untrained evaluation: a task where training makes things worse must not read as learnt."""
    evaluations, scores = record.planned(record.evaluations), record.planned(record.scores)
    start = evaluations[evaluations.step == 0]
    if start.empty:
        return []
    best = {env: max((c.value for (e, _), c in table.items() if e == env and c is not None), default=None)
            for table in cells_per_table(record) for env in {e for e, _ in table}}
    lines = ["### The untrained policy beside each task", "",
             "The evaluation at step 0 (before any update) over all finished runs, the best measured Max Average "
             "Return of the task above, and the runs whose final score ends below their own step-0 evaluation.", "",
             "| task | untrained evaluation (min to max over runs) | best Max Average Return | runs ending below their "
             "own start |", "|---|---|---|---|"]
    for env in record.experiment.envs():
        at_zero = start[start.env == env].set_index(["algo", "seed"])["return_mean"]
        if at_zero.empty:
            continue
        final = scores[scores.env == env].set_index(["algo", "seed"])["score"]
        both = final.index.intersection(at_zero.index)
        below = int((final.loc[both] < at_zero.loc[both]).sum())
        top = best.get(env)
        lines.append(f"| {record.task_names[env]} | {at_zero.min():.1f} to {at_zero.max():.1f} | "
                     f"{'—' if top is None else f'{top:.1f}'} | {below} of {len(both)} |")
    return lines + [""]


shows = of_the_experiment


def write(record: Record, out: Path) -> Part:
    blocks = cells_per_table(record)
    best = record.experiment.profile.measures
    measured_md = "\n".join(tables.render(c, record.md_names, record.task_names, "markdown", best) for c in blocks)
    tasks = record.experiment.envs()
    published = tables.published()
    published = published[published.task.isin(tasks)]
    for name, text in (("table1.md", measured_md),
                       ("table1.tex", "\n".join(tables.render(c, record.names, record.task_names, "latex", best)
                                                for c in blocks))):
        (out / name).write_text(text)
    cells = {key: cell for table in blocks for key, cell in table.items()}
    tables.cells_frame(cells, record.names).to_csv(out / "table1.csv", index=False)
    files = [out / name for name in ("table1.md", "table1.tex", "table1.csv")]
    lines = ["## Max Average Return (measured)", "", measured_md] + _untrained(record)
    if published.empty:          # a discrete-only experiment: the paper's Table 1 has none of its tasks
        return Part(lines + ["The paper's Table 1 (continuous tasks) has none of this experiment's tasks.", ""], files)
    for name, text in (("table1_published.md", tables.render_published("markdown", tasks)),
                       ("table1_published.tex", tables.render_published("latex", tasks))):
        (out / name).write_text(text)
    published.to_csv(out / "table1_published.csv", index=False)
    files += [out / name for name in ("table1_published.md", "table1_published.tex", "table1_published.csv")]
    return Part(lines + ["## Max Average Return (published, the paper's Table 1)", "",
                         tables.render_published("markdown", tasks)], files)
