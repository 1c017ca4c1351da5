"""`suite run --all`: plan the matrix, show it (--dry-run) or run what is left with a live display."""

from __future__ import annotations

import json
import time
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from suite.cli.progress import progress_bar
from suite.cli.run import run_request
from suite.core import config as cfg
from suite.core.errors import UsageError
from suite.envs.registry import profiles
from suite.matrix import experiment
from suite.matrix.executors import LocalExecutor, RayExecutor
from suite.matrix.plan import DEFAULT_RATES, estimate, plan
from suite.report.words import plural
from suite.run import store
from suite.run.deadline import EXIT_TIME_LIMIT, Deadline
from suite.run.rundir import RunDir
from suite.run.runner import config_differences, conflict_message
from suite.run.state import ENDED, FINISHED, RETRIED, TO_RUN, RunState


def run_matrix(args, console: Console, errors: Console) -> int:
    if args.algo or args.env or args.name:
        raise UsageError("--all runs the matrix: filter it with --algos and --envs, not --algo, --env or --name")
    if args.steps is not None or args.episodes is not None:
        raise UsageError("--all takes its budgets from the profile; --steps and --episodes are for single runs")
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    deadline = Deadline.after(args.time_limit) if args.time_limit else None
    seeds = [s for group in args.seed for s in group] if args.seed else None
    chosen = experiment.load(args.experiment).with_profile(args.profile)
    runs = plan(chosen, args.results, args.algos, args.envs, seeds,
                run_request(args, cfg.parse_assignments(args.overrides)))
    table = estimate(runs, args.results)
    conflicts = [r for r in runs if r.state == RunState.CONFLICT]
    if args.dry_run:
        print_plan(table, chosen, args, console)
        _print_conflicts(conflicts, args.results, errors)
        return 0
    todo = [r.spec for r in runs if r.state in TO_RUN or (r.state in RETRIED and args.retry_failed)]
    skipped_failed = [r for r in runs if r.state in RETRIED and not args.retry_failed]
    console.print("[bold]resolved configuration[/] per algorithm (every run's full configuration is stored in its "
                  "config.json)")
    for algo, spec in {r.spec.key.algo: r.spec for r in runs if r.state != RunState.CONFLICT}.items():
        settings = " ".join(f"{key}={json.dumps(value, separators=(',', ':'))}"
                            for key, value in cfg.to_dict(spec.config).items())
        console.print(f"  {algo}: {settings}", highlight=False, soft_wrap=True)
    console.print(f"[bold]matrix[/] experiment {chosen.name}, profile {chosen.profile.name}: "
                  f"{plural(len(runs), 'run')}, "
                  f"{len(todo)} to run ({(table.state == 'done').sum()} done, {len(skipped_failed)} failed and "
                  f"skipped, {len(conflicts)} in conflict and left alone), "
                  f"executor {args.executor}, workers {args.workers}, results {args.results.resolve()}")
    executor = (RayExecutor(args.ray_address) if args.executor == "ray" else LocalExecutor(args.workers))
    completed = _run_with_display(executor, todo, args.results, console, args.retry_failed, deadline)
    return _summary(runs, chosen, args, console, errors, completed, deadline, executor.refused)


def _print_conflicts(conflicts, results: Path, errors: Console) -> None:
    for run in conflicts:
        errors.print(f"[red]conflict[/] {run.key}: " + conflict_message(run.spec, results,
                                                                      config_differences(run.spec, results)),
                     highlight=False, soft_wrap=True)


def print_plan(table, chosen, args, console: Console) -> None:
    view = Table("env", "algo", "seed", "budget", "state", "rate (units/s)", "core-h left")
    for row in table.itertuples():
        view.add_row(row.env, row.algo, str(row.seed), f"{row.budget} {row.unit}", row.state,
                     f"{row.rate:.1f} ({row.rate_source})", f"{row.core_seconds / 3600:.2f}")
    console.print(view)
    core_hours = table.core_seconds.sum() / 3600
    excluded = "".join(f" but {name}" for name, row in profiles().items() if not row.rates_stand_in)
    console.print(f"experiment {chosen.name}, profile {chosen.profile.name}: {plural(len(table), 'run')}; "
                  f"estimated compute left: {core_hours:.1f} core-hours "
                  f"(about {core_hours / args.workers:.1f} h on {args.workers} workers). Rates are measured "
                  f"from finished runs in {args.results} where they exist (the same method, else the same "
                  f"algorithm; the same profile, else any other{excluded}), else the defaults "
                  f"{DEFAULT_RATES['continuous']:.0f} env steps/s (continuous) and "
                  f"{DEFAULT_RATES['discrete']:.0f} episodes/s (discrete) per core. Nothing was written.")


