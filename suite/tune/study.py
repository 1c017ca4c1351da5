"""`suite tune`: an Optuna study whose trials are ordinary runs of the harness.

A trial's runs live in `<results>/tune/<study>/trial-<n>/` with the usual layout, so `suite status` and
`suite report --results` read them like any other run, and a trial retried after a crash resumes its
runs from their checkpoints. Several workers (processes, machines) share one study through its storage:
`--trials` is the study's total, and a trial whose worker died is marked failed and retried.

Optuna's own heartbeat covers RDB storages only (the journal file has none), so every worker keeps one
liveness record for any storage: its host and pid and a heartbeat time in the trial's user attributes.
A running trial whose worker is gone (same host, dead pid) or silent for `grace` seconds is failed.
"""

from __future__ import annotations

import os
import platform
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import optuna
from optuna.trial import TrialState

from suite.core.errors import UsageError
from suite.core.seeding import derive_seed
from suite.report.metrics import area_under_curve, curves_frame, max_average_return
from suite.run import store
from suite.run.loop import RunPruned
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.state import RunState
from suite.tune.space import Dimension, to_overrides

MAX_RETRIES = 2
COUNTED = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING)
"""Trials that count towards --trials: a failed trial does not (it is retried or skipped)."""


@dataclass(frozen=True)
class TuneSpec:
    algo: str
    env: str
    profile: str
    steps: int | None
    episodes: int | None
    seeds: tuple[int, ...]
    dimensions: tuple[Dimension, ...]
    fixed: dict
    study: str
    storage: str
    sampler: str
    pruner: str
    objective: str
    trials: int
    results: Path
    device: str = "cpu"
    threads: int = 1
    checkpoint_every_s: float = 60.0
    heartbeat_s: float = 30.0
    max_failures: int = 3
    """Consecutive failed trials after which the worker stops: settings that always fail never run forever."""
    sampler_seed: int | None = None
    startup_trials: int = 5
    """Trials that finish unpruned before the median pruner compares against them (Optuna's default)."""

    def definition(self) -> dict:
        """What makes two workers' trials comparable: checked when a worker joins a stored study."""
        return {"algo": self.algo, "env": self.env, "profile": self.profile, "steps": self.steps,
                "episodes": self.episodes, "seeds": list(self.seeds), "objective": self.objective,
                "space": {d.name: [d.distribution, list(d.arguments)] for d in self.dimensions},
                "fixed": {k: str(v) for k, v in sorted(self.fixed.items())}}

    @property
    def trial_root(self) -> Path:
        return self.results / "tune" / self.study

    @property
    def variant_name(self) -> str:
        """The name the best setting runs under as a variant, beside the algorithm's default runs."""
        return f"{self.study}-best" if self.study.startswith(self.algo) else f"{self.algo}-{self.study}-best"

    def variant(self, params: dict) -> dict:
        """The best setting as a named variant: name, algorithm and config overrides (for experiment files)."""
        overrides = {**self.fixed, **to_overrides(params)}
        return {"name": self.variant_name, "algo": self.algo, "overrides": {k: _plain(v) for k, v in overrides.items()}}

    def run_command(self, params: dict) -> str:
        """The `suite run` line that trains with `params` (and the fixed --set values) as a named variant."""
        budget = f" --steps {self.steps}" if self.steps else f" --episodes {self.episodes}" if self.episodes else ""
        overrides = {**self.fixed, **to_overrides(params)}
        sets = " ".join(f"{k}={_compact(v)}" for k, v in overrides.items())
        seeds = ",".join(map(str, self.seeds))
        return (f"suite run --algo {self.algo} --env {self.env} --profile {self.profile}{budget} --seed {seeds} "
                f"--name {self.variant_name}" + (f" --set {sets}" if sets else ""))


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


