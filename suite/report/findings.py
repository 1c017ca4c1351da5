"""What more than one section of a report shows, computed once per report from its record (memoised on it,
`Record.derived`): the sections import these, never one another, and render them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from suite.report import aggregate, compare, identity, tables
from suite.report.record import Record, x_of


@dataclass
class Aggregates:
    summary: pd.DataFrame           # one row per (kind of task, method)
    groups: dict                    # kind → (its summary, its performance profiles)
    improvements: dict              # (method, baseline) → P(method > baseline), averaged over tasks
    left_out: list[str]             # tasks without fixed normalisation points
    thresholds: np.ndarray


def _aggregates(record: Record) -> Aggregates:
    experiment = record.experiment
    scores = record.planned(record.scores)
    by_kind: dict[str, list[str]] = {}
    for name in experiment.method_names():
        by_kind.setdefault(experiment.methods[name].kind, []).append(name)
    per_kind, left_out = {}, []
    for kind, methods in by_kind.items():
        chosen = scores[scores.algo.isin(methods)]
        normalised, without = aggregate.normalise(chosen) if not chosen.empty else (chosen, [])
        left_out += without
        per_kind[kind] = (methods, normalised)
    top = max([1.0, *(n["normalised"].max() for _, n in per_kind.values() if not n.empty)])
    thresholds = np.linspace(0, top, 51)          # a score may pass the reference (1): the profile shows it
    groups, frames, improvements = {}, [], {}
    for kind, (methods, normalised) in per_kind.items():
        if normalised.empty:
            groups[kind] = (pd.DataFrame(columns=["algo", "iqm", "ci_low", "ci_high"]), {})
            continue
        summary = aggregate.summary(normalised)
        summary.insert(0, "group", kind)
        frames.append(summary)
        groups[kind] = (summary, aggregate.performance_profile(normalised, thresholds))
        for better, baseline in experiment.compare:
            if better in methods and baseline in methods:
                improvements[better, baseline] = aggregate.probability_of_improvement(normalised, better, baseline)
    summary = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    return Aggregates(summary, groups, improvements, left_out, thresholds)


def aggregates(record: Record) -> Aggregates:
    """Final scores normalised per task and aggregated per kind of task (IQM, profiles, improvement)."""
    return record.derived(_aggregates)


def _comparisons(record: Record) -> pd.DataFrame:
    scores, pairs = record.planned(record.scores), record.experiment.compare
    raw = pd.concat([compare.per_task(scores, better, baseline) for better, baseline in pairs],
                    ignore_index=True) if not scores.empty and pairs else pd.DataFrame()
    return compare.adjusted(raw)


def comparisons(record: Record) -> pd.DataFrame:
    """The table's rows, one family (Holm over all of them)."""
    return record.derived(_comparisons)


def _run_versions(record: Record) -> tuple:
    return identity.version_sets(record.planned(record.done))


def run_versions(record: Record) -> tuple:
    """`identity.version_sets` of the experiment's finished runs, read once per report (claims quote it too)."""
    return record.derived(_run_versions)


def _cells_per_table(record: Record) -> list[dict]:
    return tables.joined([tables.table1(record.evaluations, block.envs, block.methods, x_of(block.envs))
                          for block in record.experiment.matrix])


def cells_per_table(record: Record) -> list[dict]:
    """The measured cells, one dict per matrix block's table (`tables.joined`)."""
    return record.derived(_cells_per_table)
