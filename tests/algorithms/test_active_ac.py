"""Active TD(0) actor-critic: K = 1 is the vanilla actor-critic exactly; K > 1 keeps one step per interval."""

import numpy as np
import pandas as pd

from conftest import suite_cli


def run(results, algo, *sets):
    suite_cli("run", "--algo", algo, "--env", "CartPole-v1", "--profile", "smoke", "--episodes", "30",
              "--results", str(results), *(["--set", *sets] if sets else []), check=True)
    directory = results / "smoke" / "CartPole-v1" / algo / "seed-0"
    return pd.read_csv(directory / "eval.csv"), pd.read_csv(directory / "episodes.csv")


def test_active_ac_with_k_1_reproduces_ac(tmp_path):
    ac_eval, ac_episodes = run(tmp_path / "ac", "ac")
    active_eval, active_episodes = run(tmp_path / "active", "active-ac", "intervals=[1]")
    pd.testing.assert_frame_equal(ac_eval, active_eval)
    shared = [c for c in ac_episodes.columns]
    pd.testing.assert_frame_equal(ac_episodes[shared], active_episodes[shared])


def test_active_ac_keeps_one_step_per_interval(tmp_path):
    _, episodes = run(tmp_path, "active-ac", "intervals=[4,2]")
    assert list(episodes["selection/interval"].iloc[:4]) == [4, 2, 4, 2]
    assert (episodes["selection/kept"] == np.ceil(episodes["length"] / episodes["selection/interval"])).all()