def _compact(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_compact(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


OWNER_FILE = "study.json"
"""In a study's trial directory: the storage that owns it. Two studies of one name in two storages would
otherwise share trial directories (and report one another's runs as their own)."""


def storage_identity(url: str) -> str:
    """The storage a URL names, comparable across working directories (file paths made absolute)."""
    for prefix in ("sqlite:///", "journal:"):
        if url.startswith(prefix):
            return prefix + str(Path(url.removeprefix(prefix)).resolve())
    return url


def claim_trial_root(spec: "TuneSpec") -> None:
    """Record the study's storage in its trial directory, or refuse a study of the same name in another
    storage (UsageError naming both)."""
    owner = spec.trial_root / OWNER_FILE
    mine = storage_identity(spec.storage)
    if owner.exists():
        try:
            theirs = store.read_json(owner)["storage"]
        except (store.UnreadableFile, KeyError, TypeError):
            raise UsageError(f"{owner} is unreadable: it should name the storage that owns {spec.trial_root}; "
                             "choose another --study or --results") from None
        if theirs != mine:
            raise UsageError(f"study {spec.study!r} in {spec.results} already belongs to the storage {theirs}; "
                             f"its trial directories are not this storage's ({mine}): choose another --study, "
                             "another --results, or that --storage")
        return
    spec.trial_root.mkdir(parents=True, exist_ok=True)
    store.write_json(owner, {"storage": mine, "study": spec.study})


def open_storage(url: str):
    """An Optuna storage from a URL: an RDB URL (sqlite:///, postgresql://, mysql://) or journal:PATH.
    Anything that cannot be opened is a UsageError naming the URL and why."""
    try:
        if url.startswith("journal:"):
            path = Path(url.removeprefix("journal:"))
            path.parent.mkdir(parents=True, exist_ok=True)
            return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))
        if "://" not in url:
            raise UsageError(f"bad --storage {url!r}: give an RDB URL (sqlite:///PATH, postgresql://..., "
                             "mysql://...) or journal:PATH for a journal file")
        if url.startswith("sqlite:///"):
            Path(url.removeprefix("sqlite:///")).parent.mkdir(parents=True, exist_ok=True)
        return optuna.storages.RDBStorage(url)
    except UsageError:
        raise
    except (ImportError, ModuleNotFoundError) as error:
        raise UsageError(f"--storage {url!r} needs a database driver that is not installed: {error}") from None
    except Exception as error:  # noqa: BLE001 - an unknown scheme, an unwritable path, a refused connection
        raise UsageError(f"--storage {url!r} cannot be opened ({type(error).__name__}: {error}); give an RDB URL "
                         "(sqlite:///PATH, postgresql://..., mysql://...) or journal:PATH in a writable place") from None


def make_sampler(name: str, dimensions, seed: int | None):
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.GridSampler({d.name: d.grid() for d in dimensions}, seed=seed)


def make_pruner(name: str, startup_trials: int):
    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=startup_trials, n_warmup_steps=0)
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner()
    return optuna.pruners.NopPruner()


def ask(study: optuna.Study, spec: TuneSpec) -> optuna.Trial:
    """The next trial, its sampler seeded from --sampler-seed and the number of trials the study holds: a
    resumed study or a second worker draws new parameters, never the first start's again (one sampler seeded
    once per process would replay its random start-up suggestions after every restart)."""
    if spec.sampler_seed is not None:
        study.sampler = make_sampler(spec.sampler, spec.dimensions,
                                     derive_seed(spec.sampler_seed, "sampler", len(study.get_trials(deepcopy=False))))
    return study.ask()


def open_study(spec: TuneSpec) -> optuna.Study:
    storage = open_storage(spec.storage)
    study = optuna.create_study(storage=storage, study_name=spec.study, direction="maximize", load_if_exists=True,
                                sampler=make_sampler(spec.sampler, spec.dimensions, spec.sampler_seed),
                                pruner=make_pruner(spec.pruner, spec.startup_trials))
    stored = study.user_attrs.get("definition")
    if stored is None:
        study.set_user_attr("definition", store.as_stored(spec.definition()))
    elif differing := store.differences(stored, spec.definition()):
        raise UsageError(f"study {spec.study!r} in {spec.storage} was created with a different definition "
                         f"(differs in: {', '.join(differing)}); use another --study name")
    return study


# -- objectives ---------------------------------------------------------------------------------

def curve_value(objective: str, curve: list[dict], x: str) -> float:
    if objective == "auc":
        return area_under_curve(curve, x)
    trained = [point["return_mean"] for point in curve[1:]] or [curve[0]["return_mean"]]
    return float(max(trained))


