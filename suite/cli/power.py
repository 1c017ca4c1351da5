"""`suite power`: how many seeds each of an experiment's questions needs before its verdict can resolve."""

from __future__ import annotations

import json
from pathlib import Path

from suite.cli.common import console
from suite.core.errors import UsageError


def add_parser(commands) -> None:
    power = commands.add_parser("power", help="the power of each claim's, comparison's and effect's verdict at "
                                              "more seeds, from the stored runs (a simulation)")
    power.add_argument("--experiment", default=None, metavar="FILE|NAME", help="the experiment (default: paper)")
    power.add_argument("--results", type=Path, nargs="+", default=[Path("results")], metavar="DIR",
                       help="results directory (default ./results); several are read together as one store")
    power.add_argument("--target", type=float, default=0.8, help="the power a question should reach")
    power.add_argument("--max-seeds", type=int, default=20, help="the most seeds per method to simulate")
    power.add_argument("--simulations", type=int, default=None,
                       help="simulated families per number of seeds (default: suite/report/power.py SIMULATIONS)")
    power.add_argument("--calibrate", type=int, default=None, metavar="N",
                       help="check the model instead: its predicted power at N seeds a method beside the rate at "
                            "which the report's rule resolves each question on N-seed subsets of the stored seeds")
    power.add_argument("--subsets", type=int, default=200, help="subsets drawn per question for --calibrate")
    power.add_argument("--format", choices=("table", "json"), default="table")


def run(args) -> int:
    from suite.matrix import experiment
    from suite.report import power
    from suite.report.build import read_stored
    if not 0 < args.target < 1:
        raise UsageError(f"--target must lie between 0 and 1 (a probability), got {args.target}")
    if not 3 <= args.max_seeds <= 50:
        raise UsageError(f"--max-seeds must be from 3 (the fewest a verdict takes) to 50, got {args.max_seeds}")
    simulations = power.SIMULATIONS if args.simulations is None else args.simulations
    if not 10 <= simulations <= 100_000:
        raise UsageError(f"--simulations must be from 10 to 100000, got {simulations}")
    chosen = experiment.load(args.experiment)
    stored = read_stored(args.results, chosen)
    scores = stored.planned(stored.scores)
    if args.calibrate is not None:
        return _calibrate(args, chosen, scores, simulations, stored)
    table = power.analyse(scores, power.questions(chosen, scores), args.max_seeds, args.target,
                          stored.run_hours, simulations)
    if table.empty:
        raise UsageError(f"experiment {chosen.name!r} has no claims, comparisons or factorial to analyse")
    if args.format == "json":
        print(json.dumps(power.records(table), indent=2))
        return 0
    console.print(f"power of experiment {chosen.name} ({simulations} simulated families per number of seeds, "
                  f"target {args.target:g}, model: {power.MODEL})", highlight=False)
    console.print("\n".join(power.render(table, stored.names, stored.task_names, args.target, args.max_seeds)),
                  highlight=False, markup=False)
    return 0


def _calibrate(args, chosen, scores, simulations: int, stored) -> int:
    from suite.report import power
    from suite.report.compare import MIN_SEEDS
    if args.calibrate < MIN_SEEDS:
        raise UsageError(f"--calibrate takes a number of seeds from {MIN_SEEDS} (the fewest a verdict takes), got "
                         f"{args.calibrate}")
    if not 10 <= args.subsets <= 10_000:
        raise UsageError(f"--subsets must be from 10 to 10000, got {args.subsets}")
    table = power.calibration(scores, power.questions(chosen, scores), args.calibrate, args.subsets, simulations)
    if table.empty:
        raise UsageError(f"no question of experiment {chosen.name!r} has more than {args.calibrate} stored seeds of "
                         "both methods: calibrate at a smaller N, or store more seeds")
    if args.format == "json":
        print(json.dumps(table.to_dict("records"), indent=2))
        return 0
    console.print(power.render_calibration(table, stored.names, stored.task_names), highlight=False, markup=False)
    return 0
