"""Does Reacher-v5 score the same trajectory as Reacher-v4 (and the -v1 of the TD3 paper, whose reward v4
keeps)? Both sum a distance part (−‖fingertip − target‖) and a control part (−‖a‖²) per step, but v4 measures
the distance before the step's simulation and v5 after it. This plays the same actions from the same seeded
start in both and splits every episode's return into its two parts.

    python scripts/reacher_reward_probe.py [--run RUN_DIR] [--episodes 100] [--out reports/probes/reacher-v4-v5.csv]

Without --run the actions are uniform random (seeded); with it, those of the run's trained policy (its
policy.pt), chosen on v5's observations and replayed in v4. Prints the mean parts and the mean of
v5 − v4, which is the first distance minus the last one of each episode where the dynamics agree.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd


def play(env_id: str, seed: int, actions: list[np.ndarray] | None, policy=None) -> tuple[dict, list[np.ndarray]]:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    parts = {"dist": 0.0, "ctrl": 0.0, "return": 0.0}
    played, first_dist = [], None
    for t in range(env.spec.max_episode_steps):
        if actions is not None:
            action = actions[t]
        elif policy is not None:
            action = np.asarray(policy(obs), dtype=np.float64)
        else:
            action = rng.uniform(env.action_space.low, env.action_space.high)
        obs, reward, terminated, truncated, info = env.step(action)
        first_dist = -info["reward_dist"] if first_dist is None else first_dist
        parts["dist"] += info["reward_dist"]
        parts["ctrl"] += info["reward_ctrl"]
        parts["return"] += reward
        played.append(action)
        if terminated or truncated:
            break
    env.close()
    return {**parts, "first_distance": first_dist, "last_distance": -info["reward_dist"]}, played


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=None, help="a finished Reacher run directory (its policy.pt)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--out", type=Path, default=Path("reports/probes/reacher-v4-v5.csv"))
    args = parser.parse_args()
    policy = None
    if args.run is not None:
        from suite.run.policy import load_policy
        policy = load_policy(args.run)
    rows = []
    for seed in range(args.episodes):
        v5, actions = play("Reacher-v5", seed, None, policy)
        v4, _ = play("Reacher-v4", seed, actions)
        rows.append({"seed": seed, **{f"v5_{k}": v for k, v in v5.items()}, **{f"v4_{k}": v for k, v in v4.items()}})
    table = pd.DataFrame(rows)
    table["v5_minus_v4"] = table.v5_return - table.v4_return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out, index=False)
    mean = table.mean(numeric_only=True)
    print(f"{args.episodes} episodes, actions of {'the policy of ' + str(args.run) if args.run else 'a uniform random policy'}")
    for version in ("v5", "v4"):
        print(f"  {version}: return {mean[f'{version}_return']:.3f} = distance {mean[f'{version}_dist']:.3f} "
              f"+ control {mean[f'{version}_ctrl']:.3f}")
    print(f"  v5 − v4: {mean.v5_minus_v4:+.3f} per episode (sd {table.v5_minus_v4.std():.3f}) = the distance at the "
          f"start ({mean.v4_first_distance:.3f}, v4's first) minus the last one ({mean.v5_last_distance:.3f}, v5's "
          f"last): a policy that ends on the target gains at most the start's distance from v5's timing")


if __name__ == "__main__":
    main()
