"""The report's opening: which experiment and profile, from which runs and commits, what is planned and
finished, and that measured and published numbers are never mixed."""

from __future__ import annotations

import datetime
from pathlib import Path

from suite.envs.registry import env_spec
from suite.report import tables
from suite.report.record import Record, fill_command, planned_runs
from suite.report.sections import Part, always
from suite.report.words import plural
from suite.core.names import plain_id
from suite.run.provenance import git_commit

NOTHING_PUBLISHED = ("Every number and every curve here is **measured** by this suite; the paper's Table 1 (continuous "
                     "tasks) has none of this experiment's tasks.")
PUBLISHED = ("Every number in `table1.*` and every curve is **measured** by this suite. The block "
             "`table1_published.*` is the paper's Table 1 **as published** (\"over 5 trials\", 10⁶ steps, Reacher "
             "10⁵, BipedalWalker 3.5·10⁵; on the MuJoCo tasks its DDPG and TD3 rows repeat the TD3 paper's numbers, "
             "which are over 10 trials; `suite/data/published_results.csv` in this repository), shown for comparison "
             "and never mixed with the measured numbers. A measured cell names its number of seeds and its budget "
             "where they differ from the paper's.")


shows = always


def write(record: Record, out: Path) -> Part:
    experiment, runs, task_names = record.experiment, record.runs, record.task_names
    profile = experiment.profile
    commits = sorted(set(runs["commit"].dropna()))
    seeds = sorted(set(runs.seed))
    planned = planned_runs(experiment)
    planned_seeds = sorted({seed for _, _, seed in planned})
    planned_done = set(zip(record.done.env, record.done.algo, record.done.seed)) & set(planned)
    budgets = "; ".join(f"{task_names.get(env, env)} {budget:,} {env_spec(env).budget_unit}"
                        for env, budget in record.budgets.items())
    nothing = ([] if record.holds_experiment else
               [f"**Nothing of this experiment is stored yet**: {fill_command(experiment)} runs it. Below, only the "
                f"other finished runs of profile `{profile.name}`.", ""])
    return Part([
        f"# Report: experiment `{experiment.name}`, profile `{profile.name}`", "", *nothing,
        experiment.description.strip(), "",
        f"Profile `{profile.name}`: {profile.description}.", "",
        f"Generated {datetime.date.today().isoformat()} by `suite report` at commit {git_commit()}, from "
        f"{plural(len(runs), 'stored run')} (commits of the runs: {', '.join(sorted({plain_id(c, 12) for c in commits}))}).", "",
        f"Finished: {len(planned_done)} of the experiment's {len(planned)} planned runs (the others are listed at "
        "the end).", "",
        f"Seeds planned: {', '.join(map(str, planned_seeds))}"
        + ("" if seeds == planned_seeds else f" (stored: {', '.join(map(str, seeds)) or 'none'})")
        + f". Budgets: {budgets}.", "",
        PUBLISHED if _published(record) else NOTHING_PUBLISHED, ""])


def _published(record: Record) -> bool:
    return bool(set(tables.published().task) & set(record.experiment.envs()))
