"""The benchmark matrix: which runs an experiment asks for, what the store already holds, and what is left.

The runs are the experiment's (`experiments/*.toml`, by default the paper's pairing): each block's
methods on each of its environments, times the seeds. Every planned run is compared with the stored one
through the same function as a single run, so a run stored with another configuration is `conflict`,
never `done` (one that finished on another device or thread count is done: `runner.EXECUTION_FIELDS`).
"""

from __future__ import annotations

from collections.abc import Iterator

from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from suite.core.config import describe
from suite.core.errors import UsageError, unknown
from suite.envs.registry import profiles
from suite.matrix.experiment import MAX_PLANNED_RUNS, Experiment
from suite.methods.registry import algorithm
from suite.run import store
from suite.run.runner import build_spec, stored_state
from suite.run.spec import RunRequest, RunSpec
from suite.run.state import RunState

DEFAULT_RATES = {"continuous": 60.0, "discrete": 4.0}
"""Budget units per second per core when no run of a pairing has been measured yet: env steps/s of td3
on Hopper-v5 and episodes/s of the discrete baselines on CartPole, on the project's 2-core machine."""


@dataclass(frozen=True)
class PlannedRun:
    spec: RunSpec
    state: RunState

    @property
    def key(self):
        return self.spec.key


def plan(experiment: Experiment, results: Path, methods: list[str] | None = None, envs: list[str] | None = None,
         seeds: list[int] | None = None, request: RunRequest = RunRequest()) -> list[PlannedRun]:
    """Every run of the experiment's matrix, narrowed to `methods`, `envs` and `seeds`, with its stored state
    (new / partial / done / failed / conflict). The request's overrides reach the methods whose algorithm has
    each field; its environment keyword arguments go on top of each matrix block's own."""
    for name in methods or []:
        if name not in experiment.method_names():
            raise unknown(f"method of experiment {experiment.name!r}", name, experiment.method_names())
    for env_id in envs or []:
        if env_id not in experiment.envs():
            raise unknown(f"environment of experiment {experiment.name!r}", env_id, experiment.envs())
    chosen = [experiment.methods[m] for m in experiment.method_names() if not methods or m in methods]
    _check_overrides_apply(request.overrides, chosen)
    names = [m.name for m in chosen]
    planned = sum(1 for _ in planned_cells(experiment, names, envs, seeds))
    if planned > MAX_PLANNED_RUNS:
        raise UsageError(f"the plan holds {planned:,} runs, more than the limit of {MAX_PLANNED_RUNS:,}: "
                         "narrow --seeds, --algos or --envs")
    runs, seen = [], set()
    for block, env_id, name, seed in planned_cells(experiment, names, envs, seeds):
        method = experiment.methods[name]
        fields = {f for f, *_ in _describe(method.algo)}
        own = replace(request, overrides={k: v for k, v in request.overrides.items() if k in fields},
                      env_kwargs={**block.env_kwargs, **request.env_kwargs})
        spec = build_spec(method, env_id, seed, experiment.profile, own)
        if spec.key not in seen:
            seen.add(spec.key)
            runs.append(PlannedRun(spec, stored_state(spec, results)))
    if not runs:
        raise UsageError(f"the filters leave no run of experiment {experiment.name!r}: its methods run on "
                         + "; ".join(f"{', '.join(b.envs)}: {', '.join(b.methods)}" for b in experiment.matrix))
    return runs


def planned_cells(experiment: Experiment, methods: list[str] | None = None, envs: list[str] | None = None,
                  seeds: list[int] | None = None) -> Iterator[tuple[object, str, str, int]]:
    """(block, env, method, seed) of every run the matrix plans, in its order, narrowed by the filters: the
    one home of which runs an experiment plans (the planner, the plan's size check and the report read it).
    A run that two blocks both plan comes twice; callers keep the first."""
    for block in experiment.matrix:
        for env_id in block.envs:
            if envs and env_id not in envs:
                continue
            for name in experiment.method_names():
                if name not in block.methods or (methods and name not in methods):
                    continue
                for seed in _block_seeds(block, experiment, seeds):
                    yield block, env_id, name, seed


