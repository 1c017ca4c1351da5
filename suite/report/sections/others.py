"""Finished runs of the profile that the experiment does not plan: listed with their Table 1 cells, so that a
run outside the experiment is never silently dropped (and never enters its statistics)."""

from __future__ import annotations

from pathlib import Path

from suite.report import tables
from suite.report.metrics import of_method
from suite.report.record import Record, planned_pairs, x_of
from suite.report.sections import Part, always


shows = always


def write(record: Record, out: Path) -> Part:
    extra = sorted({(r.env, r.algo) for r in record.done.itertuples()} - set(planned_pairs(record.experiment)))
    if not extra or record.evaluations.empty:
        return Part()
    cells = {(env, method): tables.max_average_return(of_method(record.evaluations, env, method), x_of([env]))
             for env, method in extra}
    return Part(["## Other finished runs of this profile (not in the experiment)", "",
                 "Max Average Return, as in Table 1: a cell names its seeds, and its budget where it differs from "
                 "the paper's.", "", tables.render(cells, record.md_names, record.task_names, "markdown",
                                                    record.experiment.profile.measures)])
