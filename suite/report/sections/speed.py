"""How fast each method ran: the median of its finished runs' recorded environment steps per second."""

from __future__ import annotations

from pathlib import Path

from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment


shows = of_the_experiment


def write(record: Record, out: Path) -> Part:
    done = record.planned(record.done)
    speed = done.groupby("algo")["steps_per_second"].median().rename("median env steps/s").reset_index()
    speed.to_csv(out / "steps_per_second.csv", index=False)
    lines = []
    if not speed.empty:
        lines += ["", "### Speed", "", "The median over each method's finished runs of the environment steps per second "
                  "of wall time that each run recorded (a run that shared its machine with others, as a study's runs "
                  "do, records less than it would alone; `benchmarks/` measures speed).", "",
                  "| method | median env steps/s |", "|---|---|"]
        lines += [f"| {record.md_names.get(r.algo, r.algo)} | {r[2]:.1f} |" for r in speed.itertuples()]
    return Part(lines + [""], [out / "steps_per_second.csv"])
