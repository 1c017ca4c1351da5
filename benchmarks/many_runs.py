"""`suite status` and `suite report` over a synthetic store of many runs: wall time and peak memory of each
(the targets: 3,000 runs, status under 10 s, the report under 2 minutes and 1.5 GB).

    python benchmarks/many_runs.py --runs 3000 --points 20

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

from report_time import synthesize

from suite.envs.registry import environments
from suite.methods.registry import of_kind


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
    parser.add_argument("--points", type=int, default=20, help="evaluation points per run")
    args = parser.parse_args()
    pairs = sum(len(of_kind(spec.kind)) for spec in environments().values())
    seeds = math.ceil(args.runs / pairs)
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "results"
        runs = synthesize(results, seeds, args.points)
        suite = [sys.executable, "-m", "suite"]
        status = measured([*suite, "status", "--results", str(results)])
        report = measured([*suite, "report", "--results", str(results), "--out", str(Path(tmp) / "report")])
    print(f"{runs} runs ({seeds} seeds of {pairs} method-task pairs, {args.points + 1} evaluations and "
          f"{args.points * 10} episodes each)")
    for name, (seconds, peak) in (("suite status", status), ("suite report", report)):
        print(f"  {name}: {seconds:.1f} s, peak {peak:.0f} MiB")


if __name__ == "__main__":
    main()
