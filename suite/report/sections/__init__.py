"""The report's sections, one module each: `write(record, out) -> Part` computes from the record
(`suite.report.record`), writes its own files into `out` and returns its Markdown for the README.
`suite.report.build.SECTIONS` puts them in the order a reader needs them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Part:
    """One section's share of a report: its README lines, the files it wrote, and what it could not show
    (task → the methods, by display name, it has no finished run of: the report lists them at its end)."""
    lines: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    lacks: dict[str, list[str]] = field(default_factory=dict)
