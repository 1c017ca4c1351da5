"""What the report could not show and why: methods without a finished run in a figure or Table 1, runs
missing, failed, corrupt, excluded for another budget or a seed the experiment does not plan, or finished
without one gradient update."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from suite.core.names import markdown_cell
from suite.report.findings import cells_per_table
from suite.report.record import Record, planned_runs
from suite.report.sections import Part, of_the_experiment
from suite.run.state import RunState


def _without_updates(episodes: pd.DataFrame) -> list[str]:
    """The finished runs whose episodes.csv counts no gradient update (`updates` 0 at the end); runs that do
    not log the count (stored before every agent logged it) are not judged."""
    if episodes.empty or "updates" not in episodes:
        return []
    last = episodes.groupby(["env", "algo", "seed"])["updates"].max()
    return [f"{env}/{algo}/seed-{seed}" for (env, algo, seed), count in last.items() if count == 0]


shows = of_the_experiment


def _figure_gaps(record: Record) -> dict[str, list[str]]:
    """Per task, the methods (display names, sorted) that a listed figure has a panel for and no finished run
    of: the panel says "no finished run yet", this section names them once."""
    finished = set(zip(record.done.env, record.done.algo))
    gaps: dict[str, set[str]] = {}
    for figure in record.experiment.figures:
        for env in figure.envs:
            gaps.setdefault(env, set()).update(record.md_names[m] for m in figure.methods if (env, m) not in finished)
    return {env: sorted(names) for env, names in gaps.items()}


def write(record: Record, out: Path) -> Part:
    tasks, names, runs = record.task_names, record.md_names, record.runs
    lines = ["## Missing, failed and excluded runs", ""]
    lacks = _figure_gaps(record)
    absent = [f"{tasks.get(env, env)}: {', '.join(methods)}" for env, methods in lacks.items() if methods]
    for cells in cells_per_table(record):
        absent += [f"{tasks.get(env, env)} (Table 1): {names[m]}" for (env, m), c in cells.items()
                   if c is None and names[m] not in lacks.get(env, [])]
    lines += [f"- no finished run: {entry}" for entry in absent] or ["- every panel has all its methods"]
    stored = pd.concat([runs, record.off_plan])      # a corrupt run at an unplanned seed is named as corrupt too
    not_done = record.planned(stored[stored.state != RunState.DONE])   # not another experiment's runs
    lines += [markdown_cell(f"- {r.env}/{r.algo}/seed-{r.seed}: {r.state}" + (f" ({r.reason})" if isinstance(r.reason, str) and r.reason else ""))
              for r in not_done.itertuples()]
    lines += [f"- took no gradient update (its curve is the untrained policy's): {', '.join(runs)}"
              for runs in [_without_updates(record.planned(record.episodes))] if runs]
    every_stored = pd.concat([runs, record.off_budget, record.off_plan])
    started = set(zip(every_stored.env, every_stored.algo, every_stored.seed))
    not_started = [f"{env}/{method}/seed-{seed}" for env, method, seed in planned_runs(record.experiment)
                   if (env, method, seed) not in started]
    if not_started:
        lines.append(f"- not started ({len(not_started)}): {', '.join(not_started)}")
    lines += [f"- excluded: {r.env}/{r.algo}/seed-{r.seed} has a budget of {r.budget:,} {r.unit}, not the "
              f"profile's {record.budgets[r.env]:,}" for r in record.off_budget.itertuples()]
    off_plan_done = record.off_plan[record.off_plan.state == RunState.DONE]
    if not off_plan_done.empty:
        outside = ", ".join(f"{r.env}/{r.algo}/seed-{r.seed}" for r in off_plan_done.itertuples())
        lines.append(markdown_cell(f"- excluded, at seeds the experiment does not plan (another study's, in the same "
                                   f"store; never counted) ({len(off_plan_done)}): {outside}"))
    return Part(lines)
