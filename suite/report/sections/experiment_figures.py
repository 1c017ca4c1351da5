"""The figures the experiment lists, in its order, each drawn by its kind (suite.report.kinds)."""

from __future__ import annotations

from pathlib import Path

from suite.report import figures, kinds
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment

BANDS = ("Each curve is the mean over seeds at every point all of its seeds reached, shaded ± one sample standard "
         "deviation across seeds (ddof 1, as in the tables; none with one seed) cut to the range of the seeds' own "
         "values there (a band never shows a return no run had), of the evaluation return on "
         "continuous tasks and of the training return, smoothed, on discrete ones; the legend gives each method's "
         "number of seeds.")


def shows(record: Record) -> bool:
    """An experiment that lists no figure gets no empty heading."""
    return of_the_experiment(record) and bool(record.experiment.figures)


def write(record: Record, out: Path) -> Part:
    part = Part(["## Figures", "", BANDS, ""])
    notes = []
    for figure in record.experiment.figures:
        drawn = kinds.drawer(figure.kind)(record, figure, out / figure.name)
        notes += drawn.notes
        part.lines += [f"### {figure.title}", ""]
        if figure.metric is not None:
            part.lines += [f"Not the return: episodes.csv's `{figure.metric}` per training episode, smoothed over "
                           f"{figures.SMOOTHING} episodes, by episode; a method whose runs do not log it is named in "
                           "its panel.", ""]
        part.lines += [f"![{figure.name}]({figure.name}.png) ([PDF]({figure.name}.pdf))", ""]
        part.lines += [drawn.caption, ""] if drawn.caption else []
        part.files += [out / f"{figure.name}.png", out / f"{figure.name}.pdf"]
    part.lines += notes
    return part
