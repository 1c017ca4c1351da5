"""Wall time per environment step of amtd against td3, same settings, alternating A/B/A/B in one process.

    python benchmarks/step_time.py --env Hopper-v5 --steps 6000 --repeats 2

Each measurement is a real harness run (random start, per-episode training, evaluation) into a
temporary results directory; the time per step includes everything a run pays for.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

from suite.run import store
from suite.run.provenance import git_commit
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest

VARIANTS = {
    "td3": ("td3", {}),
    "amtd": ("amtd", {}),
    "amtd updates=selected": ("amtd", {"updates": "selected"}),
}


def measure(name: str, env: str, steps: int, seed: int, results: Path) -> float:
    algo, overrides = VARIANTS[name]
    spec = build_spec(algo, env, seed, "quick", RunRequest(steps=steps, overrides=overrides))
    # One short evaluation at the end only, so that the comparison is about training.
    spec = dataclasses.replace(spec, plan=dataclasses.replace(spec.plan, eval_every=steps, eval_episodes=1))
    run_dir = results / name.replace(" ", "_")
    state = execute(spec, run_dir)
    status = store.read_status(spec.key.directory(run_dir))
    if state != "done":
        raise RuntimeError(f"{name} ended {state}: {status.get('reason')}")
    return status["wall_time_s"] / status["env_steps"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    print(f"commit {git_commit()}, {args.env}, {args.steps} steps per run, repeats {args.repeats}, 1 torch thread")
    timings: dict[str, list[float]] = {name: [] for name in args.variants}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for name in args.variants:
                seconds = measure(name, args.env, args.steps, repeat, Path(tmp) / f"r{repeat}")
                timings[name].append(seconds)
                print(f"  repeat {repeat} {name:24s} {seconds * 1e3:7.2f} ms/step")
    base = min(timings["td3"]) if "td3" in timings else None
    for name, values in timings.items():
        best = min(values)
        ratio = f"  ({best / base:.2f}x td3)" if base else ""
        print(f"{name:24s} best {best * 1e3:7.2f} ms/step, {1 / best:6.1f} steps/s{ratio}")


if __name__ == "__main__":
    main()
