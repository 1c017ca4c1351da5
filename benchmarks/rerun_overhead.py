"""Wall-time overhead of `--rerun save` on a smoke run, alternating without/with in one invocation.

    python benchmarks/rerun_overhead.py --env InvertedPendulum-v5 --algo amtd --repeats 3

InvertedPendulum's short episodes are the worst case: logging happens at every episode end.
Two measurements: the time spent inside the viewer's own calls during one run (importing rerun and
opening the recording included), as a fraction of that run's wall time, which other load on the machine
does not blur; and the runs' wall times without and with `--rerun save`, alternating.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from suite.run import store
from suite.run.provenance import git_commit
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.viewer import rerun_log as viewer
from suite.viewer.rerun_log import ViewerOptions


def time_inside_viewer(algo: str, env: str, steps: int) -> tuple[float, float, float]:
    """Seconds spent opening the recording, seconds spent in the viewer's logging calls, and the run's
    wall time."""
    spent = {"open": 0.0, "log": 0.0}

    def timed(method, kind):
        def wrapper(*args, **kwargs):
            started = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                spent[kind] += time.perf_counter() - started
        return wrapper

    for name in ("__init__", "episode", "evaluation", "trace", "replay", "close"):
        setattr(viewer.RunViewer, name, timed(getattr(viewer.RunViewer, name), "open" if name == "__init__" else "log"))
    wall, _ = wall_time(algo, env, steps, ViewerOptions("save"))
    return spent["open"], spent["log"], wall


def wall_time(algo: str, env: str, steps: int, viewer_options: ViewerOptions | None) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as results:
        spec = build_spec(algo, env, 0, "smoke", RunRequest(steps=steps, viewer=viewer_options))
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
    opening, logging, wall = time_inside_viewer(args.algo, args.env, args.steps)
    print(f"one {wall:.2f} s run: logging calls {logging:.3f} s ({logging / wall:.1%}); opening the recording "
          f"{opening:.2f} s ({opening / wall:.1%}, importing rerun included)")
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
    a, b = min(plain), min(logged)
    print(f"best without {a:.2f} s, with {b:.2f} s: overhead {(b - a) / a:+.1%}")


if __name__ == "__main__":
    main()
