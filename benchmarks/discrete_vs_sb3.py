"""The suite's discrete agents against Stable-Baselines3's at equal episodes: final greedy returns side by side.

SB3's A2C and DQN and the suite's `ac`, `active-ac` and `dqn` (each under the settings listed in AGENTS
below) train for the same number of episodes on the same environments (the suite's own, so CliffWalking
has its 200-step limit and one-hot observations), seeds 0..n-1; each ends with a greedy evaluation (the
suite: its last evaluation, 10 episodes without exploration; SB3: `evaluate_policy(deterministic=True)`,
10 episodes). Needs the `bench` extra (`pip install -e '.[bench]'`).

    python benchmarks/discrete_vs_sb3.py --envs CliffWalking-v1,CartPole-v1 --episodes 300 --seeds 3 \
        --only "(the default); SB3 A2C"
"""

from __future__ import annotations

import argparse
import hashlib
import tempfile
import time
from pathlib import Path

import numpy as np

from suite.core import config as cfg
from suite.methods.variant import Method
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.store import read_table

from sb3_evaluation import EVAL_EPISODES, greedy_return, monitored   # benchmarks/sb3_evaluation.py, beside this script


ADAM = ["optimizer=adam", "actor_max_grad_norm=0", "critic_max_grad_norm=0"]
"""Adam without clipping: the settings of every round-3 reading before the optimiser and clipping existed."""
CLIPPED = ["actor_max_grad_norm=0.5", "critic_max_grad_norm=0.5"]
STEP, RMSPROP = ["schedule=step"], ["optimizer=rmsprop"]
LR_7E4 = ["actor_lr=7e-4", "critic_lr=7e-4"]

# name: ("suite", algo, --set overrides) or ("sb3", class, constructor keyword arguments). Each suite row
# states every setting that differs between the readings, so that it measures the same agent whatever the
# defaults are (the default `ac` is the row marked so; docs/method.md holds the numbers).
AGENTS = {
    "ac, episode schedule, adam (the round-2 agent)": ("suite", "ac", ["schedule=episode", *ADAM]),
    "ac, step, adam, paper lr 1e-3 / 1e-2, tau 0.001": ("suite", "ac", [*STEP, *ADAM, "tau=0.001"]),
    "ac, step, adam, paper lr, tau 0.1": ("suite", "ac", [*STEP, *ADAM]),
    "ac, step, adam, lr 7e-4, tau 0.1": ("suite", "ac", [*STEP, *ADAM, *LR_7E4]),
    "ac, step, adam, lr 7e-4, tau 1": ("suite", "ac", [*STEP, *ADAM, *LR_7E4, "tau=1"]),
    "ac, step, adam, lr 7e-4, tau 0.1, entropy 0.01": ("suite", "ac", [*STEP, *ADAM, *LR_7E4, "entropy_coef=0.01"]),
    "ac, step, adam, lr 1e-3 / 1e-3, tau 0.1": ("suite", "ac", [*STEP, *ADAM, "actor_lr=1e-3", "critic_lr=1e-3"]),
    "ac, step, adam, lr 7e-4 / 7e-3, tau 0.1": ("suite", "ac", [*STEP, *ADAM, "actor_lr=7e-4", "critic_lr=7e-3"]),
    "ac, step, adam, paper lr, both clipped 0.5": ("suite", "ac", [*STEP, "optimizer=adam", *CLIPPED]),
    "ac, step, adam, paper lr, actor clipped 0.5": (
        "suite", "ac", [*STEP, "optimizer=adam", "actor_max_grad_norm=0.5", "critic_max_grad_norm=0"]),
    "ac, step, rmsprop, lr 7e-4, both clipped 0.5, tau 1": ("suite", "ac", [*STEP, *RMSPROP, *LR_7E4, *CLIPPED, "tau=1"]),
    "ac, step, rmsprop, lr 7e-4, both clipped 0.5": ("suite", "ac", [*STEP, *RMSPROP, *LR_7E4, *CLIPPED]),
    "ac, step, rmsprop, lr 7e-4 / 7e-3, both clipped 0.5": (
        "suite", "ac", [*STEP, *RMSPROP, "actor_lr=7e-4", "critic_lr=7e-3", *CLIPPED]),
    "ac, step, rmsprop, paper lr, both clipped 0.5 (the default)": ("suite", "ac", [*STEP, *RMSPROP, *CLIPPED]),
    "ac, step, rmsprop, paper lr, actor clipped 0.5": (
        "suite", "ac", [*STEP, *RMSPROP, "actor_max_grad_norm=0.5", "critic_max_grad_norm=0"]),
    "active-ac K=4, step, adam, lr 7e-4, updates=selected": (
        "suite", "active-ac", [*STEP, *ADAM, *LR_7E4, "updates=selected"]),
    "active-ac K=4, step, adam, lr 7e-4, updates=steps": ("suite", "active-ac", [*STEP, *ADAM, *LR_7E4, "updates=steps"]),
    "active-ac K=4, step, rmsprop, paper lr, both clipped 0.5, updates=steps (the default)": (
        "suite", "active-ac", [*STEP, *RMSPROP, *CLIPPED, "updates=steps"]),
    "dqn (suite defaults)": ("suite", "dqn", []),
    "SB3 A2C, 20 hidden units": ("sb3", "A2C", {"policy_kwargs": {"net_arch": [20]}}),
    "SB3 DQN, the suite's dqn settings": ("sb3", "DQN", {
        "policy_kwargs": {"net_arch": [256, 256]}, "learning_rate": 2.3e-3, "batch_size": 64, "buffer_size": 100_000,
        "learning_starts": 1000, "train_freq": 256, "gradient_steps": 128, "target_update_interval": 10,
        "exploration_initial_eps": 1.0, "exploration_final_eps": 0.04}),
}
SB3_TIMESTEPS = 10_000_000
"""SB3 learns for a number of steps: this many, cut at the episode budget by StopTrainingOnMaxEpisodes."""
DQN_DECAY_STEPS = 8000
"""The suite's dqn decays ε over 8,000 steps; SB3's fraction of SB3_TIMESTEPS is set to match."""


