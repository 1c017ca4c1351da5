"""From what a user asked for to a validated run on disk: resolve, check, record, execute.

Everything is validated before anything is written, and a stored run is never overwritten by a run
with a different configuration.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

import torch

from suite.core import config as cfg
from suite.core.errors import UsageError
from suite.envs.registry import DEFAULT_PROFILE, Profile, env_spec, max_transitions, plan_env, profile, with_env_kwargs
from suite.methods.registry import algorithm, check_compatible
from suite.methods.variant import Method, registered_method
from suite.run import checkpoint
from suite.run import store
from suite.run.loop import Run
from suite.run.provenance import package_versions, provenance, version_changes
from suite.run.rundir import RunDir
from suite.run.spec import RunRequest, RunSpec, resolved_config
from suite.run.state import FINISHED, RunState
from suite.run.store import RunKey

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(device: str) -> str:
    if device not in DEVICES:
        raise UsageError(f"unknown device {device!r}; valid choices: {', '.join(DEVICES)}")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise UsageError("--device cuda was asked for, but torch sees no CUDA device; use --device cpu or auto")
    return device


PRECEDENCE = ("a field's value: its default here, then the profile's `set`, then the method's (a variant's) "
              "overrides, then `--set`, each replacing the one before; the random warm-up is `random_steps` where "
              "the algorithm has that field, else the environment's, capped by the profile's `random_steps`")
"""The one rule `build_spec` applies, as `suite list algos NAME` states it."""


def build_spec(method: Method | str, env: str, seed: int, profile_name: Profile | str = DEFAULT_PROFILE,
               request: RunRequest = RunRequest()) -> RunSpec:
    """Validate every input and return the run it describes (writes nothing). `method` is a registered
    algorithm's name or a `Method` (a named variant); the request's overrides apply on top of the method's own."""
    method = registered_method(method) if isinstance(method, str) else method
    entry = algorithm(method.algo)
    prof = profile(profile_name) if isinstance(profile_name, str) else profile_name
    if seed < 0:
        raise UsageError(f"seed must be >= 0, got {seed}")
    kind = env_spec(env).kind
    check_compatible(entry, env, kind)
    if request.steps is not None and kind == "discrete":
        raise UsageError(f"{env} is discrete and budgets in episodes: use --episodes, not --steps")
    if request.episodes is not None and kind == "continuous":
        raise UsageError(f"{env} is continuous and budgets in steps: use --steps, not --episodes")
    agent_class = entry.agent_class()
    fields = {f.name for f in dataclasses.fields(agent_class.Config)}
    profile_defaults = {key: value for key, value in prof.set.items() if key in fields}
    config = cfg.with_overrides(agent_class.Config(), {**profile_defaults, **method.overrides, **request.overrides})
    budget = request.steps if request.steps is not None else request.episodes
    plan = plan_env(env, prof, budget, getattr(config, "random_steps", None))
    if request.env_kwargs:
        plan = dataclasses.replace(plan, spec=with_env_kwargs(plan.spec, request.env_kwargs))
    _check_learns_within(config, plan, env)
    return RunSpec(key=RunKey(prof.name, env, method.name, seed), plan=plan, agent_class=agent_class,
                   config=config, method=method, device=resolve_device(request.device), threads=request.threads,
                   checkpoint_every_s=request.checkpoint_every_s, viewer=request.viewer,
                   same_versions=request.same_versions)


def _check_learns_within(config, plan, env: str) -> None:
    """UsageError where the agent's first update (its config's `steps_before_learning()`, where it says) comes
    after the most steps the budget allows: such a run would end `done` having learnt nothing."""
    needed = getattr(config, "steps_before_learning", None)
    most = max_transitions(plan)
    if needed is None or most is None or needed() <= most:
        return
    budget = f"{plan.budget:,} {plan.unit}" + (f" (at most {most:,} steps)" if plan.unit != "steps" else "")
    raise UsageError(f"{type(config).__name__} on {env} first updates after {needed():,} environment steps, but the "
                     f"budget of {budget} ends before: the run would learn nothing; lower batch_size (or "
                     "learning_starts), or raise the budget")


def config_differences(spec: RunSpec, results: Path) -> list[str]:
    """The fields in which the stored run differs from `spec` (empty when it matches or nothing is stored).
    The one comparison a single run and the matrix both make."""
    path = spec.key.directory(results) / "config.json"
    if not path.exists():
        return []
    return store.differences(store.read_json(path)["run"], resolved_config(spec))


EXECUTION_FIELDS = ("device", "threads")
"""Of a run's recorded configuration, how it executes rather than what it is: compared before a resume
(another device or thread count can change the numbers that follow), but a finished run is finished
however it ran, so a matrix or a report asked with other options counts it as done."""


