"""The `suite` command line (argparse, as rl-baselines3-zoo users know it: `--set a=1 b=2` takes
several assignments after one flag, which argparse's nargs supports and click's options do not).

Exit status: 0 success, 1 a run failed, 2 bad input (nothing written).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from suite.core import config as cfg
from suite.run import store
from suite.core.errors import UsageError
from suite.cli.progress import progress_bar
from suite.cli.view import add_view_parser, add_viewer_arguments, cmd_view, viewer_options

DESCRIPTION = """\
A benchmark suite for "Context-aware Active Multi-Step Reinforcement Learning": it trains the paper's
method (amtd, active-ac) beside TD3, DDPG, actor-critic, REINFORCE and DQN on the paper's eleven
environments and any gymnasium id, stores every run with its configuration and provenance, resumes any
run exactly after a crash, runs experiments (experiments/*.toml) on local processes or Ray, tunes with
Optuna, and turns the stored runs into the paper's table and figures. Exit status: 0 success, 1 a run
failed, 2 bad input (nothing written). `suite COMMAND --help` describes each command."""


class _Help(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown after every option's help; descriptions keep their line breaks."""

# Wide enough for the tables and the progress line when writing to a log file instead of a terminal.
console = Console(width=None if sys.stdout.isatty() else 160)
errors = Console(stderr=True, width=None if sys.stderr.isatty() else 160)


def _seeds(text: str) -> list[int]:
    """'0', '0,2,5' or '0-4' → a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                first, last = (int(p) for p in part.split("-", 1))
                if last < first:
                    raise ValueError
                seeds.extend(range(first, last + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid seeds {text!r}: use 0, 0,1,2 or 0-4") from None
    if any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"invalid seeds {text!r}: seeds are >= 0")
    return seeds


def _names(text: str) -> list[str]:
    return [name.strip() for name in text.split(",") if name.strip()]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="suite", description=DESCRIPTION, formatter_class=_Help)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    original = commands.add_parser
    commands.add_parser = lambda *a, **k: original(*a, formatter_class=_Help, **k)   # defaults in every --help

    run = commands.add_parser("run", help="train one algorithm on one environment, or the whole matrix (--all)")
    run.add_argument("--algo", help="algorithm name (suite list algos)")
    run.add_argument("--env", help="environment id (suite list envs, or any gymnasium id)")
    run.add_argument("--seed", "--seeds", dest="seed", type=_seeds, nargs="+", default=None,
                     help="seeds: 0 1 2, 0,1,2 or 0-4 (default: 0 for one run, the profile's seeds for --all)")
    run.add_argument("--profile", default=None,
                     help="smoke, quick or paper (suite list profiles); default: quick for one run, the "
                          "experiment's own for --all")
    run.add_argument("--name", default=None, metavar="METHOD",
                     help="store the run as a named variant of --algo (with its --set overrides) under "
                          "<results>/<profile>/<env>/METHOD/, beside the algorithm's own runs")
    run.add_argument("--display", default=None, help="the variant's name in reports (default: --name)")
    budget = run.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=int, help="budget in environment steps (continuous tasks)")
    budget.add_argument("--episodes", type=int, help="budget in episodes (discrete tasks)")
    run.add_argument("--results", type=Path, default=Path("results"), help="results directory (default ./results)")
    run.add_argument("--device", default="auto", help="auto, cpu or cuda")
    run.add_argument("--threads", type=int, default=1, help="torch threads per run (default 1)")
    run.add_argument("--checkpoint-every", type=float, default=60.0, metavar="SECONDS",
                     help="checkpoint at the first episode end after this many seconds (default 60)")
    run.add_argument("--set", dest="overrides", nargs="+", action="extend", default=[], metavar="KEY=VALUE",
                     help="override config fields, e.g. --set batch_size=256 actor_hidden=[256,256]; with --all "
                          "a key applies to every selected algorithm that has it")
    run.add_argument("--env-kwargs", nargs="+", action="extend", default=[], metavar="KEY=VALUE",
                     help="keyword arguments for gymnasium.make, part of the run's stored configuration, e.g. "
                          "--env-kwargs terminate_when_unhealthy=false (give the run a --name to keep it beside "
                          "the default)")
    add_viewer_arguments(run)
    matrix = run.add_argument_group("the matrix (--all)")
    matrix.add_argument("--all", action="store_true", help="every run of the experiment (default: the paper's "
                                                           "pairing, experiments/paper.toml)")
    matrix.add_argument("--experiment", default=None, metavar="FILE|NAME",
                        help="an experiment file (experiments/*.toml) or its name (default: paper)")
    matrix.add_argument("--algos", "--methods", dest="algos", type=_names,
                        help="only these methods (algorithms or the experiment's variants), comma-separated")
    matrix.add_argument("--envs", type=_names, help="only these environments, comma-separated")
    matrix.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="runs at once on this machine (default: the number of cores)")
    matrix.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local: one process per run on this machine; ray: one Ray task per run")
    matrix.add_argument("--ray-address", default=None, help="auto or HOST:PORT (default: start a local Ray)")
    matrix.add_argument("--retry-failed", action="store_true",
                        help="run failed and corrupt runs again: from the last good checkpoint, else from zero")
    matrix.add_argument("--dry-run", action="store_true", help="print the plan and its compute estimate, write nothing")

    listing = commands.add_parser("list", help="list environments, algorithms or profiles")
    listing.add_argument("what", choices=("envs", "algos", "profiles"),
                         help="envs: the registry's environments; algos: algorithms with every config field and "
                              "default; profiles: budgets and seeds")

    report = commands.add_parser("report", help="the paper's table and figures from stored runs")
    report.add_argument("--results", type=Path, default=Path("results"), help="results directory (default ./results)")
    report.add_argument("--experiment", default=None, metavar="FILE|NAME",
                        help="report this experiment's methods and environments (default: paper)")
    report.add_argument("--profile", default=None,
                        help="which profile's runs to report (default: the experiment's, quick for the paper's)")
    report.add_argument("--out", type=Path, default=None,
                        help="output directory (default reports/<profile>/ for the paper's experiment, "
                             "reports/<experiment>/ otherwise)")

    from suite.cli.tune import add_parser as add_tune_parser
    add_tune_parser(commands)
    from suite.cli.eval import add_parser as add_eval_parser
    add_eval_parser(commands)
    add_view_parser(commands)

    status = commands.add_parser("status", help="the state of every stored run (at any depth), or of an "
                                                "experiment's planned runs (--experiment)")
    status.add_argument("--results", type=Path, default=Path("results"), help="results directory (default ./results)")
    status.add_argument("--experiment", default=None, metavar="FILE|NAME",
                        help="show this experiment's planned runs, conflicts included")
    status.add_argument("--profile", default=None, help="with --experiment: another profile than its own")
    status.add_argument("--format", choices=("table", "json"), default="table",
                        help="table (default) or json")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "results", None) is not None:
            check_results_dir(args.results, writable=args.command in ("run", "tune") and not getattr(args, "dry_run", False))
        return {"run": cmd_run, "list": cmd_list, "status": cmd_status, "report": cmd_report,
                "tune": cmd_tune, "view": lambda a: cmd_view(a, console), "eval": cmd_eval}[args.command](args)
    except UsageError as error:
        errors.print(f"[bold red]error:[/] {error}", highlight=False, soft_wrap=True)
        return 2


def cmd_run(args) -> int:
    from suite.run.loop import resolved_config
    from suite.run.runner import build_spec, check_stored_config, execute

    if args.all:
        from suite.cli.matrix import run_matrix
        return run_matrix(args, console, errors)
    if not args.algo or not args.env:
        raise UsageError("suite run needs --algo and --env (or --all for the matrix)")
    from suite.matrix.experiment import variant
    from suite.envs.registry import env_kwargs

    seeds = [s for group in args.seed or [[0]] for s in group]
    overrides = cfg.parse_assignments(args.overrides)
    method = variant(args.name, args.algo, overrides, args.display)
    profile_name = args.profile or "quick"
    specs = [build_spec(method, args.env, seed, profile_name, steps=args.steps, episodes=args.episodes,
                        overrides={} if args.name else overrides, device=args.device, threads=args.threads,
                        checkpoint_every_s=args.checkpoint_every, viewer=viewer_options(args),
                        env_kwargs=env_kwargs(cfg.parse_assignments(args.env_kwargs))) for seed in seeds]
    for spec in specs:
        check_stored_config(spec, args.results)
    console.print("[bold]resolved configuration[/]")
    console.print_json(json.dumps({**resolved_config(specs[0]), "seeds": seeds}))
    failed = []
    with StopOnSignal() as stop:
        for spec in specs:
            run_dir = spec.key.directory(args.results)
            with held(run_dir):
                with progress_bar(console) as bar:
                    task = bar.add_task(str(spec.key), total=spec.plan.budget, unit=spec.plan.unit)
                    state = execute(spec, args.results, on_progress=lambda done, total: bar.update(task, completed=done),
                                    stop_requested=stop.requested, retry=args.retry_failed)
            status = store.read_status(run_dir) or {}
            if state == "stopped":
                console.print(f"stopped: {spec.key} at {status.get('env_steps')} steps, episode "
                              f"{status.get('episodes')}, checkpointed; run the same command to resume", highlight=False)
                return 128 + stop.signal
            if state in ("failed", "corrupt"):
                failed.append(spec.key)
                errors.print(f"[red]{state}[/] {spec.key}: {status.get('reason')}", highlight=False, soft_wrap=True)
                if state == "corrupt" or not args.retry_failed:
                    errors.print("  run the same command with --retry-failed to restart it from its last good "
                                 "checkpoint (or from zero where none is left)", highlight=False)
            else:
                console.print(f"{state}: {spec.key}  final evaluation return {_last_eval(run_dir)}  "
                              f"({status.get('steps_per_second') or 0:.0f} env steps/s)", highlight=False)
    console.print(f"results in {args.results.resolve()}/{profile_name}/{args.env}/{method.name}/")
    return 1 if failed else 0


class StopOnSignal:
    """SIGINT and SIGTERM ask the run to checkpoint at its next episode end and stop (exit 130 / 143); a
    second signal ends the process at once (it resumes from the last checkpoint)."""

    def __enter__(self) -> "StopOnSignal":
        self.signal = 0
        self.previous = {sig: signal.signal(sig, self._handle) for sig in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, frame) -> None:
        self.signal = signum
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        errors.print(f"{signal.Signals(signum).name}: stopping at the next episode end (again to stop now)")

    def requested(self) -> bool:
        return self.signal != 0

    def __exit__(self, *exc) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def held(run_dir: Path):
    """The run's lock, the same one a matrix worker takes; a second start is refused with the holder named."""
    from suite.run.locks import RunLock
    lock = RunLock(run_dir)
    if not lock.acquire():
        raise UsageError(f"{run_dir} is being run by another process ({lock.holder()}); wait for it to finish, "
                         "or stop that process (it checkpoints and can be resumed)")
    try:
        yield
    finally:
        lock.release()


def check_results_dir(path: Path, writable: bool) -> None:
    """--results must be a directory (or creatable as one) and, to run, writable: checked before anything runs."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"--results {path} is a file, not a directory; give a directory (default ./results)")
    if not writable:
        return
    existing = path.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"--results {path} cannot be created: {existing} is a file")
    if not os.access(existing, os.W_OK):
        raise UsageError(f"--results {path} is not writable ({existing} is read-only for this user); give a "
                         "directory you can write to")


def _last_eval(run_dir: Path) -> str:
    path = run_dir / "eval.csv"
    if not path.exists():
        return "n/a"
    import pandas as pd
    frame = pd.read_csv(path)
    return f"{frame['return_mean'].iloc[-1]:.2f}" if len(frame) else "n/a"


def cmd_eval(args) -> int:
    from suite.cli.eval import run_eval
    return run_eval(args, console)


def cmd_tune(args) -> int:
    from suite.cli.tune import run_tune
    try:
        seeds = _seeds(args.seeds)
    except argparse.ArgumentTypeError as error:
        raise UsageError(str(error)) from None
    return run_tune(args, seeds, console)


def cmd_list(args) -> int:
    if args.what == "envs":
        from suite.envs.registry import environments
        table = Table("id", "paper name", "kind", "random steps", "eval every", "budget (smoke/quick/paper)")
        for spec in environments().values():
            unit = spec.budget_unit
            budgets = "/".join(str(spec.budget.get(p, "-")) for p in ("smoke", "quick", "paper"))
            table.add_row(spec.env_id, spec.display, spec.kind, str(spec.random_steps),
                          f"{spec.eval_every} {unit}", f"{budgets} {unit}")
    elif args.what == "algos":
        from suite.methods.registry import ALGORITHMS
        for entry in ALGORITHMS.values():       # one table per algorithm: every config field, its default and help
            fields = Table("field", "type", "default", "help", title=f"{entry.name} ({entry.kind}): {entry.summary}",
                           title_justify="left")
            for name, kind, default, text in cfg.describe(entry.config_class()):
                fields.add_row(name, kind, json.dumps(list(default) if isinstance(default, tuple) else default),
                               text)
            console.print(fields)
        return 0
    else:
        from suite.envs.registry import profiles
        table = Table("profile", "seeds", "description")
        for prof in profiles().values():
            table.add_row(prof.name, ",".join(map(str, prof.seeds)), prof.description)
    console.print(table)
    return 0


def cmd_report(args) -> int:
    from suite.matrix import experiment
    from suite.report.build import build_report
    chosen = experiment.load(args.experiment).with_profile(args.profile)
    out = args.out or Path("reports") / chosen.report_dir_name()
    console.print(f"report of experiment {chosen.name}, profile {chosen.profile.name}, from {args.results.resolve()}")
    started = time.monotonic()
    written = build_report(args.results, chosen, out)
    console.print(f"{len(written)} files in {time.monotonic() - started:.1f} s; the index is {(out / 'README.md').resolve()}")
    return 0


def cmd_status(args) -> int:
    if args.experiment:
        return _status_of_experiment(args)
    runs = store.load_runs(args.results, nested=True)
    if args.format == "json":
        print(runs.to_json(orient="records", indent=2))
    elif runs.empty:
        console.print(f"no runs under {args.results}")
    else:
        table = Table("run", "state", "progress", "steps/s", "reason")
        for row in runs.itertuples():
            done = row.episodes if row.unit == "episodes" else row.env_steps
            table.add_row(str(Path(row.path).relative_to(args.results)), row.state or "new",
                          f"{done or 0}/{row.budget} {row.unit}",
                          f"{row.steps_per_second:.0f}" if row.steps_per_second == row.steps_per_second
                          and row.steps_per_second else "-", str(row.reason or ""))
        console.print(table)
    return 1 if not runs.empty and (runs["state"] == "failed").any() else 0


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
        rows.append({"run": str(run.key.directory(args.results).relative_to(args.results)), "state": run.state,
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
        console.print(f"experiment {chosen.name}, profile {chosen.profile.name}: {len(rows)} planned runs; "
                      + ", ".join(f"{n} {state}" for state, n in sorted(counts.items())))
    return 1 if any(r["state"] in ("failed", "conflict") for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
