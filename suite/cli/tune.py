"""`suite tune`: validate everything, print the resolved study, run trials with a live display, write
the study's outputs."""

from __future__ import annotations

import argparse
import json
import re
import signal
import threading
from dataclasses import replace
from pathlib import Path

from rich.console import Console

from suite.cli.common import console, seeds_arg
from suite.core import config as cfg
from suite.core.errors import UsageError, shown
from suite.envs.registry import DEFAULT_PROFILE
from suite.report.staging import check_out
from suite.tune.space import DEFAULT_SPACE, OBJECTIVES, PRUNERS, SAMPLERS, build_space, field_of, to_overrides

STUDY_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def add_parser(commands) -> None:
    tune = commands.add_parser("tune", help="Optuna search over K, β or any config field; trials are stored runs")
    tune.add_argument("--algo", required=True, help="algorithm to tune (suite list algos)")
    tune.add_argument("--env", required=True, help="environment id")
    tune.add_argument("--trials", type=int, default=20, help="the study's total number of trials, over all workers")
    tune.add_argument("--profile", default=DEFAULT_PROFILE, help=f"profile of the trial runs (default {DEFAULT_PROFILE})")
    budget = tune.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=int, help="budget of each trial run in steps (continuous tasks)")
    budget.add_argument("--episodes", type=int, help="budget of each trial run in episodes (discrete tasks)")
    tune.add_argument("--seeds", default="0", help="seeds of every trial: 0, 0,1 or 0-2 (default 0)")
    tune.add_argument("--params", default=None,
                      help="which default dimensions to search, of "
                           + ", ".join(f"{name}={dist}" for name, dist in DEFAULT_SPACE.items())
                           + " (K is tried as intervals=[K]); default all")
    tune.add_argument("--space", nargs="+", action="extend", default=[], metavar="NAME=DIST(ARGS)",
                      help="more dimensions: uniform(a,b), loguniform(a,b), int(a,b), logint(a,b), choice(x,y,...)")
    tune.add_argument("--set", dest="overrides", nargs="+", action="extend", default=[], metavar="KEY=VALUE",
                      help="config values fixed for every trial")
    tune.add_argument("--storage", default=None,
                      help="Optuna storage: an RDB URL (sqlite:///..., postgresql://...) or journal:PATH "
                           "(default: sqlite:///<results>/tune/optuna.db)")
    tune.add_argument("--study", default=None, help="study name (default <algo>-<env>); a stored study resumes")
    tune.add_argument("--sampler", choices=SAMPLERS, default="tpe",
                      help="tpe (Optuna's default), random, or grid (finite spaces only)")
    tune.add_argument("--sampler-seed", type=int, default=None,
                      help="seed of the sampler (default: random, so that parallel workers differ)")
    tune.add_argument("--pruner", choices=PRUNERS, default="median",
                      help="median: stop a trial below the median of earlier ones at the same step; halving: "
                           "successive halving; none")
    tune.add_argument("--startup-trials", type=int, default=5,
                      help="trials that finish before the median pruner starts pruning (default 5)")
    tune.add_argument("--objective", choices=OBJECTIVES, default="auc",
                      help="auc: mean over seeds of the area under the evaluation curve per unit of budget; "
                           "max-average-return: the paper's Table 1 statistic")
    tune.add_argument("--results", type=Path, default=Path("results"), help="results directory (default ./results)")
    tune.add_argument("--out", type=Path, default=None,
                      help="the study's report (default <results>/tune/<study>/report/, beside its trials)")
    tune.add_argument("--device", default="auto", help="auto, cpu or cuda (default auto, as suite run)")
    tune.add_argument("--threads", type=int, default=1, help="torch threads per trial run")
    tune.add_argument("--checkpoint-every", type=float, default=60.0, metavar="SECONDS",
                      help="a trial run checkpoints at the first episode end after this many seconds")
    tune.add_argument("--max-failures", type=int, default=3, metavar="N",
                      help="stop after N trials in a row have failed (default 3)")
    tune.add_argument("--heartbeat", type=float, default=30.0, metavar="SECONDS",
                      help="how often a worker marks its trial alive; a silent trial is failed after 4x this")


def run(args) -> int:
    try:
        seeds = seeds_arg(args.seeds)
    except argparse.ArgumentTypeError as error:
        raise UsageError(str(error)) from None
    return run_tune(args, seeds, console)


