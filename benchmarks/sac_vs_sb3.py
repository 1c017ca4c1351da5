"""The suite's SAC against Stable-Baselines3's at equal steps and settings: final deterministic returns side by side.

Both learn Pendulum-v1 (or `--env`) for `--steps` environment steps from seeds 0..n-1 with SB3's SAC
defaults, which the suite's `sac` defaults are ([256, 256] networks, Adam 3·10⁻⁴, batch 256, buffer 10⁶,
τ = 0.005, γ = 0.99, one update per step, α learnt from 1 toward −dim A), and the same random warm-up
(the suite run's recorded `random_steps`, SB3's `learning_starts`). Each ends with a deterministic
evaluation of 10 episodes (the suite: its last evaluation; SB3: `evaluate_policy(deterministic=True)`).
Prints a markdown table (docs/algorithms.md holds the current one) with the commit, steps and seeds, and
the two-sided exact Mann-Whitney p of the suite's final returns against SB3's. Needs the `bench` extra.

    python benchmarks/sac_vs_sb3.py --steps 20000 --seeds 3
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from suite.report.compare import rank_test_p
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.store import read_json, read_table

from sb3_evaluation import EVAL_EPISODES, greedy_return, monitored   # benchmarks/sb3_evaluation.py, beside this script


def suite_return(env: str, steps: int, seed: int, results: Path) -> tuple[float, int]:
    """The final evaluation return of the suite's sac, and the random warm-up its run recorded."""
    spec = build_spec("sac", env, seed, "quick", RunRequest(steps=steps))
    execute(spec, results)
    run_dir = spec.key.directory(results)
    if spec.plan.eval_episodes != EVAL_EPISODES:
        raise SystemExit(f"the quick profile evaluates {env} over {spec.plan.eval_episodes} episodes, not {EVAL_EPISODES}")
    return (float(read_table(run_dir, "eval.csv")["return_mean"].iloc[-1]),
            int(read_json(run_dir / "config.json")["run"]["random_steps"]))


def sb3_return(env_id: str, steps: int, seed: int, warm_up: int) -> float:
    import stable_baselines3 as sb3
    model = sb3.SAC("MlpPolicy", monitored(env_id), learning_starts=warm_up, seed=seed, device="cpu", verbose=0)
    model.learn(steps)
    return greedy_return(model, env_id, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Pendulum-v1")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    import stable_baselines3
    import torch
    torch.set_num_threads(1)
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True).stdout.strip()
    rows = []
    with tempfile.TemporaryDirectory(prefix="sac-vs-sb3-") as scratch:
        for seed in range(args.seeds):
            started = time.monotonic()
            ours, warm_up = suite_return(args.env, args.steps, seed, Path(scratch))
            middle = time.monotonic()
            theirs = sb3_return(args.env, args.steps, seed, warm_up)
            rows.append((seed, ours, theirs, middle - started, time.monotonic() - middle))
            print(f"seed {seed}: suite {ours:8.1f} ({rows[-1][3]:.0f} s), SB3 {theirs:8.1f} ({rows[-1][4]:.0f} s)",
                  flush=True)
    ours, theirs = np.array([r[1] for r in rows]), np.array([r[2] for r in rows])
    print(f"\n{args.env}, {args.steps:,} steps, seeds 0-{args.seeds - 1}, warm-up {warm_up:,} random steps, commit "
          f"{commit}, Stable-Baselines3 {stable_baselines3.__version__}, torch {torch.__version__}; final "
          f"deterministic return over {EVAL_EPISODES} episodes\n")
    print("| seed | suite `sac` | SB3 `SAC` |\n|---:|---:|---:|")
    for seed, a, b, _, _ in rows:
        print(f"| {seed} | {a:.1f} | {b:.1f} |")
    print(f"| mean ± sd | {ours.mean():.1f} ± {ours.std(ddof=1):.1f} | {theirs.mean():.1f} ± {theirs.std(ddof=1):.1f} |")
    print(f"\nexact two-sided Mann-Whitney p, suite against SB3: {rank_test_p(ours, theirs):.2f}")


if __name__ == "__main__":
    main()