def suite_return(algo: str, sets: list[str], env: str, episodes: int, seed: int, results: Path) -> float:
    name = f"{algo}-" + hashlib.sha256(" ".join(sets).encode()).hexdigest()[:8]
    method = Method(name, algo, name, cfg.parse_assignments(sets))
    spec = build_spec(method, env, seed, "quick", RunRequest(episodes=episodes))
    execute(spec, results)
    return float(read_table(spec.key.directory(results), "eval.csv")["return_mean"].iloc[-1])


def sb3_return(kind: str, kwargs: dict, env_id: str, episodes: int, seed: int) -> float:
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    extra = {"exploration_fraction": DQN_DECAY_STEPS / SB3_TIMESTEPS} if kind == "DQN" else {}
    model = getattr(sb3, kind)("MlpPolicy", monitored(env_id), seed=seed, device="cpu", verbose=0, **kwargs, **extra)
    model.learn(SB3_TIMESTEPS, callback=StopTrainingOnMaxEpisodes(max_episodes=episodes, verbose=0))
    return greedy_return(model, env_id, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default="CliffWalking-v1,CartPole-v1")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--only", default=None, help="substrings of AGENTS' names to run, separated by ;")
    args = parser.parse_args()
    import torch
    torch.set_num_threads(1)
    chosen = {n: a for n, a in AGENTS.items()
              if args.only is None or any(part.strip() in n for part in args.only.split(";"))}
    with tempfile.TemporaryDirectory(prefix="discrete-vs-sb3-") as scratch:
        for env in args.envs.split(","):
            print(f"\n{env}, {args.episodes} episodes, seeds 0-{args.seeds - 1}: final greedy return per seed "
                  f"({EVAL_EPISODES} episodes each)", flush=True)
            for name, (source, kind, settings) in chosen.items():
                started, returns = time.monotonic(), []
                for seed in range(args.seeds):
                    returns.append(suite_return(kind, settings, env, args.episodes, seed, Path(scratch))
                                   if source == "suite" else sb3_return(kind, settings, env, args.episodes, seed))
                print(f"  {name:52s} {' '.join(f'{r:8.1f}' for r in returns)}   mean {np.mean(returns):8.1f}"
                      f"   ({time.monotonic() - started:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
