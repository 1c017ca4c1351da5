"""`suite report`: an experiment's tables, figures and statistics from the stored runs."""

from __future__ import annotations

import time
from pathlib import Path

from suite.cli.common import console


def add_parser(commands) -> None:
    report = commands.add_parser("report", help="the paper's table and figures from stored runs")
    report.add_argument("--results", type=Path, nargs="+", default=[Path("results")], metavar="DIR",
                        help="results directory (default ./results); several are read together as one store")
    report.add_argument("--experiment", default=None, metavar="FILE|NAME",
                        help="report this experiment's methods and environments (default: paper)")
    report.add_argument("--profile", default=None,
                        help="which profile's runs to report (default: the experiment's, quick for the paper's)")
    report.add_argument("--out", type=Path, default=None,
                        help="output directory (default reports/<profile>/ for the paper's experiment, "
                             "reports/<experiment>/ otherwise)")


def run(args) -> int:
    from suite.matrix import experiment
    from suite.report.build import build_report
    from suite.report.staging import check_out
    chosen = experiment.load(args.experiment).with_profile(args.profile)
    out = args.out or Path("reports") / chosen.report_dir_name()
    check_out(out)
    started = time.monotonic()
    written = build_report(args.results, chosen, out)
    console.print(f"report of experiment {chosen.name}, profile {chosen.profile.name}, from "
                  + ", ".join(str(results.resolve()) for results in args.results))
    console.print(f"{len(written)} files in {time.monotonic() - started:.1f} s; the index is {(out / 'README.md').resolve()}")
    return 0

