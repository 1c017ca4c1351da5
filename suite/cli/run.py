"""`suite run`: one algorithm on one environment (and seeds), resumable, with a live progress bar; `--all`
hands over to the matrix (suite/cli/matrix.py)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
from pathlib import Path

from rich.markup import escape

from suite.cli.common import console, duration_arg, errors, names_arg, seeds_arg
from suite.cli.progress import progress_bar
from suite.cli.view import add_viewer_arguments, viewer_options
from suite.core import config as cfg
from suite.core.errors import UsageError
from suite.run import store
from suite.run.deadline import EXIT_TIME_LIMIT, Deadline
from suite.run.spec import RunRequest
from suite.run.state import RETRIED, RunState


def add_parser(commands) -> None:
    run = commands.add_parser("run", help="train one algorithm on one environment, or the whole matrix (--all)")
    run.add_argument("--algo", help="algorithm name (suite list algos)")
    run.add_argument("--env", help="environment id (suite list envs, or any gymnasium id)")
    run.add_argument("--seed", "--seeds", dest="seed", type=seeds_arg, nargs="+", default=None,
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
    run.add_argument("--same-versions", action="store_true",
                     help="refuse to resume a stored run under other versions of torch, numpy, gymnasium, mujoco or "
                          "box2d than it computed with (default: resume, with a warning naming both versions)")
    run.add_argument("--time-limit", type=duration_arg, default=None, metavar="DURATION",
                     help="e.g. 2h30m: before it runs out every run in flight checkpoints and stops, no run starts "
                          "with under 2 minutes left, and the command exits 75; the same command resumes "
                          "(a batch queue's wall time)")
    add_viewer_arguments(run)
    matrix = run.add_argument_group("the matrix (--all)")
    matrix.add_argument("--all", action="store_true", help="every run of the experiment (default: the paper's "
                                                           "pairing, experiments/paper.toml)")
    matrix.add_argument("--experiment", default=None, metavar="FILE|NAME",
                        help="an experiment file (experiments/*.toml) or its name (default: paper)")
    matrix.add_argument("--algos", "--methods", dest="algos", type=names_arg,
                        help="only these methods (algorithms or the experiment's variants), comma-separated")
    matrix.add_argument("--envs", type=names_arg, help="only these environments, comma-separated")
    matrix.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="runs at once on this machine (default: the number of cores)")
    matrix.add_argument("--executor", choices=("local", "ray"), default="local",
                        help="local: one process per run on this machine; ray: one Ray task per run")
    matrix.add_argument("--ray-address", default=None, help="auto or HOST:PORT (default: start a local Ray)")
    matrix.add_argument("--retry-failed", action="store_true",
                        help="run failed and corrupt runs again: from the last good checkpoint, else from zero")
    matrix.add_argument("--dry-run", action="store_true", help="print the plan and its compute estimate, write nothing")


def run_request(args, overrides: dict) -> RunRequest:
    """The one request every run this command names is built with (`--set` given as `overrides`)."""
    from suite.envs.registry import env_kwargs
    return RunRequest(steps=args.steps, episodes=args.episodes, overrides=overrides, device=args.device,
                      threads=args.threads, checkpoint_every_s=args.checkpoint_every, viewer=viewer_options(args),
                      env_kwargs=env_kwargs(cfg.parse_assignments(args.env_kwargs)),
                      same_versions=args.same_versions)


def run(args) -> int:
    from suite.run.spec import resolved_config
    from suite.run.runner import build_spec, check_stored_config, execute

    if args.all:
        from suite.cli.matrix import run_matrix
        return run_matrix(args, console, errors)
    if not args.algo or not args.env:
        raise UsageError("suite run needs --algo and --env (or --all for the matrix)")
    from suite.methods.variant import variant
    from suite.envs.registry import DEFAULT_PROFILE

    seeds = [s for group in args.seed or [[0]] for s in group]
    overrides = cfg.parse_assignments(args.overrides)
    method = variant(args.name, args.algo, overrides, args.display)     # a named variant holds the overrides
    request = run_request(args, {} if args.name else overrides)
    specs = [build_spec(method, args.env, seed, args.profile or DEFAULT_PROFILE, request) for seed in seeds]
    for spec in specs:
        check_stored_config(spec, args.results)
    console.print("[bold]resolved configuration[/]")
    console.print_json(json.dumps({**resolved_config(specs[0]), "seeds": seeds}))
    failed = []
    deadline = Deadline.after(args.time_limit) if args.time_limit else None
    with StopOnSignal() as stop:
        for spec in specs:
            run_dir = spec.key.directory(args.results)
            if deadline is not None and not deadline.leaves_time_to_start():
                console.print(f"time limit: {spec.key} not started ({deadline.remaining():.0f} s left); run the "
                              "same command to go on", highlight=False)
                return EXIT_TIME_LIMIT
            try:                    # the lock refuses a run directory holding a link or a special file
                with held(run_dir), progress_bar(console) as bar:
                    task = bar.add_task(str(spec.key), total=spec.plan.budget, unit=spec.plan.unit)
                    state = execute(spec, args.results, on_progress=lambda done, total: bar.update(task, completed=done),
                                    on_steps=(None if spec.discrete else lambda steps: bar.update(task, completed=steps)),
                                    stop_requested=stop.requested if deadline is None else
                                    deadline.or_asked(stop.requested), retry=args.retry_failed)
            except store.UnsafeRunDir as error:
                failed.append(spec.key)
                errors.print(f"[red]refused[/] {spec.key}: {escape(str(error))}", highlight=False, soft_wrap=True)
                continue
            status = store.read_status(run_dir) or {}
            if state == RunState.STOPPED:
                why = "stopped" if stop.signal else "time limit"
                console.print(f"{why}: {spec.key} at {status.get('env_steps')} steps, episode "
                              f"{status.get('episodes')}, checkpointed; run the same command to resume", highlight=False)
                return 128 + stop.signal if stop.signal else EXIT_TIME_LIMIT
            if state in RETRIED:
                failed.append(spec.key)
                errors.print(f"[red]{state}[/] {spec.key}: {status.get('reason')}", highlight=False, soft_wrap=True)
                if state == RunState.CORRUPT or not args.retry_failed:
                    errors.print("  run the same command with --retry-failed to restart it from its last good "
                                 "checkpoint (or from zero where none is left)", highlight=False)
            else:
                console.print(f"{state}: {spec.key}  final evaluation return {_last_eval(run_dir)}  "
                              f"({status.get('steps_per_second') or 0:.0f} env steps/s)", highlight=False)
    for spec in specs:
        console.print(f"results in {spec.key.directory(args.results).resolve()}", highlight=False)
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


def _last_eval(run_dir: Path) -> str:
    from suite.run.store import UnreadableFile, read_table
    try:
        frame = read_table(run_dir, "eval.csv")
    except UnreadableFile as error:
        return f"unreadable ({error})"
    return f"{frame['return_mean'].iloc[-1]:.2f}" if frame is not None and len(frame) else "n/a"

