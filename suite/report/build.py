"""Assemble a report directory from the results store: read only, never re-run anything.

What the report shows is the experiment's (`experiments/*.toml`): Table 1 per matrix block, the figures
it lists (each a row of panels), the claims and comparisons it names, and the statistics beyond the paper.
The stores are read once into a record (`suite.report.record`); each section computes from it, writes its
files and its Markdown (`suite.report.sections`); the report is written whole or not at all
(`suite.report.staging`). Any other finished run of the profile is listed, never silently dropped.
"""

from __future__ import annotations

from pathlib import Path

from suite.matrix.experiment import Experiment
from suite.report import record as records
from suite.report import staging, verdicts
from suite.run import store
from suite.report.record import Record
from suite.report.sections import (agent_figures, aggregates, claims, code_identity, comparisons, design,
                                   experiment_figures, header, milestones, missing, others, power_analysis, speed,
                                   table1)

SECTIONS = (header, claims, milestones, design, table1, experiment_figures, aggregates, comparisons, agent_figures,
            power_analysis, speed, others, code_identity, missing)
"""The README's sections in the order a reader needs them: what was measured, what it found (the claims, the
factorial, the results table), the figures and the statistics beyond the paper, then what more seeds would
resolve and the provenance; the missing runs close it, before the list of files. Each says whether it shows."""


def read_stored(results: Path | list[Path], experiment: Experiment) -> Record:
    """What a report of `experiment` is computed from, read from one store or several."""
    stores = [Path(results)] if isinstance(results, (str, Path)) else [Path(r) for r in results]
    return records.read(stores, experiment)


def build_report(results: Path | list[Path], experiment: Experiment, out: Path) -> list[Path]:
    """The report of `experiment` from one results store or several (read together as one: e.g. the stores
    that each learning check wrote); returns the files written."""
    staging.check_out(Path(out))
    record = read_stored(results, experiment)
    try:
        record.earlier_looks = verdicts.read_looks(Path(out))
    except verdicts.UnreadableLooks as error:
        store.warn(str(error))
        record.looks_known = False
    with staging.staged(Path(out)) as folder:
        written = write(record, folder)
    return [Path(out) / path.relative_to(folder) for path in written]


def write(record: Record, out: Path) -> list[Path]:
    """Every section that has something to show into `out`, then the README that indexes them."""
    parts = [section.write(record, out) for section in SECTIONS if section.shows(record)]
    files = [path for part in parts for path in part.files] + [out / "README.md"]
    lines = [line for part in parts for line in part.lines]
    lines += ["", "## Files", ""] + [f"- `{path.relative_to(out)}`" for path in files]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    return files
