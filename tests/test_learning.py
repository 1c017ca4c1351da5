"""Short learning checks: an agent that should improve on an easy task does, within seconds.

The full learning targets (InvertedPendulum at 30k steps, Hopper at 100k, CartPole within the quick
budget) are run by scripts/learning_checks.sh, not here.
"""

import pandas as pd
import pytest

from conftest import suite_cli


def curve(results, env, algo):
    return pd.read_csv(results / "smoke" / env / algo / "seed-0" / "eval.csv")


def test_td3_learns_to_balance_the_inverted_pendulum_for_a_while(results):
    suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", "5000",
              "--results", str(results), "--set", "actor_hidden=[64,64]", "critic_hidden=[64,64]", check=True)
    returns = curve(results, "InvertedPendulum-v5", "td3")["return_mean"]
    # The untrained policy falls within ~5-20 steps; the trained one balances several times longer.
    assert returns.iloc[-4:].mean() >= 30 and returns.iloc[-4:].mean() >= 3 * returns.iloc[0]


def test_dqn_improves_on_cartpole(results):
    suite_cli("run", "--algo", "dqn", "--env", "CartPole-v1", "--profile", "smoke", "--episodes", "120",
              "--results", str(results), "--set", "hidden=[64,64]", "learning_starts=1000", "train_every=256",
              "gradient_steps=128", check=True)     # DQN's own schedule, not the smoke profile's
    returns = curve(results, "CartPole-v1", "dqn")["return_mean"]
    assert returns.max() >= 100 > returns.iloc[0] * 2


@pytest.mark.slow
def test_sac_learns_to_swing_the_pendulum_up(results):
    """Pendulum's untrained policy scores about −1,200 to −1,800 an episode (it never swings up); SAC with its
    own defaults holds it up by 5,000 steps (−150 is the usual 'solved'; benchmarks/sac_vs_sb3.py has the
    20,000-step numbers beside Stable-Baselines3's). Its [64, 64] networks had not learnt by then."""
    suite_cli("run", "--algo", "sac", "--env", "Pendulum-v1", "--profile", "quick", "--steps", "5000",
              "--results", str(results), check=True)
    returns = pd.read_csv(results / "quick" / "Pendulum-v1" / "sac" / "seed-0" / "eval.csv")["return_mean"]
    assert returns.iloc[0] < -900 and returns.iloc[-1] > -400
