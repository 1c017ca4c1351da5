"""Which code computed each run of an experiment: the digest of its compute source (`provenance.COMPUTE_PATHS`).

A study's runs are often computed across many commits; what matters is whether the code that computes a run
changed, not the commit. Each run's digest is the one it recorded, else the one of its recorded commit
computed from git where that commit is clean and in this repository; a run recorded at a '-dirty' commit
(uncommitted changes) cannot be identified, and the report says so rather than guess.
"""

from __future__ import annotations

import pandas as pd

from suite.report.metrics import of_method
from suite.core.names import markdown_cell, plain_id
from suite.run.provenance import COMPUTING_PACKAGES, digest_at_commit

UNCOMMITTED = "unknown: uncommitted changes at its commit"
NOT_HERE = "unknown: its commit is not in this repository"


def with_digests(runs: pd.DataFrame) -> pd.DataFrame:
    """`runs` with `digest` (None where unknown) and `digest_source` (recorded / from its commit / why unknown)."""
    digests, sources = [], []
    for run in runs.itertuples():
        recorded = getattr(run, "code_digest", None)
        if isinstance(recorded, str) and recorded:
            digests.append(recorded)
            sources.append("recorded")
        elif str(run.commit).endswith("-dirty"):
            digests.append(None)
            sources.append(UNCOMMITTED)
        else:
            digest = digest_at_commit(str(run.commit))
            digests.append(digest)
            sources.append("from its commit" if digest else NOT_HERE)
    return runs.assign(digest=digests, digest_source=sources)


def section(runs: pd.DataFrame, methods: list[str], envs: list[str], display, env_names) -> list[str]:
    """The report's paragraph and table: how many versions of the compute source computed the experiment's
    finished runs, and which runs each computed, per task and method."""
    if runs.empty:
        return []
    runs = with_digests(runs)
    known = runs[runs.digest.notna()]
    versions = list(dict.fromkeys(known.sort_values(["commit"]).digest))
    unknown = runs[runs.digest.isna()]
    lines = ["## Code identity", "",
             "Each finished run's compute source (agents, harness, environments, configuration: "
             "`suite/run/provenance.py` COMPUTE_PATHS) by its digest: the one the run recorded, else the one of its "
             "recorded commit, computed from git where that commit is clean. "]
    if len(versions) == 1 and unknown.empty:
        lines[-1] += f"All {len(runs)} runs were computed by one version of that code ({plain_id(versions[0])})."
    else:
        lines[-1] += (f"The {len(runs)} runs were computed by {len(versions)} identified "
                      f"version{'s' if len(versions) != 1 else ''} of that code"
                      + (f" and {len(unknown)} by code that cannot be identified (see the table)"
                         if not unknown.empty else "")
                      + ": a difference between methods whose runs differ in code may come from the code, not the "
                      "method. `scripts/compare_stores.py` checks whether a change of code left the numbers unchanged.")
    names = {digest: f"v{i + 1}" for i, digest in enumerate(versions)}
    lines += ["", "| version | digest | runs | commits |", "|---|---|---|---|"]
    for digest in versions:
        of = known[known.digest == digest]
        lines.append(f"| {names[digest]} | `{plain_id(digest)}` | {len(of)} | "
                     + ", ".join(sorted({plain_id(c, 12) for c in of.commit})) + " |")
    for why, of in unknown.groupby("digest_source"):
        lines.append(f"| unknown | — | {len(of)} | " + ", ".join(sorted({plain_id(c, 12) for c in of.commit}))
                     + f" ({why.removeprefix('unknown: ')}) |")
    lines += ["", "| task | method | version per seed |", "|---|---|---|"]
    for env in envs:
        for method in methods:
            of = of_method(runs, env, method).sort_values("seed")
            if not of.empty:
                lines.append(f"| {env_names.get(env, env)} | {display[method]} | "
                             + ", ".join(f"{r.seed}: {names.get(r.digest, 'unknown')}" for r in of.itertuples()) + " |")
    return lines + [""]


