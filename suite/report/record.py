"""What a report is computed from, read from the stores once: one typed record that every section reads.

Its tables have fixed columns even when empty (a section filters, it never checks whether a column exists),
and `metrics.of_method(table, env, method)` is the one filter of a task's method.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from suite.core.errors import UsageError
from suite.core.names import markdown_cell, one_line
from suite.envs.registry import env_spec, plan_env
from suite.matrix.experiment import DEFAULT_EXPERIMENT, Experiment
from suite.matrix.plan import measured_rates, planned_cells, rate_of
from suite.methods.registry import algorithm, algorithms
from suite.report import aggregate, figures
from suite.run import store
from suite.run.state import RunState

KEY = ["profile", "env", "algo", "seed"]
COLUMNS = {
    "runs": store.RUN_COLUMNS,
    "evaluations": [*KEY, "step", "episode", "return_mean"],
    "episodes": [*KEY, "episode", "step", "return"],
    "scores": ["env", "algo", "seed", "score"],
    "traces": [*KEY, "episode", "path"],
}
"""The columns each table always has (a store's tables may add more: the agents' own metrics)."""


def _fixed(frame: pd.DataFrame, table: str) -> pd.DataFrame:
    missing = [c for c in COLUMNS[table] if c not in frame]
    return frame.assign(**{c: pd.Series(dtype=object) for c in missing}) if missing else frame


def _concat(frames: list[pd.DataFrame], table: str) -> pd.DataFrame:
    frames = [frame for frame in frames if not frame.empty]
    return _fixed(pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(), table)


def _of_runs(frame: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The rows of `frame` that belong to `runs` (an empty table keeps its columns as they are)."""
    return frame.merge(runs[KEY]) if not frame.empty else frame


def _load_runs(stores: list[Path]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The runs of every store and their done runs' evaluations; a run (profile, env, method, seed) stored in
    two of them is refused by name, since the report could not say which one its numbers are from."""
    stored = [store.read_runs(results) for results in stores]
    runs = _concat([s.runs for s in stored], "runs")
    twice = runs[runs.duplicated(KEY, keep=False)]
    if not twice.empty:
        copies = twice.groupby(KEY, sort=False)["path"].apply(list)
        first = copies.iloc[0]
        raise UsageError(f"the same run is in two of the results directories: {first[0]} and {first[1]}"
                         + (f" ({len(copies)} runs in all stored more than once)" if len(copies) > 1 else "")
                         + "; report them separately or remove one copy")
    return runs, _concat([s.evaluations for s in stored], "evaluations")


def _display_names(experiment: Experiment, runs: pd.DataFrame) -> dict[str, str]:
    """Method → display name: the registry's, then the stored runs' own, then the experiment's; each one line
    (a stored name comes from a results directory somebody else may have written)."""
    display = {name: entry.display for name, entry in algorithms().items()}
    display.update({r.algo: r.display for r in runs.itertuples() if isinstance(r.display, str)})
    display.update({name: method.display for name, method in experiment.methods.items()})
    return {name: one_line(text) for name, text in display.items()}


def _task_name(env: str) -> str:
    """A task's display name; a stored folder that names no environment (a corrupt run's) stands as itself, made
    safe for the report's Markdown."""
    try:
        return env_spec(env).display
    except UsageError:
        return markdown_cell(env)


def planned_pairs(experiment: Experiment) -> list[tuple[str, str]]:
    return list(dict.fromkeys((env, m) for block in experiment.matrix for env in block.envs for m in block.methods))


def planned_runs(experiment: Experiment) -> list[tuple[str, str, int]]:
    """(env, method, seed) of every run the experiment's matrix plans, in its order (`plan.planned_cells`)."""
    return list(dict.fromkeys((env, method, seed) for _, env, method, seed in planned_cells(experiment)))


def fill_command(experiment: Experiment) -> str:
    """The command that runs `experiment` under its profile, as a report names it."""
    flag = "" if experiment.name == DEFAULT_EXPERIMENT else f" --experiment {experiment.name}"
    return f"`suite run --all{flag} --profile {experiment.profile.name}`"


def x_of(envs) -> str:
    """What evaluation curves are aligned on: episodes where every environment is discrete, else steps."""
    return "episode" if all(env_spec(env).kind == "discrete" for env in envs) else "step"


