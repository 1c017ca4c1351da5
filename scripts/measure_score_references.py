"""Measure the fixed 0 point of the report's normalised scores and write suite/data/score_references.csv.

The aggregate maps each task's final scores to 0 = a uniform-random policy's mean return (or the task's
`zero_return` in envs.toml, with its reason there: CliffWalking) and 1 = a fixed reference: the published TD3 Max Average Return at the paper's budget (continuous tasks, the paper's Table
1, labelled published), else gymnasium's registered `reward_threshold` (the task's "solved" level), else
the task's best possible return (envs.toml `max_return`). Neither point depends on which methods an
experiment holds, so adding a method leaves every other method's normalised scores unchanged.

The random policy runs on each registered environment as the suite builds it (its wrappers, time limits
and observations), `--episodes` episodes with seeds 0..n-1 (`reset(seed=i)`, the action space seeded
the same). The file records the episodes, the seeds and the commit beside each number.

    python scripts/measure_score_references.py --episodes 20
"""

from __future__ import annotations

import argparse
import datetime
from importlib import resources
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd

from suite.envs.registry import env_spec, environments, make_env
from suite.report.tables import published
from suite.run.provenance import git_commit

OUT = Path(resources.files("suite.data").joinpath("score_references.csv"))


def random_return(env_id: str, episodes: int) -> float:
    returns = []
    for seed in range(episodes):
        env = make_env(env_spec(env_id))
        env.reset(seed=seed)
        env.action_space.seed(seed)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
        env.close()
        returns.append(total)
    return float(np.mean(returns))


def reference(env_id: str) -> tuple[float, str]:
    """The 1 point of a task and where it comes from."""
    spec = env_spec(env_id)
    table = published()
    td3 = table[(table.method == "TD3") & (table.env == spec.display)]
    if not td3.empty:
        row = td3.iloc[0]
        return float(row.max_average_return), f"published: TD3, the paper's Table 1 at {row.budget_steps:,} steps"
    threshold = gym.spec(spec.env_id).reward_threshold
    if threshold is not None:
        return float(threshold), "gymnasium's reward_threshold (solved)"
    if spec.max_return is not None:
        return float(spec.max_return), "the task's best possible return (envs.toml max_return)"
    raise SystemExit(f"{env_id}: no published TD3 score, reward_threshold or max_return to serve as the 1 point")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    commit, today = git_commit(), datetime.date.today().isoformat()
    rows = []
    for env_id in environments():
        high, source = reference(env_id)
        measured = random_return(env_id, args.episodes)
        fixed = env_spec(env_id).zero_return
        low, low_source = ((measured, "measured: a uniform-random policy's mean return") if fixed is None
                           else (fixed, "envs.toml zero_return"))
        rows.append({"env": env_id, "zero_return": round(low, 3), "zero_source": low_source,
                     "reference_return": high, "reference_source": source, "random_return": round(measured, 3),
                     "random_episodes": args.episodes, "random_seeds": f"0-{args.episodes - 1}",
                     "measured_commit": commit, "measured_on": today})
        print(f"{env_id:22s} 0 = {low:10.2f} ({low_source}), 1 = {high:10.2f} ({source}); random policy "
              f"{measured:.2f}", flush=True)
    pd.DataFrame(rows).to_csv(OUT, index=False)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
