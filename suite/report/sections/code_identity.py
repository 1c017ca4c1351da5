"""Which code and which package versions computed the runs (suite.report.identity)."""

from __future__ import annotations

from pathlib import Path

from suite.report import identity
from suite.report.findings import comparisons, run_versions
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


shows = of_the_experiment


def write(record: Record, out: Path) -> Part:
    experiment, done = record.experiment, record.planned(record.done)
    lines = identity.section(done, experiment.method_names(), experiment.envs(), record.md_names, record.task_names)
    tests = [(c.env, c.method, c.baseline) for c in experiment.claims] + [
        (r.env, r.method, r.baseline) for r in comparisons(record).itertuples()]
    return Part(lines + identity.versions_section(done, run_versions(record), tests, record.md_names,
                                                  record.task_names))