def trial_value(objective: str, curves: list[list[dict]], x: str) -> float:
    """Mean over seeds of each seed's AUC; or the Max Average Return of the seeds' curves (method.md §3)."""
    if objective == "auc":
        return float(np.mean([area_under_curve(curve, x) for curve in curves]))
    cell = max_average_return(curves_frame(curves), x)
    return cell.value if cell is not None else float(np.mean([curve[0]["return_mean"] for curve in curves]))


# -- liveness -----------------------------------------------------------------------------------

def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Heartbeat:
    """Writes the worker's record and a heartbeat time into a trial's user attributes while it runs."""

    def __init__(self, trial: optuna.Trial, interval_s: float):
        self.trial, self.interval_s = trial, interval_s
        self.stopped = threading.Event()
        self.thread = threading.Thread(target=self._beat, daemon=True)

    def __enter__(self):
        self.trial.set_user_attr("worker", {"host": platform.node(), "pid": os.getpid()})
        self.trial.set_user_attr("heartbeat", time.time())
        self.thread.start()
        return self

    def _beat(self) -> None:
        while not self.stopped.wait(self.interval_s):
            self.trial.set_user_attr("heartbeat", time.time())

    def __exit__(self, *exc) -> None:
        self.stopped.set()
        self.thread.join()


def stale_reason(trial: optuna.trial.FrozenTrial, grace_s: float, now: float) -> str | None:
    worker = trial.user_attrs.get("worker")
    if worker and worker.get("host") == platform.node() and not _alive(int(worker["pid"])):
        return f"its worker (pid {worker['pid']} on {worker['host']}) is gone"
    last = trial.user_attrs.get("heartbeat")
    last = last if last is not None else trial.datetime_start.timestamp()
    if now - last > grace_s:
        return f"no heartbeat for {now - last:.0f} s (grace {grace_s:.0f} s)"
    return None


def recover_stale_trials(study: optuna.Study, grace_s: float, say: Callable[[str], None]) -> None:
    """Fail every running trial whose worker is gone and queue its parameters again (at most MAX_RETRIES
    times), so that the retry resumes the same runs from their checkpoints."""
    now = time.time()
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        reason = stale_reason(trial, grace_s, now)
        if reason is None:
            continue
        try:
            optuna.trial.Trial(study, trial._trial_id).set_user_attr("failed_reason", f"interrupted: {reason}")
            study.tell(trial.number, state=TrialState.FAIL)
        except (RuntimeError, ValueError):
            continue  # another worker got there first
        root = trial.user_attrs.get("retry_of", trial.number)
        retries = sum(1 for t in study.get_trials(deepcopy=False) if t.user_attrs.get("retry_of") == root)
        if retries < MAX_RETRIES:
            study.enqueue_trial(trial.params, user_attrs={"retry_of": root})
            say(f"trial {trial.number} was interrupted ({reason}): failed, queued again as a retry of trial {root}")
        else:
            say(f"trial {trial.number} was interrupted ({reason}): failed, not retried ({retries} retries so far)")


# -- the worker loop ----------------------------------------------------------------------------

def counted_trials(study: optuna.Study) -> int:
    return len(study.get_trials(deepcopy=False, states=COUNTED))


def trial_directories(study: optuna.Study) -> int:
    """Distinct trial run directories the study has made or will make (a retry reuses its first try's)."""
    return len({t.user_attrs.get("retry_of", t.number) for t in study.get_trials(deepcopy=False)
                if t.state != TrialState.WAITING})


class TooManyFailures(RuntimeError):
    """`max_failures` trials in a row failed: the space or the fixed settings need changing."""