def conflict_message(spec: RunSpec, results: Path, differing: list[str]) -> str:
    if differing and set(differing) <= set(EXECUTION_FIELDS):
        stored = store.read_json(spec.key.directory(results) / "config.json")["run"]
        flags = " ".join(f"--{field} {stored.get(field)}" for field in differing)
        return (f"{spec.key.directory(results)} was started with {flags} and has not finished: resume it with "
                f"the same ({flags}), or remove that run directory to start it afresh")
    return (f"{spec.key.directory(results)} already holds this run with a different configuration (differs in: "
            f"{', '.join(differing)}); give the variant its own name (--name), choose another --results "
            "directory, or remove that run directory to start it afresh")


def stored_state(spec: RunSpec, results: Path) -> RunState:
    """What the store holds for this run (reads only): new, partial (resumable), conflict, or the stored state."""
    run_dir = RunDir(spec.key.directory(results))
    try:
        store.check_run_tree(results, run_dir.path)
    except store.UnsafeRunDir:
        return RunState.CORRUPT
    if not run_dir.config_path.exists():
        return RunState.CORRUPT if run_dir.status_path.exists() else RunState.NEW
    differing = config_differences(spec, results)
    if differing and not (set(differing) <= set(EXECUTION_FIELDS) and run_dir.state() == RunState.DONE):
        return RunState.CONFLICT
    state = run_dir.state()
    if state in (RunState.RUNNING, RunState.STOPPED):
        return RunState.PARTIAL if checkpoint.latest(run_dir.checkpoint) is not None else RunState.NEW
    return state


def check_stored_config(spec: RunSpec, results: Path) -> None:
    """Refuse to touch a stored run whose configuration differs from the one asked for (a finished run that
    differs only in how it executed is left alone as done)."""
    if stored_state(spec, results) == RunState.CONFLICT:
        raise UsageError(conflict_message(spec, results, config_differences(spec, results)))


def record_config(spec: RunSpec, results: Path) -> None:
    """config.json: what decides the run's numbers (compared on resume), the method, and the provenance."""
    run_dir = RunDir(spec.key.directory(results))
    if not run_dir.config_path.exists():
        run_dir.write_config({"run": resolved_config(spec), "method": spec.method.as_record(), "provenance": provenance()})


def check_versions(spec: RunSpec, results: Path) -> None:
    """Before a stored run resumes: a warning naming each computing package whose version differs from the
    one it last computed with (UsageError instead with `spec.same_versions`)."""
    changes = version_changes(RunDir(spec.key.directory(results)).recorded_packages(), package_versions())
    if not changes:
        return
    message = (f"{spec.key} was computed with other package versions than this install has ({'; '.join(changes)}): "
               "the resumed part may not compute what an uninterrupted run would")
    if spec.same_versions:
        raise UsageError(f"{message}; install the recorded versions (pip install -c constraints.txt ...) or run "
                         "without --same-versions to resume anyway")
    store.warn(message)


def forget_lost_progress(spec: RunSpec, results: Path) -> None:
    """A run that recorded progress but has no checkpoint to resume from (stopped before its first one, or its
    checkpoints lost with a machine) starts again from zero: its tables, traces and segments describe an
    attempt that no longer exists, and its config.json that attempt's provenance, so they go first."""
    run_dir = RunDir(spec.key.directory(results))
    recorded = run_dir.status()
    if recorded is None:
        return
    run_dir.restart_from_zero()
    print(f"{spec.key}: restarting from zero (it had reached step {recorded.get('env_steps')}, episode "
          f"{recorded.get('episodes')}, and no checkpoint of it is left)", flush=True)


def execute(spec: RunSpec, results: Path, on_progress: Callable[[int, int], None] | None = None,
            stop_requested: Callable[[], bool] | None = None,
            on_evaluation: Callable[[list[dict]], None] | None = None, retry: bool = False,
            on_steps: Callable[[int], None] | None = None) -> RunState:
    """Run (or resume) `spec` into `results`; returns the final state. Finished runs are not redone; a
    corrupt run is left alone unless `retry`; a run directory holding a link, a special file or a file with
    another hard link is never touched (`store.UnsafeRunDir`)."""
    store.check_run_tree(results, spec.key.directory(results))      # refused: a link, a special or shared file
    state = stored_state(spec, results)
    if state == RunState.CONFLICT:
        raise UsageError(conflict_message(spec, results, config_differences(spec, results)))
    if state in FINISHED:
        return state
    store.check_not_shared(spec.key.directory(results))     # what it writes in place must be its own
    if state == RunState.CORRUPT:
        if not retry:
            return state
        run_dir = RunDir(spec.key.directory(results))
        if not run_dir.config_path.exists():        # nothing tells what its files were computed with
            run_dir.restart_from_zero()
            print(f"{spec.key}: restarting from zero (its config.json was lost)", flush=True)
        else:
            print(f"{spec.key}: restarting from {checkpoint.recover_corrupt(run_dir)}", flush=True)
    if state == RunState.PARTIAL:
        check_versions(spec, results)
    if state == RunState.NEW:
        forget_lost_progress(spec, results)
    record_config(spec, results)
    run = Run(spec, results, on_progress, stop_requested, on_evaluation)
    run.on_steps = on_steps
    return run.execute()
