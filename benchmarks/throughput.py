"""Training throughput of our TD3-family loop against Stable-Baselines3, and amtd against td3, with the
fp32 arithmetic floor, alternating A/B/A/B in one invocation.

    pip install -e '.[bench]'     # stable-baselines3
    python benchmarks/throughput.py --env Hopper-v5 --steps 3000 --repeats 2 --threads 1

Every measurement trains for real: `--learning-starts` random steps (not timed), then `--steps` steps
with one update of batch 100 per step (the TD3 paper's settings, [400, 300] networks, Adam 1e-3), timed
from the first episode end after learning starts to the last step. Our runs go through the harness
(`suite run` exactly, without evaluations); SB3 through `model.learn`.

The floor: the fp32 multiply-adds of one update (counted from the layer sizes, below) at the measured
rate of a [100, 400] x [400, 300] matmul, plus the measured cost of one environment step.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from suite.run.provenance import git_commit
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest

BATCH = 100
HIDDEN = (400, 300)


# -- arithmetic counts ------------------------------------------------------------------------------

def mlp_flops(sizes: list[int]) -> int:
    """Forward FLOPs of one sample through an MLP (2 per multiply-add)."""
    return sum(2 * a * b for a, b in zip(sizes[:-1], sizes[1:]))


def update_flops(algo: str, obs: int, act: int, lookahead: int = 3, policy_delay: int = 2) -> dict[str, float]:
    """FLOPs per sample of one update; a backward pass costs twice its forward pass, or once where only
    the gradient with respect to the input is needed (the critic inside the actor's loss, `frozen`)."""
    actor = mlp_flops([obs, *HIDDEN, act])
    critic = mlp_flops([obs + act, *HIDDEN, 1])
    classifier = mlp_flops([obs + act, *HIDDEN, 2])
    counts = {}
    if algo == "ddpg":
        counts["target actor + critic"] = actor + critic
        counts["critic forward + backward"] = 3 * critic
        counts["actor update"] = 3 * actor + 2 * critic
        return counts
    counts["target actor + twin target critics"] = actor + 2 * critic
    counts["twin critics forward + backward"] = 2 * 3 * critic
    counts["actor update (every 2nd)"] = (3 * actor + 2 * critic) / policy_delay
    if algo == "amtd":
        counts["targets at l-1 more states"] = (lookahead - 1) * (actor + 2 * critic)
        counts["classifier at l states (switches)"] = lookahead * classifier
        counts["advantage label: Q1(s, mu(s))"] = actor + critic
        counts["classifier forward + backward"] = 3 * classifier
    return counts


def selection_flops(obs: int, act: int) -> float:
    """FLOPs per environment step of amtd's episode-end scoring: Q1(s, a), μ(s') and Q1(s', μ(s')), and the
    per-sample gradient of log π (an actor forward and backward)."""
    actor = mlp_flops([obs, *HIDDEN, act])
    critic = mlp_flops([obs + act, *HIDDEN, 1])
    return 2 * critic + actor + 3 * actor


def matmul_gflops(m: int, k: int, n: int, dtype: torch.dtype = torch.float32, seconds: float = 2.0) -> float:
    """Sustained rate of an [m, k] x [k, n] matmul on the current torch threads."""
    a, b = torch.randn(m, k, dtype=dtype), torch.randn(k, n, dtype=dtype)
    for _ in range(200):
        a @ b
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(200):
            a @ b
        count += 200
    return count * 2 * m * k * n / (time.perf_counter() - start) / 1e9


def env_step_seconds(env_id: str, steps: int = 3000) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / steps


# -- measurements ---------------------------------------------------------------------------------

def ours(algo: str, env: str, steps: int, learning_starts: int, seed: int, threads: int, overrides: dict) -> float:
    """Env steps per second of `suite run` after learning starts."""
    spec = build_spec(algo, env, seed, "quick", RunRequest(steps=learning_starts + steps, threads=threads,
                      overrides={"batch_size": BATCH, "actor_hidden": list(HIDDEN), "critic_hidden": list(HIDDEN),
                                 **overrides}))
    budget = learning_starts + steps
    spec = dataclasses.replace(spec, plan=dataclasses.replace(spec.plan, random_steps=learning_starts,
                                                              eval_every=budget + 1, eval_episodes=1))
    marks: list[tuple[float, int]] = []

    def on_progress(done: int, total: int) -> None:
        if done >= learning_starts:
            marks.append((time.perf_counter(), done))

    with tempfile.TemporaryDirectory() as results:
        state = execute(spec, Path(results), on_progress=on_progress)
    if state != "done" or len(marks) < 2:
        raise RuntimeError(f"{algo} ended {state} with {len(marks)} timing marks; raise --steps")
    (t0, s0), (t1, s1) = marks[0], marks[-1]
    return (s1 - s0) / (t1 - t0)


def stable_baselines(algo: str, env_id: str, steps: int, learning_starts: int, seed: int, threads: int) -> float:
    from stable_baselines3 import DDPG, TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(threads)
    env = gym.make(env_id)
    act = env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(act), 0.1 * np.ones(act))
    common = dict(learning_rate=1e-3, buffer_size=1_000_000, learning_starts=learning_starts, batch_size=BATCH,
                  tau=0.005, gamma=0.99, train_freq=1, gradient_steps=1, action_noise=noise,
                  policy_kwargs={"net_arch": list(HIDDEN)}, device="cpu", seed=seed, verbose=0)
    model = TD3("MlpPolicy", env, **common) if algo == "td3" else DDPG("MlpPolicy", env, **common)

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.marks: list[tuple[float, int]] = []

        def _on_step(self) -> bool:
            if self.num_timesteps == learning_starts + 1 or self.num_timesteps == learning_starts + steps:
                self.marks.append((time.perf_counter(), self.num_timesteps))
            return True

    clock = Clock()
    model.learn(total_timesteps=learning_starts + steps, callback=clock)
    (t0, s0), (t1, s1) = clock.marks[0], clock.marks[-1]
    return (s1 - s0) / (t1 - t0)


