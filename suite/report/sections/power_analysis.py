"""What more seeds would resolve: the power of the suite's own verdict rule per question (suite.report.power)."""

from __future__ import annotations

from pathlib import Path

from suite.report import power
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


def shows(record: Record) -> bool:
    """Not for a profile that measures nothing (smoke): what more seeds would resolve says nothing there."""
    return of_the_experiment(record) and record.experiment.profile.measures


def write(record: Record, out: Path) -> Part:
    lines, files = power.section(record.experiment, record.planned(record.scores), record.run_hours, record.md_names,
                                 record.task_names, out)
    return Part(lines, files)
