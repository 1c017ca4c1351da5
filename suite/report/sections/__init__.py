"""The report's sections, one module each, every one with the same two functions: `shows(record) -> bool`, whether
it has anything to show for this record, and `write(record, out) -> Part`, which computes from the record
(`suite.report.record`, `suite.report.findings`), writes its own files into `out` and returns its Markdown for the
README. `suite.report.build.SECTIONS` puts them in the order a reader needs them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Part:
    """One section's share of a report: its README lines and the files it wrote."""
    lines: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)


def of_the_experiment(record) -> bool:
    """`shows` of a section about the experiment's own runs: a record holding none of them (only the profile's
    other finished runs) gets no empty tables."""
    return record.holds_experiment


def always(record) -> bool:
    """`shows` of a section every report has (its opening, the other finished runs)."""
    return True