def _segments(path: str) -> tuple[list[dict] | None, dict]:
    """A run's recorded segments (None where it records none: a run stored before they were) and the
    versions of its first start (config.json)."""
    from suite.run.rundir import RunDir
    from suite.run.store import UnreadableFile
    try:
        run_dir = RunDir(path)
        return run_dir.segments() or None, run_dir.recorded_packages()
    except UnreadableFile:
        return None, {}


def _computed_with(packages: dict) -> str:
    return ", ".join(f"{name} {packages[name]}" for name in COMPUTING_PACKAGES if name in packages)


def run_name(run) -> str:
    return f"{run.env}/{run.algo}/seed-{run.seed}"


def mixed_versions(versions: tuple, runs: pd.DataFrame, env: str, method: str, baseline: str) -> bool:
    """Whether the finished runs of `method` and `baseline` on `env` were computed under more than one set of
    versions (segment by segment), from `version_sets(runs)`."""
    sets = versions[0]
    return len({v for r in runs.itertuples() if r.env == env and r.algo in (method, baseline)
                for v in sets[run_name(r)]}) > 1


def version_sets(runs: pd.DataFrame) -> tuple[dict[str, set[str]], list[str], list[str]]:
    """Per run (env/method/seed-n) the version sets of its segments; the runs resumed before segments were
    recorded; the runs whose segments differ in code or versions. Reads every run's segments.json: a report
    computes it once (`Record.once`)."""
    sets, unknown_resumes, mixed = {}, [], []
    for run in runs.itertuples():
        segments, first = _segments(run.path)
        name = run_name(run)
        if segments is None:
            sets[name] = {_computed_with(first)} if first else {"not recorded"}
            if not pd.isna(run.starts) and run.starts > 1:
                unknown_resumes.append(name)
            continue
        sets[name] = {_computed_with(s.get("packages") or {}) for s in segments}
        if len(sets[name]) > 1 or len({s.get("code_digest") for s in segments}) > 1:
            mixed.append(name)
    return sets, unknown_resumes, mixed


def versions_section(runs: pd.DataFrame, versions: tuple, tests: list[tuple[str, str, str]], display,
                     env_names) -> list[str]:
    """Which package versions (and CPU kernels) computed each finished run, segment by segment: the sets
    found, the runs whose segments differ in code or versions, and per compared pair whether its runs were
    computed under one set (`versions`: `version_sets(runs)`). A run stored before segments were recorded is
    known by its first start only."""
    if runs.empty:
        return []
    sets, unknown_resumes, mixed = versions
    found = sorted({v for values in sets.values() for v in values})
    label = {v: f"s{i + 1}" for i, v in enumerate(found)}
    lines = ["### Package versions and segments", "",
             "What computed each run besides its code: the versions of " + ", ".join(COMPUTING_PACKAGES)
             + ", recorded at every start and resume (segments.json); a run stored before segments were recorded "
             "is known by its first start only.", "", "| set | versions | runs |", "|---|---|---|"]
    lines += [f"| {label[v]} | {markdown_cell(v)} | {sum(v in s for s in sets.values())} |" for v in found]
    lines.append("")
    if mixed:
        lines += [f"Runs whose segments differ in code or versions ({len(mixed)}): {markdown_cell(', '.join(mixed))}.", ""]
    if unknown_resumes:
        lines += [f"Runs resumed before segments were recorded, their later segments unknown ({len(unknown_resumes)}): "
                  f"{markdown_cell(', '.join(unknown_resumes))}.", ""]
    rows = []
    for env, method, baseline in dict.fromkeys(tests):
        names = [run_name(r) for r in runs.itertuples() if r.env == env and r.algo in (method, baseline)]
        used = sorted({v for n in names for v in sets[n]})
        if names:
            rows.append(f"| {env_names.get(env, env)} | {display.get(method, method)} vs {display.get(baseline, baseline)} | "
                        + ("one set (" + label[used[0]] + ")" if len(used) == 1 else
                           "**mixed**: " + "; ".join(f"{label[v]}: " + markdown_cell(", ".join(n for n in names if v in sets[n]))
                                                   for v in used)) + " |")
    if rows:
        lines += ["| task | compared | versions of its runs |", "|---|---|---|", *rows, ""]
    return lines

