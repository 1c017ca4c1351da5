"""The experiment's two-factor design, where it has one: the grid of final scores and each factor's effect
(suite.report.factorial)."""

from __future__ import annotations

from pathlib import Path

from suite.report import factorial
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


def shows(record: Record) -> bool:
    return of_the_experiment(record) and record.experiment.factorial is not None


def write(record: Record, out: Path) -> Part:
    design = record.experiment.factorial
    return Part(factorial.section(design, record.planned(record.scores), record.planned(record.episodes),
                                  record.md_names, record.budget_text(design.env)))
