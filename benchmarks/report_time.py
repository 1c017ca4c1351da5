"""Time `suite report` over a synthetic store of many runs (the target: 100+ runs in under 10 s).

    python benchmarks/report_time.py --seeds 5 --points 200
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from suite.envs.registry import environments
from suite.matrix import experiment
from suite.methods.registry import of_kind
from suite.report.build import build_report
from suite.run import store


def synthesize(results: Path, seeds: int, points: int) -> int:
    rng = np.random.default_rng(0)
    count = 0
    for env_id, spec in environments().items():
        for algo in of_kind(spec.kind):
            for seed in range(seeds):
                run_dir = results / "quick" / env_id / algo / f"seed-{seed}"
                run_dir.mkdir(parents=True)              # the store's writers never make a run's folder
                unit = "episodes" if spec.kind == "discrete" else "steps"
                store.write_json(run_dir / "config.json", {"run": {"budget": points * 10, "unit": unit},
                                                           "provenance": {"commit": "synthetic"}})
                store.write_json(run_dir / "status.json", {"state": "done", "env_steps": points * 10,
                                                           "episodes": points * 10, "wall_time_s": 1.0,
                                                           "episodes_to_max_return": int(rng.integers(50, 300))})
                returns = np.cumsum(rng.normal(1, 5, points + 1))
                store.write_table(run_dir / "eval.csv", [{"step": i * 5000, "episode": i * 10, "return_mean": r}
                                                         for i, r in enumerate(returns)])
                store.write_table(run_dir / "episodes.csv", [{"episode": i, "step": i * 50, "return": r}
                                                             for i, r in enumerate(np.repeat(returns, 10))])
                count += 1
    return count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--points", type=int, default=200)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = synthesize(Path(tmp) / "results", args.seeds, args.points)
        started = time.perf_counter()
        written = build_report(Path(tmp) / "results", experiment.load("paper").with_profile("quick"),
                               Path(tmp) / "report")
        elapsed = time.perf_counter() - started
    print(f"{runs} runs, {args.points + 1} evaluation points and {args.points * 10} episodes each: "
          f"{len(written)} files in {elapsed:.2f} s")


if __name__ == "__main__":
    main()
