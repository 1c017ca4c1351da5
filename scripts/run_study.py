"""Run an experiment one run at a time, seed-major, and commit each run to git as it finishes.

For long studies on few cores (the claims study): seed-major order means that a study cut short holds
every task at the same number of seeds; committing each finished run (its directory without the
checkpoint, which .gitignore keeps out) means a machine that is lost loses only the run in flight.
Start one per core; two instances never run the same run (each run holds its lock), and a stopped
study resumes with the same command.

    nohup nice -n 10 python scripts/run_study.py claims > study-a.log 2>&1 &

`--code DIR` runs every run from another checkout of the suite (a `git worktree` at the study's commit),
so that work on this tree beside a long study cannot change what its runs compute; runs are still
stored in, and committed from, this tree's `--results`.

    git worktree add --detach ../study HEAD
    nohup nice -n 10 python scripts/run_study.py why-halfcheetah --code ../study > study-a.log 2>&1 &
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from suite.envs.registry import KINDS, env_spec
from suite.matrix import experiment
from suite.matrix.plan import plan
from suite.run.locks import RunLock
from suite.run.state import RunState


def held_elsewhere(run_dir: Path) -> bool:
    """Another live process (the other core's instance) holds this run."""
    if not (run_dir / ".lock").exists():
        return False
    lock = RunLock(run_dir)
    if lock.acquire():
        lock.release()
        return False
    return True


def commit(run_dir: Path, message: str) -> None:
    """git add + commit of one run directory, retried while another git process holds the index."""
    for _ in range(30):
        added = subprocess.run(["git", "add", "--", str(run_dir)], capture_output=True, text=True)
        done = added.returncode == 0 and subprocess.run(
            ["git", "commit", "-q", "-m", message, "--", str(run_dir)], capture_output=True, text=True).returncode == 0
        if done:
            return
        time.sleep(2)
    print(f"could not commit {run_dir}: commit it by hand", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", help="experiment file or name (experiments/*.toml)")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--no-commit", action="store_true", help="leave finished runs uncommitted")
    parser.add_argument("--code", type=Path, default=None,
                        help="a checkout of the suite to run every run from (default: this one)")
    parser.add_argument("--kind", choices=KINDS, default=None,
                        help="only the runs on environments of this kind (e.g. the continuous part of a study whose "
                             "discrete runs wait for a change of defaults)")
    args = parser.parse_args()
    if args.code is not None and not (args.code / "suite" / "__main__.py").is_file():
        parser.error(f"--code {args.code}: not a checkout of the suite (no suite/__main__.py)")
    results = args.results.resolve()
    chosen = experiment.load(args.experiment)
    runs = sorted((r for r in plan(chosen, args.results) if args.kind in (None, env_spec(r.key.env).kind)),
                  key=lambda r: r.key.seed)
    for run in runs:
        key = run.key
        state = plan(chosen, args.results, [key.algo], [key.env], [key.seed])[0].state
        if state in (RunState.DONE, RunState.CONFLICT, RunState.FAILED) or held_elsewhere(key.directory(args.results)):
            continue
        print(f"{time.strftime('%H:%M:%S')} {key}", flush=True)
        subprocess.run([sys.executable, "-m", "suite", "run", "--all", "--experiment", args.experiment,
                        "--results", str(results), "--algos", key.algo, "--envs", key.env,
                        "--seeds", str(key.seed), "--workers", "1"], check=False, cwd=args.code)
        after = plan(chosen, args.results, [key.algo], [key.env], [key.seed])[0].state
        print(f"{time.strftime('%H:%M:%S')} {key}: {after}", flush=True)
        if after == RunState.DONE and not args.no_commit:
            commit(key.directory(args.results), f"{chosen.name} study: {key.env}/{key.algo}/seed-{key.seed} done")
        if after in (RunState.PARTIAL, RunState.NEW) and not held_elsewhere(key.directory(args.results)):
            return 130                                          # stopped: resume with the same command
    return 0


if __name__ == "__main__":
    sys.exit(main())