PER_STEP = {"schedule": "per-step"}
VARIANTS = {
    "ours td3": lambda a: ours("td3", a.env, a.steps, a.learning_starts, a.seed, a.threads, PER_STEP),
    "sb3 td3": lambda a: stable_baselines("td3", a.env, a.steps, a.learning_starts, a.seed, a.threads),
    "ours ddpg": lambda a: ours("ddpg", a.env, a.steps, a.learning_starts, a.seed, a.threads, PER_STEP),
    "sb3 ddpg": lambda a: stable_baselines("ddpg", a.env, a.steps, a.learning_starts, a.seed, a.threads),
    "ours td3 per-episode": lambda a: ours("td3", a.env, a.steps, a.learning_starts, a.seed, a.threads, {}),
    "ours amtd": lambda a: ours("amtd", a.env, a.steps, a.learning_starts, a.seed, a.threads, {}),
    "ours amtd updates=selected": lambda a: ours("amtd", a.env, a.steps, a.learning_starts, a.seed, a.threads,
                                                 {"updates": "selected"}),
}
COMPARISONS = [("ours td3", "sb3 td3"), ("ours ddpg", "sb3 ddpg"), ("ours amtd", "ours td3 per-episode"),
               ("ours amtd updates=selected", "ours td3 per-episode")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--steps", type=int, default=3000, help="timed steps after learning starts")
    parser.add_argument("--learning-starts", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = parser.parse_args()
    env = gym.make(args.env)
    obs, act = env.observation_space.shape[0], env.action_space.shape[0]
    print(f"commit {git_commit()}, torch {torch.__version__}, {args.env}, {args.threads} thread(s), batch {BATCH}, "
          f"networks {list(HIDDEN)}, {args.learning_starts} random steps then {args.steps} timed steps, "
          f"{args.repeats} repeats alternating")
    torch.set_num_threads(args.threads)
    rate = matmul_gflops(BATCH, HIDDEN[0], HIDDEN[1])
    step_s = env_step_seconds(args.env)
    print(f"fp32 [{BATCH},{HIDDEN[0]}]x[{HIDDEN[0]},{HIDDEN[1]}] matmul: {rate:.1f} GFLOP/s; "
          f"one {args.env} step: {step_s * 1e6:.0f} µs")
    floors = {}
    for algo in ("td3", "ddpg", "amtd"):
        counts = update_flops(algo, obs, act)
        per_update = sum(counts.values()) * BATCH
        per_step = per_update + (selection_flops(obs, act) if algo == "amtd" else 0)
        floors[algo] = 1 / (per_step / (rate * 1e9) + step_s)
        print(f"{algo}: {per_update / 1e6:.2f} MFLOP per update (" + ", ".join(
            f"{name} {value * BATCH / 1e6:.2f}" for name, value in counts.items()) + ")"
              + (f" + {selection_flops(obs, act) / 1e6:.2f} MFLOP per env step of selection scoring"
                 if algo == "amtd" else "") + f"; floor {floors[algo]:.0f} steps/s")
    work_ratio = (sum(update_flops("amtd", obs, act).values()) * BATCH + selection_flops(obs, act)) / (
        sum(update_flops("td3", obs, act).values()) * BATCH)
    print(f"amtd/td3 arithmetic per env step: {work_ratio:.2f}x")
    results: dict[str, list[float]] = {name: [] for name in args.variants}
    for repeat in range(args.repeats):
        for name in args.variants:
            value = VARIANTS[name](args)
            results[name].append(value)
            print(f"  repeat {repeat}  {name:28s} {value:7.1f} steps/s", flush=True)
    print("\nmedian steps/s (floor fraction):")
    medians = {name: statistics.median(values) for name, values in results.items()}
    for name, value in medians.items():
        algo = name.split()[1]
        fraction = ("fewer updates than steps: no per-step floor" if "selected" in name
                    else f"{value / floors[algo]:.0%} of the {algo} fp32 floor")
        print(f"  {name:28s} {value:7.1f}  ({fraction})")
    for a, b in COMPARISONS:
        if a in medians and b in medians:
            ratio = medians[a] / medians[b]
            line = f"  {a} / {b}: {ratio:.2f}x"
            if a == "ours amtd":
                allowed = 1.1 * work_ratio
                line += (f"; time per env step {1 / ratio:.2f}x td3's, allowed 1.1 x {work_ratio:.2f} = {allowed:.2f}x: "
                         + ("within" if 1 / ratio <= allowed else "OVER"))
            print(line)


if __name__ == "__main__":
    main()
