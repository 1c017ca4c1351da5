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

`--time-limit 2h30m` ends the study before a working stretch does: the run in flight checkpoints and
stops (`suite run --time-limit`), is packed (`suite pack`) to `carried/<profile>/<env>/<method>/seed-<n>.runpack`
and that one file is committed; the same command on any machine, in a fresh clone, unpacks it
(`suite unpack`) and resumes it, and the commit that adds the finished run removes its carried file.
The pack and its commit come after the run stops, inside the limit (PACK_RESERVE_S).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import zipfile
from pathlib import Path

from suite.envs.registry import KINDS, env_spec
from suite.matrix import experiment
from suite.matrix.plan import plan
from suite.run import carry
from suite.run.deadline import EXIT_TIME_LIMIT, Deadline, parse_duration
from suite.run.locks import RunLock
from suite.run.state import RunState
from suite.run.store import RunKey, read_status

PACK_RESERVE_S = 600.0
"""Seconds of the time limit kept for packing the stopped run (LZMA over a replay buffer of up to 10⁶ rows,
about a minute or two a run) and committing it, while the other core's instance may pack too."""


def held_elsewhere(run_dir: Path) -> bool:
    """Another live process (the other core's instance) holds this run."""
    if not (run_dir / ".lock").exists():
        return False
    lock = RunLock(run_dir)
    if lock.acquire():
        lock.release()
        return False
    return True


def commit(paths: list[Path], message: str) -> None:
    """git add + commit of these paths (a run directory, a carried file; a removed one is staged as removed),
    retried while another git process holds the index."""
    names = [str(path) for path in paths]
    for _ in range(30):
        added = subprocess.run(["git", "add", "-A", "--", *names], capture_output=True, text=True)
        done = added.returncode == 0 and subprocess.run(
            ["git", "commit", "-q", "-m", message, "--", *names], capture_output=True, text=True).returncode == 0
        if done:
            return
        time.sleep(2)
    print(f"could not commit {', '.join(names)}: commit by hand", flush=True)


def carried_path(carried: Path, key: RunKey) -> Path:
    """The one path a run's packed file is carried at, replaced each time it is carried."""
    return carried / key.profile / key.env / key.algo / f"seed-{key.seed}{carry.SUFFIX}"


def local_progress(run_dir: Path) -> int:
    """The environment steps a run here has reached and can resume from (0 where it has no checkpoint)."""
    from suite.run.checkpoint import latest
    if latest(run_dir / "checkpoint") is None:
        return 0
    return int((read_status(run_dir) or {}).get("env_steps") or 0)


def bring_back(packed: Path, run_dir: Path, results: Path) -> None:
    """Unpack a carried run where it is further along than what this machine holds (a fresh clone holds
    nothing; the machine that packed it holds the same run, and keeps its own)."""
    steps = carry.describe(packed)["env_steps"]
    here = local_progress(run_dir)
    if steps <= here:
        return
    replace = run_dir.exists() and any(run_dir.iterdir())
    subprocess.run([sys.executable, "-m", "suite", "unpack", str(packed), "--results", str(results),
                    *(["--replace"] if replace else [])], check=True)


def packed_steps(packed: Path) -> int:
    """The steps in the manifest of a file this process just had packed (read as it is, without this process's
    imported, possibly older, reading of the format)."""
    with zipfile.ZipFile(packed) as archive:
        return int(json.loads(archive.read(carry.MANIFEST))["env_steps"])


def mebibytes(path: Path) -> str:
    return f"{path.stat().st_size / 2**20:.1f} MiB"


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
    parser.add_argument("--time-limit", type=parse_duration, default=None, metavar="DURATION",
                        help="e.g. 2h30m: stop the run in flight in time to pack and commit it (then exit 75)")
    parser.add_argument("--carried", type=Path, default=Path("carried"),
                        help="where stopped runs are carried as packed files (default ./carried)")
    parser.add_argument("--pack-reserve", type=float, default=PACK_RESERVE_S, metavar="SECONDS",
                        help="seconds of the time limit kept for packing and committing the stopped run")
    args = parser.parse_args()
    deadline = Deadline.after(args.time_limit) if args.time_limit else None
    if deadline is not None and args.time_limit <= 2 * args.pack_reserve:
        parser.error(f"--time-limit must be longer than twice the {args.pack_reserve:.0f} s kept for packing")
    if args.code is not None and not (args.code / "suite" / "__main__.py").is_file():
        parser.error(f"--code {args.code}: not a checkout of the suite (no suite/__main__.py)")
    results = args.results.resolve()
    chosen = experiment.load(args.experiment)
    runs = sorted((r for r in plan(chosen, args.results) if args.kind in (None, env_spec(r.key.env).kind)),
                  key=lambda r: r.key.seed)
    for run in runs:
        key = run.key
        run_dir, packed = key.directory(args.results), carried_path(args.carried, key)
        if held_elsewhere(run_dir):
            continue
        if packed.exists():
            bring_back(packed, run_dir, results)
        state = plan(chosen, args.results, [key.algo], [key.env], [key.seed])[0].state
        if state in (RunState.DONE, RunState.CONFLICT, RunState.FAILED) or held_elsewhere(run_dir):
            continue
        limit = [] if deadline is None else ["--time-limit", f"{deadline.remaining() - args.pack_reserve:.0f}"]
        if deadline is not None and deadline.remaining() < 2 * args.pack_reserve:
            print(f"{time.strftime('%H:%M:%S')} time limit: {key} not started", flush=True)
            return EXIT_TIME_LIMIT
        print(f"{time.strftime('%H:%M:%S')} {key}", flush=True)
        exit_code = subprocess.run([sys.executable, "-m", "suite", "run", "--all", "--experiment", args.experiment,
                                    "--results", str(results), "--algos", key.algo, "--envs", key.env,
                                    "--seeds", str(key.seed), "--workers", "1", *limit],
                                   check=False, cwd=args.code).returncode
        after = plan(chosen, args.results, [key.algo], [key.env], [key.seed])[0].state
        print(f"{time.strftime('%H:%M:%S')} {key}: {after}", flush=True)
        if after == RunState.DONE:
            was_carried = packed.exists()
            packed.unlink(missing_ok=True)                      # staged as removed by the commit below
            if not args.no_commit:
                commit([run_dir, *([packed] if was_carried else [])],
                       f"{chosen.name} study: {key.env}/{key.algo}/seed-{key.seed} done"
                       + (f"; its carried file {packed} removed" if was_carried else ""))
        if after in (RunState.PARTIAL, RunState.NEW) and not held_elsewhere(run_dir):
            if exit_code != EXIT_TIME_LIMIT or after != RunState.PARTIAL:
                return 130                                      # stopped: resume with the same command
            # packed by this tree's suite as it is now, not as this process imported it hours ago
            subprocess.run([sys.executable, "-m", "suite", "pack", str(run_dir), "--out", str(packed)], check=True)
            steps = packed_steps(packed)
            print(f"{time.strftime('%H:%M:%S')} {key}: packed at {steps:,} steps into {packed} "
                  f"({mebibytes(packed)})", flush=True)
            if not args.no_commit:
                commit([packed], f"{chosen.name} study: {key.env}/{key.algo}/seed-{key.seed} carried at "
                                 f"{steps:,} of {run.spec.plan.budget:,} steps ({mebibytes(packed)}, "
                                 f"replacing the one carried before, if any)")
            return EXIT_TIME_LIMIT
    return 0


if __name__ == "__main__":
    sys.exit(main())
