"""The figure kinds an experiment's [[figures]] may ask for, each drawn from the report's record
(registered in suite/data/figure_kinds.toml, which experiment files are checked against)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pandas as pd

from suite.envs.registry import env_spec
from suite.matrix.experiment import Figure, figure_kinds
from suite.report import figures
from suite.report.metrics import of_method
from suite.report.record import Record


@dataclass
class Drawn:
    """What a drawn figure tells the report beside its picture: a caption under it where it shows less than its
    title says, and any Markdown the README shows after the figures (a table of what the figure plots)."""
    notes: list[str] = field(default_factory=list)
    caption: str = ""


def drawer(kind: str) -> Callable[[Record, Figure, Path], Drawn]:
    """The registered function that draws `kind`."""
    module, _, name = figure_kinds()[kind]["draw"].partition(":")
    return getattr(importlib.import_module(module), name)


def curves(record: Record, figure: Figure, path: Path) -> Drawn:
    discrete = all(env_spec(env).kind == "discrete" for env in figure.envs)
    source = record.episodes if discrete or figure.metric is not None else record.evaluations
    panels = [(env, record.task_names[env]) for env in figure.envs]
    data = {env: {m: of_method(source, env, m) for m in figure.methods} for env in figure.envs}
    figures.curves_figure(panels, data, record.names, record.colours, "discrete" if discrete else "continuous",
                          figure.title, path, figure.metric, milestones=record.experiment.milestones)
    return Drawn()


def final_scores(record: Record, figure: Figure, path: Path) -> Drawn:
    figures.final_scores_figure(
        [(env, record.task_names[env]) for env in figure.envs], record.scores, list(figure.methods), record.names,
        record.colours, figure.title, {env: record.budget_text(env) for env in figure.envs}, path)
    return Drawn()


def episodes_to_max(record: Record, figure: Figure, path: Path) -> Drawn:
    env = figure.envs[0]
    name, max_return = record.task_names[env], env_spec(env).max_return
    to_max = record.done[record.done.env == env][["algo", "seed", "episodes_to_max_return"]].copy()
    to_max["episodes_to_max_return"] = pd.to_numeric(to_max["episodes_to_max_return"])
    figures.cliffwalking_figure({m: of_method(record.episodes, env, m) for m in figure.methods}, to_max,
                                record.names, record.colours, max_return, name, path)
    lines = [f"### {name}: training episodes until the return first reached {max_return:g}", "",
             "| method | seeds that reached it | episodes, per seed (— never) |", "|---|---|---|"]
    for method in figure.methods:
        runs = to_max[to_max.algo == method].sort_values("seed")
        values = ", ".join(f"{int(v)}" if pd.notna(v) else "—" for v in runs["episodes_to_max_return"])
        lines.append(f"| {record.md_names[method]} | {int(runs['episodes_to_max_return'].notna().sum())} of "
                     f"{len(runs)} | {values or 'no finished run'} |")
    caption = ("" if to_max["episodes_to_max_return"].notna().any() else
               f"No run reached a training return of {max_return:g}: the figure is the smoothed training return "
               "alone (exploring episodes, below what the greedy policy scores in Table 1).")
    return Drawn(lines + [""], caption)
