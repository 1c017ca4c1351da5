"""Where one TD3 update's time goes: torch.profiler over `--updates` updates of our td3 at the TD3-paper
settings (Hopper-v5 shapes, [400, 300], batch 100, 1 thread), after a warm-up, top ops by self CPU time.

    python benchmarks/profile_update.py --updates 300
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import torch
from torch.profiler import ProfilerActivity, profile

from suite.core.agent import EnvInfo, Transition
from suite.methods.registry import algorithm


def build(algo: str, env_id: str, workdir: Path):
    torch.set_num_threads(1)
    torch.manual_seed(0)
    env = gym.make(env_id)
    info = EnvInfo(observation_space=env.observation_space, action_space=env.action_space, random_steps=0, seed=0,
                   device="cpu", workdir=workdir)
    agent_class = algorithm(algo).agent_class()
    agent = agent_class(agent_class.Config(buffer_size=20_000), info)
    obs, _ = env.reset(seed=0)
    for _ in range(5000):
        action = env.action_space.sample()
        next_obs, reward, terminated, truncated, _ = env.step(action)
        agent.store(Transition(obs, action, float(reward), next_obs, terminated, truncated))
        obs = next_obs if not (terminated or truncated) else env.reset()[0]
    return agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="td3")
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--rows", type=int, default=18)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as workdir:
        agent = build(args.algo, args.env, Path(workdir))
        agent.train(100)
        started = time.perf_counter()
        agent.train(args.updates)
        per_update = (time.perf_counter() - started) / args.updates
        print(f"{args.algo}: {per_update * 1e3:.2f} ms per update (batch sampling included), unprofiled")
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            agent.train(args.updates)
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.rows))


if __name__ == "__main__":
    main()