def _block_seeds(block, experiment: Experiment, seeds: list[int] | None) -> list[int]:
    """A block's seeds: its own, else the experiment's; `--seeds` replaces the experiment's and filters a
    block's own (an ablation block of 3 seeds stays at most those 3)."""
    if block.seeds is not None:
        return [s for s in block.seeds if seeds is None or s in seeds]
    return list(seeds) if seeds is not None else list(experiment.seeds)


def _describe(algo: str):
    return describe(algorithm(algo).config_class())


def _check_overrides_apply(overrides: dict, methods) -> None:
    known = {f for method in methods for f, *_ in _describe(method.algo)}
    for key in overrides:
        if key not in known:
            raise unknown("config key for the selected methods", key, known)


def measured_rates(results: Path) -> pd.DataFrame:
    """Budget units per second of every finished run: profile, env, algo (the method), algorithm, rate, and
    whether its profile may stand in for another's (`_stands_in`)."""
    runs = store.load_runs(results)
    done = runs[(runs.state == RunState.DONE) & (runs.wall_time_s > 0)].copy() if not runs.empty else runs
    if done.empty:
        return pd.DataFrame(columns=["profile", "env", "algo", "algorithm", "rate", "stands_in"])
    units = done.apply(lambda r: r.episodes if r.unit == "episodes" else r.env_steps, axis=1)
    done["rate"] = units / done["wall_time_s"]
    done["stands_in"] = done.profile.map(_stands_in)
    return done[["profile", "env", "algo", "algorithm", "rate", "stands_in"]]


def _stands_in(profile_name: str) -> bool:
    """An experiment's own profile (not in the registry) stands in; a registry profile where it says so."""
    return profile_name not in profiles() or profiles()[profile_name].rates_stand_in


def rate_of(rates: pd.DataFrame, spec) -> tuple[float, str]:
    """The median rate of the finished runs of this method on this environment under the same profile; else
    under the profiles that may stand in for it too; else of any method of the same algorithm there (a named
    variant of it); else the default."""
    key = spec.key
    usable = rates[(rates.env == key.env) & ((rates.profile == key.profile) | rates.stands_in)]
    same = usable[(usable.profile == key.profile) & (usable.algo == key.algo)]
    if not same.empty:
        return float(same.rate.median()), "measured"
    for chosen in (usable[usable.algo == key.algo], usable[usable.algorithm == spec.method.algo]):
        if chosen.empty:
            continue
        methods = sorted(set(chosen.algo) - {key.algo})
        return float(chosen.rate.median()), (f"measured on {', '.join(sorted(set(chosen.profile)))}"
                                             + (f" ({', '.join(methods)})" if methods else ""))
    return DEFAULT_RATES[spec.plan.spec.kind], "default"


def _progress(run: PlannedRun, results: Path) -> int:
    """What a resumable run has done already, in its budget's unit, as its status records it (0 where
    nothing is stored or it cannot be read: the estimate then counts the whole budget)."""
    if run.state != RunState.PARTIAL:
        return 0
    try:
        status = store.read_status(run.key.directory(results)) or {}
    except store.UnreadableFile:
        return 0
    done = status.get("episodes" if run.spec.plan.unit == "episodes" else "env_steps")
    return int(done) if isinstance(done, int) and not isinstance(done, bool) and done > 0 else 0


def estimate(runs: list[PlannedRun], results: Path) -> pd.DataFrame:
    """Remaining compute per run in core-seconds: what is left of its budget (a partial run's progress
    counted off) at measured rates where they exist (`rate_of`), else DEFAULT_RATES."""
    rates = measured_rates(results)
    rows = []
    for run in runs:
        spec = run.spec
        rate, source = rate_of(rates, spec)
        remaining = (0 if run.state in (RunState.DONE, RunState.CONFLICT)
                     else max(spec.plan.budget - _progress(run, results), 0))
        rows.append({"env": spec.key.env, "algo": spec.key.algo, "seed": spec.key.seed, "budget": spec.plan.budget,
                     "unit": spec.plan.unit, "state": run.state, "rate": rate, "rate_source": source,
                     "core_seconds": remaining / rate})
    return pd.DataFrame(rows)
