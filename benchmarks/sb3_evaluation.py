"""How the benchmarks that set the suite beside Stable-Baselines3 train and score SB3's agents alike: on the
suite's own environment (its time limit, wrappers and kwargs), and scored as the suite scores its runs'
last evaluation (EVAL_EPISODES deterministic episodes, seeded apart from training)."""

from __future__ import annotations

from suite.envs.registry import env_spec, make_env

EVAL_EPISODES = 10


def monitored(env_id: str):
    """The suite's environment for `env_id`, wrapped in SB3's Monitor (episode returns for SB3)."""
    from stable_baselines3.common.monitor import Monitor
    return Monitor(make_env(env_spec(env_id)))


def greedy_return(model, env_id: str, seed: int) -> float:
    """The mean return of `model` acting deterministically over EVAL_EPISODES episodes from seed 10,000 + seed."""
    from stable_baselines3.common.evaluation import evaluate_policy
    evaluation = monitored(env_id)
    evaluation.reset(seed=10_000 + seed)
    mean, _ = evaluate_policy(model, evaluation, n_eval_episodes=EVAL_EPISODES, deterministic=True)
    return float(mean)