def live_progress(status: dict, unit: str, since: float) -> int | None:
    """A running run's progress in its budget's unit, from a status written since `since` (None otherwise): a
    killed run's last status still says `running`, ahead of the checkpoint its resume rewinds to, until the
    resumed process writes its own."""
    if status.get("state") != RunState.RUNNING or status.get("updated", 0) < since:
        return None
    return status.get("episodes" if unit == "episodes" else "env_steps", 0)


def _run_with_display(executor, todo, results: Path, console: Console, retry: bool, deadline) -> bool:
    progress = progress_bar(console)
    overall = progress.add_task("all runs", total=len(todo), unit="runs")
    tasks: dict = {}
    started = time.time()          # a status written before this matrix (an earlier one's) is not its progress

    def tick(active) -> None:
        active_keys = {spec.key for spec in active}
        for spec in active:
            done = live_progress(store.read_status(spec.key.directory(results)) or {}, spec.plan.unit, started)
            if done is None:
                continue
            if spec.key not in tasks:
                tasks[spec.key] = progress.add_task(f"  {spec.key.env}/{spec.key.algo}/seed-{spec.key.seed}",
                                                    total=spec.plan.budget, unit=spec.plan.unit)
            progress.update(tasks[spec.key], completed=done)
        for key in [k for k in tasks if k not in active_keys]:
            progress.remove_task(tasks.pop(key))
        finished = sum(status.get("state") in ENDED and status.get("updated", 0) >= started
                       for status in ((store.read_status(s.key.directory(results)) or {}) for s in todo))
        progress.update(overall, completed=finished)

    with progress:
        completed = executor.run(todo, results, tick, retry, deadline)
        tick([])
    return completed


def _refusal(run, results: Path) -> str | None:
    """Why the suite refuses to write this run (a link or a special file in its directory; a file shared with
    another, unless it is finished and so never written), None where it does not."""
    path = run.key.directory(results)
    try:
        store.check_run_tree(results, path)
        if run.state not in FINISHED and path.is_dir():
            store.check_not_shared(path)
    except store.UnsafeRunDir as error:
        return str(error)
    return None


def _summary(runs, chosen, args, console: Console, errors: Console, completed: bool, deadline=None,
             refused: dict | None = None) -> int:
    refused = refused or {}
    states = {}
    failed = []
    for run in runs:
        why = refused.get(run.key) or _refusal(run, args.results)
        if why is not None:                      # a link or a shared file: nothing of it was written
            states["refused"] = states.get("refused", 0) + 1
            failed.append((run.key, f"refused: {why}"))
            continue
        run_dir = RunDir(run.key.directory(args.results))
        stored = run.state != RunState.CONFLICT and (run.state != RunState.NEW or completed)   # ran, or held files
        if run_dir.gone() and (stored or run_dir.path.exists()):
            states["gone"] = states.get("gone", 0) + 1
            failed.append((run.key, f"its run directory {run_dir.path} (or its config.json) disappeared while the "
                                    "matrix ran: nothing of it is stored"))
            continue
        status = store.read_status(run_dir.path) or {}
        state = RunState.CONFLICT if run.state == RunState.CONFLICT else run_dir.state()
        states[state] = states.get(state, 0) + 1
        if state in RETRIED:
            failed.append((run.key, f"{state}: {status.get('reason')}"))
    console.print("states: " + ", ".join(f"{n} {s}" for s, n in sorted(states.items())))
    for key, reason in failed:
        errors.print(f"[red]failed[/] {key}: {escape(reason)}", highlight=False, soft_wrap=True)
    if failed:
        errors.print("run the same command with --retry-failed to run these again (a corrupt run from its last good "
                     "checkpoint, else from zero)", highlight=False)
    _print_conflicts([r for r in runs if r.state == RunState.CONFLICT], args.results, errors)
    left = states.get(RunState.STOPPED, 0) + states.get(RunState.NEW, 0)
    timed_out = completed and deadline is not None and left > 0
    if timed_out:
        console.print(f"time limit ({args.time_limit:.0f} s): {plural(left, 'run')} stopped or not started, every "
                      "one resumable; run the same command again to continue")
    if not completed:
        console.print("stopped on request: every run is resumable; run the same command again to continue")
    console.print(f"results in {args.results.resolve()}/{chosen.profile.name}/")
    if failed or states.get(RunState.CONFLICT):
        return 1
    return EXIT_TIME_LIMIT if timed_out else (0 if completed else 130)
