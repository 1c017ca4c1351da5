"""The figures an agent's own logs allow: the context switches of a method whose agent declares them
(`FIGURE_COLUMNS["context"]`), and the selection pattern of one episode of a method that stores traces."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from suite.report import declared_figures
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


def _first_logging(record: Record, figure: str) -> tuple[str, str] | None:
    """The first method, in the experiment's order, whose agent declares `figure`'s columns and whose finished
    runs logged them: (method, its columns' pattern)."""
    episodes = record.planned(record.episodes)
    for method in record.experiment.method_names():
        pattern = record.declared(method, figure)
        if pattern is None:
            continue
        columns = [c for c in episodes.columns if re.fullmatch(pattern, c)]
        rows = episodes[episodes.algo == method]
        if columns and not rows.empty and rows[columns].notna().any().any():
            return method, pattern
    return None


def _selection_trace(record: Record) -> tuple[pd.DataFrame, object] | None:
    """The last stored trace (the most trained agent) of the first finished run that stored traces, in the
    experiment's order of methods, then of environments."""
    methods = {m: i for i, m in enumerate(record.experiment.method_names())}
    traces = record.planned(record.traces)
    traces = traces[traces.algo.isin(methods)]
    if traces.empty:
        return None
    rank = {env: i for i, env in enumerate(record.experiment.envs())}
    traces = traces.assign(method_rank=traces.algo.map(methods), rank=traces.env.map(rank).fillna(len(rank)))
    row = traces.sort_values(["method_rank", "rank", "env", "seed", "episode"],
                             ascending=[True, True, True, True, False]).iloc[0]
    return pd.read_csv(row.path), row


shows = of_the_experiment


def write(record: Record, out: Path) -> Part:
    part = Part()
    context = _first_logging(record, "context")
    task_names = {env: record.task_names[env] for env in record.experiment.envs()}
    if context is not None:
        method, pattern = context
        episodes = record.planned(record.episodes)
        if declared_figures.context_figure(episodes[episodes.algo == method], record.names[method], out / "fig_context",
                                  task_names, pattern):
            part.files += [out / "fig_context.png", out / "fig_context.pdf"]
            part.lines += ["", f"### The context switches of {record.md_names[method]}", "",
                           "![context](fig_context.png) ([PDF](fig_context.pdf))"]
    selection = _selection_trace(record)
    if selection is not None:
        trace, row = selection
        declared_figures.selection_figure(trace, f"{record.names[row.algo]}: selection in episode {row.episode} of "
                                 f"{row.env}, seed {row.seed}", out / "fig_selection")
        part.files += [out / "fig_selection.png", out / "fig_selection.pdf"]
        part.lines += ["", f"### The selection pattern of one {record.md_names[row.algo]} episode", "",
                       "![selection](fig_selection.png) ([PDF](fig_selection.pdf))"]
    return part