@dataclass
class Record:
    experiment: Experiment
    stores: list[Path]
    runs: pd.DataFrame              # the profile's stored runs at the planned budgets
    off_budget: pd.DataFrame        # the profile's runs at another budget: listed, never counted
    off_plan: pd.DataFrame          # runs of a planned method and task at a seed the experiment does not plan: listed,
                                    # never counted (another study's seeds in a shared store)
    done: pd.DataFrame              # the finished ones of `runs`
    evaluations: pd.DataFrame       # of the finished runs
    episodes: pd.DataFrame
    traces: pd.DataFrame            # the finished runs' stored episode traces (path per episode)
    scores: pd.DataFrame            # each finished run's final score (`aggregate.run_scores`)
    budgets: dict[str, int]         # the planned budget per task
    names: dict[str, str]           # method → its display name, plain (figures, LaTeX)
    md_names: dict[str, str]        # method → its display name as Markdown text (pipes escaped)
    task_names: dict[str, str]      # env id → its display name
    colours: dict[str, str]         # method → its colour in every figure
    earlier_looks: list = field(default_factory=list)   # what the report already in the out folder judged
    looks_known: bool = True        # False where that folder's looks.json could not be read
    _derived: dict[Callable, Any] = field(default_factory=dict, repr=False)

    @property
    def holds_experiment(self) -> bool:
        """Whether any stored run (finished or not) is one the experiment plans; else the report is of the
        profile's other finished runs only."""
        return not self.planned(self.runs).empty

    def planned(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The rows of the (env, method) pairs the experiment's matrix plans: a finished run of the same
        profile on another task (another experiment's, or a one-off run) must not enter its statistics."""
        return frame.merge(pd.DataFrame(planned_pairs(self.experiment), columns=["env", "algo"]))

    def budget_text(self, env: str) -> str:
        """A task's planned budget with its unit, as every verdict and caption names it."""
        return f"{self.budgets[env]:,} {env_spec(env).budget_unit}"

    def declared(self, method: str, figure: str) -> str | None:
        """The episodes.csv columns (a regular expression) that `method`'s agent declares for `figure`
        (its `FIGURE_COLUMNS`), None where it declares none."""
        agent = algorithm(self.experiment.methods[method].algo).agent_class()
        return getattr(agent, "FIGURE_COLUMNS", {}).get(figure)

    def run_hours(self, env: str, method: str) -> float:
        """Core-hours of one run of `method` on `env` at the experiment's budget, at the dry-run's rates (the
        median of the stored finished runs of that pairing, else the fallbacks `plan.rate_of` names)."""
        from suite.run.runner import build_spec
        spec = build_spec(self.experiment.methods[method], env, 0, self.experiment.profile)
        return spec.plan.budget / rate_of(self.derived(_rates), spec)[0] / 3600

    def derived(self, compute: Callable[[Record], Any]) -> Any:
        """`compute(self)`, computed the first time anything asks for it and kept (what more than one section
        shows: `suite.report.findings`); `compute` is a module-level function, its own key."""
        if compute not in self._derived:
            self._derived[compute] = compute(self)
        return self._derived[compute]


def _rates(record: Record) -> pd.DataFrame:
    """The stores' measured rates of finished runs (`plan.measured_rates`), read once per record."""
    return pd.concat([measured_rates(results) for results in record.stores], ignore_index=True)


def read(stores: list[Path], experiment: Experiment) -> Record:
    """The record of `experiment`'s profile from one store or several (read together as one)."""
    profile = experiment.profile.name
    runs, evaluations = _load_runs(stores)
    if (runs.profile == profile).sum() == 0:
        raise UsageError(f"no runs of profile {profile!r} under {', '.join(map(str, stores))} (profiles there: "
                         f"{', '.join(sorted(set(runs.profile))) or 'none'}): nothing to report; "
                         f"{fill_command(experiment)} runs it (--dry-run first shows what that costs)")
    runs = runs[runs.profile == profile]
    if runs.merge(pd.DataFrame(planned_pairs(experiment), columns=["env", "algo"])).empty and \
            not (runs.state == RunState.DONE).any():
        raise UsageError(f"nothing to report: no stored run of experiment {experiment.name!r} (profile {profile!r}) "
                         f"under {', '.join(map(str, stores))}; {fill_command(experiment)} runs it (--dry-run first "
                         "shows what that costs)")
    budgets = {env: plan_env(env, experiment.profile).budget for env in experiment.envs()}
    planned = runs.env.map(budgets)
    off_budget = runs[planned.notna() & runs.budget.notna() & (runs.budget != planned)]
    runs = runs.drop(off_budget.index)
    seeds = set(planned_runs(experiment))
    pairs = set(planned_pairs(experiment))
    outside = [(env, algo) in pairs and (env, algo, int(seed)) not in seeds
               for env, algo, seed in zip(runs.env, runs.algo, runs.seed)]
    off_plan = runs[outside] if len(runs) else runs
    runs = runs.drop(off_plan.index)
    done = runs[runs.state == RunState.DONE]
    evaluations = _of_runs(evaluations, done)
    done_dirs = store.run_dirs_of(done)
    episodes = _fixed(store.load_table(done_dirs, "episodes.csv"), "episodes")
    traces = _fixed(store.list_traces(done_dirs), "traces")
    scores = _fixed(aggregate.run_scores(evaluations) if not evaluations.empty else pd.DataFrame(), "scores")
    names = _display_names(experiment, runs)
    return Record(experiment=experiment, stores=stores, runs=runs, off_budget=off_budget, off_plan=off_plan, done=done,
                  evaluations=evaluations, episodes=episodes, traces=traces, scores=scores, budgets=budgets,
                  names=names, md_names={name: markdown_cell(text) for name, text in names.items()},
                  task_names={env: _task_name(env) for env in set(runs.env) | set(experiment.envs())},
                  colours=figures.palette(experiment.method_names(), fixed=list(algorithms())))