def run_tune(args, seeds: list[int], console: Console) -> int:
    from optuna.trial import TrialState

    from suite.methods.registry import algorithm
    from suite.run.runner import build_spec
    from suite.run.spec import RunRequest
    from suite.tune.study import TooManyFailures, TuneSpec, counted_trials, make_sampler, open_storage, open_study, run_worker

    if args.trials < 1:
        raise UsageError(f"--trials must be >= 1, got {args.trials}")
    if args.heartbeat <= 0:
        raise UsageError(f"--heartbeat must be > 0 seconds, got {args.heartbeat}")
    if args.max_failures < 1:
        raise UsageError(f"--max-failures must be >= 1, got {args.max_failures}")
    study_name = args.study or f"{args.algo}-{args.env}"
    if not STUDY_NAME.match(study_name):
        raise UsageError(f"bad study name {shown(study_name)}: use letters, digits, '.', '_' and '-'")
    entry = algorithm(args.algo)
    params = [p.strip() for p in args.params.split(",") if p.strip()] if args.params is not None else None
    dimensions = build_space(entry.agent_class().Config, params, args.space)
    fixed = cfg.parse_assignments(args.overrides)
    for name in (d.name for d in dimensions):
        if field_of(name) in fixed:
            raise UsageError(f"{name} is both searched and fixed with --set; drop one")
    request = RunRequest(steps=args.steps, episodes=args.episodes, overrides=fixed, device=args.device,
                         threads=args.threads)
    unit = [build_spec(args.algo, args.env, seed, args.profile, request).plan.unit for seed in seeds][0]
    for dimension in dimensions:        # every trial must be able to learn within the budget, its extremes too
        for value in dimension.extremes():
            try:
                build_spec(args.algo, args.env, seeds[0], args.profile,
                           replace(request, overrides={**fixed, **to_overrides({dimension.name: value})}))
            except UsageError as error:
                raise UsageError(f"the search space's {dimension.name} = {value}: {error}; narrow it with --space") from None
    storage = args.storage or f"sqlite:///{args.results / 'tune' / 'optuna.db'}"
    spec = TuneSpec(algo=args.algo, env=args.env, profile=args.profile, steps=args.steps, episodes=args.episodes,
                    seeds=tuple(seeds), dimensions=tuple(dimensions), fixed=fixed, study=study_name, storage=storage,
                    sampler=args.sampler, pruner=args.pruner, objective=args.objective, trials=args.trials,
                    results=args.results, device=args.device, threads=args.threads,
                    checkpoint_every_s=args.checkpoint_every, heartbeat_s=args.heartbeat, max_failures=args.max_failures,
                    sampler_seed=args.sampler_seed, startup_trials=args.startup_trials)
    make_sampler(spec.sampler, dimensions, None)
    check_out(args.out or spec.trial_root / "report")           # before the study spends its compute
    open_storage(storage)
    console.print("[bold]resolved study[/]")
    console.print_json(json.dumps({**spec.definition(), "study": spec.study, "storage": storage,
                                   "trials": spec.trials, "sampler": spec.sampler, "pruner": spec.pruner,
                                   "startup_trials": spec.startup_trials, "trial_runs": str(spec.trial_root)}))
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    from suite.cli.progress import progress_bar
    try:
        with progress_bar(console) as bar:
            tasks: dict[str, int] = {}

            def on_progress(key: str, done: int, total: int) -> None:
                if key not in tasks:
                    tasks[key] = bar.add_task(key, total=total, unit=unit)
                bar.update(tasks[key], completed=done)

            try:
                study = run_worker(spec, say=lambda text: bar.console.print(text, highlight=False),
                                   on_progress=on_progress, stop_requested=stop.is_set)
            except TooManyFailures as error:
                bar.console.print(f"[red]stopped:[/] {error}", highlight=False)
                study, gave_up = open_study(spec), True
            else:
                gave_up = False
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    from suite.tune.report import write_outputs
    out = args.out or spec.trial_root / "report"
    written = write_outputs(study, spec, out)
    console.print(f"study {study_name}: {counted_trials(study)} of {spec.trials} trials finished or running; "
                  f"{len(written)} files written; the index is {(out / 'README.md').resolve()}; trial runs in "
                  f"{spec.trial_root.resolve()}")
    if stop.is_set():
        return 130
    finished = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))
    if not finished:
        console.print(f"[red]study {study_name}: no trial finished; every one failed[/] (their reasons are in "
                      f"{(out / 'README.md').resolve()})", highlight=False)
        return 1
    return 1 if gave_up else 0