def run_worker(spec: TuneSpec, say: Callable[[str], None],
               on_progress: Callable[[str, int, int], None] | None = None,
               stop_requested: Callable[[], bool] | None = None) -> optuna.Study:
    """Run trials until the study holds `spec.trials` finished or running ones (or a stop is asked)."""
    claim_trial_root(spec)
    study = open_study(spec)
    stop_requested = stop_requested or (lambda: False)
    grace_s = 4 * spec.heartbeat_s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        failures_in_a_row, last_failure = 0, ""
        while not stop_requested():
            recover_stale_trials(study, grace_s, say)
            waiting = study.get_trials(deepcopy=False, states=(TrialState.WAITING,))
            if counted_trials(study) >= spec.trials or (trial_directories(study) >= spec.trials and not waiting):
                break
            trial = ask(study, spec)
            ahead = sum(1 for t in study.get_trials(deepcopy=False, states=COUNTED) if t.number < trial.number)
            if ahead >= spec.trials:
                trial.set_user_attr("failed_reason", "surplus: the study reached its number of trials meanwhile")
                study.tell(trial, state=TrialState.FAIL)
                break
            with Heartbeat(trial, spec.heartbeat_s):
                try:
                    state, value, note = _run_trial(spec, trial, on_progress, stop_requested)
                except UsageError as error:   # a combination of parameters the config refuses
                    state, value, note = TrialState.FAIL, None, f"invalid parameters: {error}"
            if state == TrialState.FAIL:
                trial.set_user_attr("failed_reason", note)
            study.tell(trial, value if state == TrialState.COMPLETE else None, state=state)
            if state == TrialState.FAIL and stop_requested():
                root = trial.user_attrs.get("retry_of", trial.number)
                study.enqueue_trial(trial.params, user_attrs={"retry_of": root})
            say(f"trial {trial.number} {state.name.lower()}"
                + (f": value {value:.2f}" if value is not None else f" ({note})") + f"  {trial.params}")
            failures_in_a_row = failures_in_a_row + 1 if state == TrialState.FAIL and not stop_requested() else 0
            last_failure = note if state == TrialState.FAIL else last_failure
            if failures_in_a_row >= spec.max_failures:
                raise TooManyFailures(f"{failures_in_a_row} trials in a row failed, the last one with: {last_failure}; "
                                      "change the search space (--space, --params) or the fixed settings (--set), "
                                      "or raise --max-failures")
    return study


def _run_trial(spec: TuneSpec, trial: optuna.Trial, on_progress, stop_requested):
    params = {d.name: d.suggest(trial) for d in spec.dimensions}
    overrides = {**spec.fixed, **to_overrides(params)}
    root = trial.user_attrs.get("retry_of", trial.number)
    results = spec.trial_root / f"trial-{root}"
    trial.set_user_attr("results", str(results))
    curves, x = [], None
    for index, seed in enumerate(spec.seeds):
        run = build_spec(spec.algo, spec.env, seed, spec.profile,
                         RunRequest(steps=spec.steps, episodes=spec.episodes, overrides=overrides, device=spec.device,
                                    threads=spec.threads, checkpoint_every_s=spec.checkpoint_every_s))
        x = "episode" if run.plan.unit == "episodes" else "step"
        offset = index * (run.plan.budget + 1)  # seed i reports on steps after seed i-1's last one

        def report(evaluations: list[dict], x=x, offset=offset) -> None:
            trial.report(curve_value(spec.objective, evaluations, x), step=offset + int(evaluations[-1][x]))
            if trial.should_prune():
                raise RunPruned(f"pruned by the {spec.pruner} pruner at {x} {evaluations[-1][x]} of trial "
                                f"{trial.number}")

        label = f"trial {trial.number} {run.key}"
        progress = (lambda done, total, key=label: on_progress(key, done, total)) if on_progress else None
        state = execute(run, results, on_progress=progress, stop_requested=stop_requested, on_evaluation=report)
        run_dir = run.key.directory(results)
        if state == RunState.PRUNED:
            return TrialState.PRUNED, None, "pruned"
        if state == RunState.FAILED:
            return TrialState.FAIL, None, f"run {run.key} failed: {(store.read_status(run_dir) or {}).get('reason')}"
        if state == RunState.STOPPED:
            return TrialState.FAIL, None, "interrupted by the user (its runs resume when the trial is retried)"
        evaluations = store.read_table(run_dir, "eval.csv")
        if evaluations is None:
            return TrialState.FAIL, None, f"run {run.key} finished without an evaluation table"
        curves.append(evaluations.to_dict("records"))
    return TrialState.COMPLETE, trial_value(spec.objective, curves, x), ""

