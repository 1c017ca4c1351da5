"""`suite status`: the state of every stored run, or of an experiment's planned runs."""

from __future__ import annotations

import json
from pathlib import Path

from rich.markup import escape
from rich.table import Table

from suite.core.names import one_line

from suite.cli.common import console
from suite.report.words import plural
from suite.run import store
from suite.run.state import RunState


def add_parser(commands) -> None:
    status = commands.add_parser("status", help="the state of every stored run (at any depth), or of an "
                                                "experiment's planned runs (--experiment)")
    status.add_argument("--results", type=Path, default=Path("results"), help="results directory (default ./results)")
    status.add_argument("--experiment", default=None, metavar="FILE|NAME",
                        help="show this experiment's planned runs, conflicts included")
    status.add_argument("--profile", default=None, help="with --experiment: another profile than its own")
    status.add_argument("--format", choices=("table", "json"), default="table",
                        help="table (default): a summary per store and the runs going on or failed; json: every run")
    status.add_argument("--full", action="store_true", help="with the table format: every run, one row each")


ATTENTION = (RunState.RUNNING, RunState.STALE, RunState.FAILED, RunState.CORRUPT, RunState.STOPPED)
"""States listed run by run in the summary: what is going on, and what needs a hand."""
LISTED = 20
"""Runs listed by name in the summary at most (the rest are counted): with the per-store lines it fits a screen."""


def run(args) -> int:
    if args.experiment:
        return _status_of_experiment(args)
    runs = store.load_runs(args.results, nested=True)
    if args.format == "json":
        print(runs.to_json(orient="records", indent=2))
    elif runs.empty:
        console.print(f"no runs under {args.results}")
    elif args.full:
        console.print(_run_table(runs, args.results))
    else:
        _summary(runs, args.results)
    return 1 if not runs.empty and (runs["state"] == RunState.FAILED).any() else 0


def _run_table(runs, results: Path, title: str | None = None) -> Table:
    table = Table("run", "state", "progress", "steps/s", "reason", title=title, title_justify="left")
    for row in runs.itertuples():
        done = row.episodes if row.unit == "episodes" else row.env_steps
        table.add_row(escape(one_line(str(Path(row.path).relative_to(results)))), escape(one_line(str(row.state or RunState.NEW))),
                      f"{done or 0}/{row.budget} {row.unit}",
                      f"{row.steps_per_second:.0f}" if row.steps_per_second == row.steps_per_second
                      and row.steps_per_second else "-", escape(one_line(str(row.reason or ""))))
    return table


STORE_DEPTH = 2
"""Folders of --results that name a store in the summary: deeper ones (a study's many variants) are counted
in their folder at this depth."""


def store_of(path: str, results: Path) -> str:
    """The store a run is counted in: its directory above <env>/<method>/seed-<n>, relative to --results,
    at most STORE_DEPTH folders deep."""
    parts = Path(path).relative_to(results).parts[:-3][:STORE_DEPTH]
    return "/".join(parts) or "."


def _summary(runs, results: Path) -> None:
    """One line per store (its runs counted by state), then the runs that are going on or need a hand."""
    runs = runs.assign(store=[store_of(p, results) for p in runs.path], state=runs.state.fillna(RunState.NEW))
    states = [s for s in RunState if s in set(runs.state)]
    table = Table("store", "runs", *states, title=f"{plural(len(runs), 'run')} under {results}",
                  title_justify="left")
    for name, group in runs.groupby("store", sort=True):
        counts = group.state.value_counts()
        table.add_row(name, str(len(group)), *(str(counts.get(s, "")) for s in states))
    console.print(table)
    attention = runs[runs.state.isin(ATTENTION)]
    if not attention.empty:
        order = {state: i for i, state in enumerate(ATTENTION)}
        attention = attention.assign(rank=attention.state.map(order)).sort_values(["rank", "path"])
        console.print(_run_table(attention.head(LISTED), results, title="going on, or needing a hand"))
        if len(attention) > LISTED:
            console.print(f"... and {len(attention) - LISTED} more", highlight=False)
    console.print("a store is a folder of runs (<results>/<profile>/ or a study's folder): it holds the runs of every "
                  "experiment that uses its profile; one experiment's runs: suite status --experiment NAME; every "
                  "run: suite status --full (or --format json)", highlight=False)


def _status_of_experiment(args) -> int:
    """The experiment's planned runs with their stored state, `conflict` included (reads only)."""
    from suite.matrix import experiment
    from suite.matrix.plan import plan
    chosen = experiment.load(args.experiment).with_profile(args.profile)
    runs = plan(chosen, args.results)
    rows = []
    for run in runs:
        status = store.read_status(run.key.directory(args.results)) or {}
        done = status.get("episodes" if run.spec.plan.unit == "episodes" else "env_steps", 0)
        # the plan counts a run in progress as partial (what a matrix would resume); here it is going on
        going_on = run.state == RunState.PARTIAL and status.get("state") == RunState.RUNNING and store.alive_here(status)
        rows.append({"run": str(run.key.directory(args.results).relative_to(args.results)),
                     "state": RunState.RUNNING if going_on else run.state,
                     "progress": f"{done}/{run.spec.plan.budget} {run.spec.plan.unit}",
                     "wall_time_s": status.get("wall_time_s"), "reason": status.get("reason") or ""})
    if args.format == "json":
        print(json.dumps(rows, indent=2))
    else:
        table = Table("run", "state", "progress", "wall time", "reason")
        for row in rows:
            wall = f"{row['wall_time_s'] / 60:.1f} min" if row["wall_time_s"] else "-"
            table.add_row(row["run"], row["state"], row["progress"], wall, str(row["reason"]))
        console.print(table)
        counts = {}
        for row in rows:
            counts[row["state"]] = counts.get(row["state"], 0) + 1
        console.print(f"experiment {chosen.name}, profile {chosen.profile.name}: "
                      f"{plural(len(rows), 'planned run')}; "
                      + ", ".join(f"{n} {state}" for state, n in sorted(counts.items())))
    return 1 if any(r["state"] in (RunState.FAILED, RunState.CONFLICT) for r in rows) else 0

