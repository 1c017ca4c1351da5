"""Which code computed each run of an experiment: the digest of its compute source (`provenance.COMPUTE_PATHS`).

A study's runs are often computed across many commits; what matters is whether the code that computes a run
changed, not the commit. Each run's digest is the one it recorded, else the one of its recorded commit
computed from git where that commit is clean and in this repository; a run recorded at a '-dirty' commit
(uncommitted changes) cannot be identified, and the report says so rather than guess.
"""

from __future__ import annotations

import pandas as pd

from suite.run.provenance import digest_at_commit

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
        lines[-1] += f"All {len(runs)} runs were computed by one version of that code ({versions[0]})."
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
        lines.append(f"| {names[digest]} | `{digest}` | {len(of)} | "
                     + ", ".join(sorted({c[:12] for c in of.commit})) + " |")
    for why, of in unknown.groupby("digest_source"):
        lines.append(f"| unknown | — | {len(of)} | " + ", ".join(sorted({str(c)[:12] for c in of.commit}))
                     + f" ({why.removeprefix('unknown: ')}) |")
    lines += ["", "| task | method | version per seed |", "|---|---|---|"]
    for env in envs:
        for method in methods:
            of = runs[(runs.env == env) & (runs.algo == method)].sort_values("seed")
            if not of.empty:
                lines.append(f"| {env_names.get(env, env)} | {display[method]} | "
                             + ", ".join(f"{r.seed}: {names.get(r.digest, 'unknown')}" for r in of.itertuples()) + " |")
    return lines + [""]
