"""Backfill a committed report's looks.json from its git history: every committed version of the report's
final_scores.csv is a look its readers took, so each claim's seeds at each version become its recorded looks,
oldest first (reports older than looks.json did not record them). The report's next regeneration then labels
a verdict read again on added seeds as the later look it is.

    python scripts/looks_from_history.py reproduction reports/reproduction
"""

from __future__ import annotations

import argparse
import io
import subprocess
from pathlib import Path

import pandas as pd

from suite.matrix import experiment
from suite.report import verdicts


def versions(path: Path) -> list[str]:
    """The commits that changed `path`, oldest first."""
    log = subprocess.run(["git", "log", "--format=%H", "--", str(path)], capture_output=True, text=True, check=True)
    return log.stdout.split()[::-1]


def looks_at(commit: str, path: Path, claims) -> list[verdicts.Look]:
    shown = subprocess.run(["git", "show", f"{commit}:{path}"], capture_output=True, text=True)
    if shown.returncode != 0 or not shown.stdout.strip():
        return []
    scores = pd.read_csv(io.StringIO(shown.stdout))
    found = []
    for claim in claims:
        on = scores[scores.env == claim.env]
        seeds = tuple(sorted(int(s) for s in on[on.algo == claim.method].seed))
        baseline = tuple(sorted(int(s) for s in on[on.algo == claim.baseline].seed))
        if seeds and baseline:
            found.append(verdicts.Look(claim.family, claim.env, claim.method, claim.baseline, seeds, baseline))
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment")
    parser.add_argument("report", type=Path, help="the committed report's folder")
    args = parser.parse_args()
    claims = experiment.load(args.experiment).claims
    scores = args.report / "final_scores.csv"
    looks: list[verdicts.Look] = []
    for commit in versions(scores):
        for look in looks_at(commit, scores, claims):
            looks = verdicts.with_look(looks, look)
    verdicts.write_looks(args.report, looks)
    print(f"{len(looks)} looks at {len(claims)} claims over {len(versions(scores))} versions of {scores}")


if __name__ == "__main__":
    main()
