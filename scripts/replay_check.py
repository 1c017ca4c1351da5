"""Does this install compute what the committed runs computed? Replay the first steps (or episodes) of stored
runs from their config.json and compare episodes.csv row by row, every column exactly.

A fresh install that gives other versions of the simulator or torch than a run recorded can depart within
a few episodes (issue 43: mujoco 4.1.0 against 4.0.1); `pip install -c constraints.txt` gives the versions
the committed studies used. Nothing is written to the stored runs; the replays go to a temporary folder.

    python scripts/replay_check.py results/claims/HalfCheetah-v5/td3/seed-0 results/claims/Hopper-v5/amtd/seed-0 --steps 5000
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import pandas as pd

from suite.core.errors import UsageError
from suite.run.loop import Run
from suite.run.provenance import package_versions, version_changes
from suite.run.replay import first_difference, replay_spec
from suite.run.rundir import RunDir
from suite.run.state import RunState


def check(run_dir: Path, budget: int, unit: str, scratch: Path) -> tuple[bool, str]:
    """(identical, one line saying what was compared and where it first departed)."""
    spec = replay_spec(run_dir, budget, unit)
    changes = version_changes(RunDir(run_dir).recorded_packages(), package_versions())
    versions = f"; recorded versions differ from this install: {', '.join(changes)}" if changes else ""
    if Run(spec, scratch).execute() != RunState.DONE:
        return False, f"{run_dir}: the replay did not finish{versions}"
    replayed = pd.read_csv(spec.key.directory(scratch) / "episodes.csv")
    stored = pd.read_csv(run_dir / "episodes.csv")
    where = first_difference(replayed, stored)
    if where is None:
        return True, f"{run_dir}: identical for {len(replayed)} episodes ({budget:,} {unit}){versions}"
    return False, f"{run_dir}: DIFFERENT within {budget:,} {unit}, first at {where}{versions}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", type=Path, nargs="+", help="stored runs' directories (their config.json is read)")
    budget = parser.add_mutually_exclusive_group(required=True)
    budget.add_argument("--steps", type=int, help="steps to replay of each continuous run")
    budget.add_argument("--episodes", type=int, help="episodes to replay of each discrete run")
    args = parser.parse_args()
    unit = "steps" if args.steps is not None else "episodes"
    amount = args.steps if args.steps is not None else args.episodes
    if amount < 1:
        parser.error(f"--{unit} must be >= 1, got {amount}")
    identical = True
    for run_dir in args.run_dirs:
        with tempfile.TemporaryDirectory(prefix="replay-") as scratch:
            try:
                same, line = check(run_dir, amount, unit, Path(scratch))
            except UsageError as error:
                same, line = False, f"{run_dir}: {error}"
        identical &= same
        print(line, flush=True)
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
