"""Wall-time overhead of `--rerun save` on a smoke run, alternating without/with in one invocation.

    python benchmarks/rerun_overhead.py --env InvertedPendulum-v5 --algo amtd --repeats 3

InvertedPendulum's short episodes are the worst case: logging happens at every episode end.
The time compared is the run's own wall time (status.json), which includes writing run.rrd.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from suite import store
from suite.provenance import git_commit
from suite.runner import build_spec, execute
from suite.viewer import ViewerOptions


def wall_time(algo: str, env: str, steps: int, viewer: ViewerOptions | None) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as results:
        spec = build_spec(algo, env, 0, "smoke", steps=steps, viewer=viewer)
        started = time.perf_counter()
        execute(spec, Path(results))
        elapsed = time.perf_counter() - started
        recording = spec.key.directory(Path(results)) / "run.rrd"
        size = recording.stat().st_size if recording.exists() else 0
        assert store.read_status(spec.key.directory(Path(results)))["state"] == "done"
    return elapsed, size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="InvertedPendulum-v5")
    parser.add_argument("--algo", default="amtd")
    parser.add_argument("--steps", type=int, default=1000, help="the smoke budget")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"commit {git_commit()}, {args.algo} on {args.env}, smoke profile, {args.steps} steps, "
          f"{args.repeats} repeats alternating")
    plain, logged, sizes = [], [], []
    for repeat in range(args.repeats):
        plain.append(wall_time(args.algo, args.env, args.steps, None)[0])
        seconds, size = wall_time(args.algo, args.env, args.steps, ViewerOptions("save"))
        logged.append(seconds)
        sizes.append(size)
        print(f"  repeat {repeat}: without {plain[-1]:.2f} s, with --rerun save {logged[-1]:.2f} s "
              f"(run.rrd {size / 1e6:.2f} MB)", flush=True)
    a, b = statistics.median(plain), statistics.median(logged)
    print(f"median without {a:.2f} s, with {b:.2f} s: overhead {(b - a) / a:+.1%}")


if __name__ == "__main__":
    main()
