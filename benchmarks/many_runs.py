"""`suite status` and `suite report` over a synthetic store of many runs: wall time and peak memory of each
(the targets: 3,000 runs, status under 10 s, the report under 2 minutes and 1.5 GB).

    python benchmarks/many_runs.py --runs 3000

Each command runs in a process of its own, as a user runs it; its peak resident memory is the child's
`ru_maxrss`. Take it on a quiet machine (no study running beside it).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from suite.envs.registry import plan_env, profile
from suite.matrix import experiment
from suite.matrix.experiment import EXPERIMENTS_DIR
from suite.run import store


def paper_pairs() -> list[tuple[str, str]]:
    """(task, method) of every cell of the paper's experiment (its blocks name the paper's methods)."""
    paper = experiment.load("paper")
    return list(dict.fromkeys((env, method) for block in paper.matrix for env in block.envs for method in block.methods))


def synthesize(results: Path, seeds: int, episodes: int) -> int:
    """`seeds` finished runs of every method-task pair of the paper's experiment at the quick profile's budgets
    (so that it counts every one), each with its evaluation curve at the profile's evaluation points and
    `episodes` training episodes."""
    rng = np.random.default_rng(0)
    count = 0
    quick = profile("quick")
    for env_id, algo in paper_pairs():
        plan = plan_env(env_id, quick)
        points = plan.budget // plan.eval_every
        for seed in range(seeds):
            run_dir = results / "quick" / env_id / algo / f"seed-{seed}"
            run_dir.mkdir(parents=True)
            store.write_json(run_dir / "config.json", {
                "run": {"profile": "quick", "env": env_id, "algo": algo, "seed": seed, "budget": plan.budget,
                        "unit": plan.unit}, "method": {"name": algo}, "provenance": {"commit": "synthetic"}})
            store.write_json(run_dir / "status.json", {
                "state": "done", "env_steps": plan.budget * 50, "episodes": episodes, "evaluations": points + 1,
                "wall_time_s": 1.0, "steps_per_second": 100.0})
            returns = np.cumsum(rng.normal(1, 5, points + 1))
            store.write_table(run_dir / "eval.csv", [
                {"step": i * plan.eval_every, "episode": i * plan.eval_every, "return_mean": r}
                for i, r in enumerate(returns)])
            store.write_table(run_dir / "episodes.csv", [
                {"episode": i, "step": (i + 1) * 50, "return": r}
                for i, r in enumerate(np.interp(np.linspace(0, points, episodes), range(points + 1), returns))])
            count += 1
    return count


def measured(command: list[str]) -> tuple[float, float]:
    """(seconds, peak MiB) of one command in a child process of its own."""
    started = time.perf_counter()
    child = subprocess.run([sys.executable, "-c", "import resource, subprocess, sys; "
                            "code = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL).returncode; "
                            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(code)",
                            *command], capture_output=True, text=True, check=True)
    return time.perf_counter() - started, int(child.stdout.strip()) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3000, help="about this many runs (whole seeds of every pair)")
    parser.add_argument("--episodes", type=int, default=200, help="training episodes per run")
    args = parser.parse_args()
    pairs = len(paper_pairs())
    seeds = math.ceil(args.runs / pairs)
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "results"
        runs = synthesize(results, seeds, args.episodes)
        planned = Path(tmp) / "paper-all-seeds.toml"         # the paper's experiment, planning every seed stored
        planned.write_text(f"seeds = {list(range(seeds))}\n" + (EXPERIMENTS_DIR / "paper.toml").read_text())
        suite = [sys.executable, "-m", "suite"]
        status = measured([*suite, "status", "--results", str(results)])
        report = measured([*suite, "report", "--experiment", str(planned), "--results", str(results),
                           "--out", str(Path(tmp) / "report")])
        counted = next(line for line in (Path(tmp) / "report" / "README.md").read_text().splitlines()
                       if line.startswith("Finished:"))
    print(f"{runs} runs ({seeds} seeds of {pairs} method-task pairs at the quick profile's budgets, the "
          f"profile's evaluations and {args.episodes} episodes each), all planned by the paper's experiment")
    print(f"  the report: {counted}")
    for name, (seconds, peak) in (("suite status", status), ("suite report", report)):
        print(f"  {name}: {seconds:.1f} s, peak {peak:.0f} MiB")


if __name__ == "__main__":
    main()
