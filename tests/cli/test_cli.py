"""The command line as a user meets it: listing, a stored run, and bad input refused with exit 2."""

import argparse
import json
import re

import pandas as pd
import pytest

from conftest import SMALL_NETS, suite_cli
from suite.cli.main import build_parser
from suite.envs.registry import environments

PAPER_ENVS = ["CliffWalking-v1", "CartPole-v1", "Acrobot-v1", "MountainCar-v0", "HalfCheetah-v5", "Hopper-v5",
              "Walker2d-v5", "Ant-v5", "Reacher-v5", "InvertedPendulum-v5", "BipedalWalker-v3"]


def test_list_envs_names_all_eleven_paper_environments():
    result = suite_cli("list", "envs", check=True)
    for env_id in PAPER_ENVS:
        assert env_id in result.stdout
    assert sorted(environments()) == sorted(PAPER_ENVS)


def test_list_algos_and_profiles():
    from suite.methods.registry import algorithms
    algos = suite_cli("list", "algos", check=True).stdout
    assert all(name in algos for name in algorithms()) and "score_norm" not in algos   # a line per algorithm
    # --full: every field with its default and help, the score settings of both active methods among them
    full = suite_cli("list", "algos", "--full", check=True).stdout
    assert full.count("score_norm") == 2 and full.count("score_terms") == 2 and "dense rank" in full
    profiles = suite_cli("list", "profiles", check=True).stdout
    assert all(name in profiles for name in ("smoke", "quick", "paper"))


def test_every_option_states_its_default_once_and_none_says_default_none():
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in commands.choices.items():
        text = command.format_help()
        for bad in ("default: None", "default: []", "default: False", "PosixPath"):
            assert bad not in text, (name, bad)
        for option in re.split(r"\n  (?=-)", text)[1:]:
            assert " ".join(option.split()).count("(default") <= 1, (name, option)
    assert "auto, cpu or cuda (default: auto)" in " ".join(commands.choices["run"].format_help().split())


def test_smoke_run_is_reported_done_and_its_curve_loads(results):
    run = suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--seed", "0", "--profile", "smoke",
                    "--results", str(results), check=True)
    assert "resolved configuration" in run.stdout.splitlines()[0]
    assert "results in" in run.stdout.strip().splitlines()[-1]
    status = json.loads(suite_cli("status", "--results", str(results), "--format", "json", check=True).stdout)
    assert [(s["env"], s["algo"], s["seed"], s["state"]) for s in status] == [
        ("InvertedPendulum-v5", "td3", 0, "done")]
    curve = pd.read_csv(results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "eval.csv")
    assert list(curve["step"]) == [0, 500, 1000]
    config = json.loads((results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "config.json").read_text())
    assert config["run"]["algo_config"]["actor_hidden"] == [400, 300]
    assert {"commit", "packages", "command", "host"} <= set(config["provenance"])


def test_any_gymnasium_id_runs_with_a_budget_from_the_command_line(results):
    suite_cli("run", "--algo", "ddpg", "--env", "Pendulum-v1", "--profile", "smoke", "--steps", "400",
              "--results", str(results), "--set", *SMALL_NETS, check=True)
    curve = pd.read_csv(results / "smoke" / "Pendulum-v1" / "ddpg" / "seed-0" / "eval.csv")
    assert curve["step"].iloc[-1] == 400


@pytest.mark.parametrize("args, message", [
    (["--algo", "no-such-algorithm", "--env", "Hopper-v5"], "unknown algorithm 'no-such-algorithm'"),
    (["--algo", "td3", "--env", "Hopper-v99"], "unknown environment 'Hopper-v99'"),
    (["--algo", "td3", "--env", "Hopper-v5", "--profile", "huge"], "unknown profile 'huge'"),
    (["--algo", "td3", "--env", "Hopper-v5", "--set", "learning_rate=3"], "unknown config key"),
    (["--algo", "td3", "--env", "Hopper-v5", "--set", "batch_size=many"], "must be an integer"),
    (["--algo", "td3", "--env", "Hopper-v5", "--set", "gamma=2"], "out of range"),
    (["--algo", "td3", "--env", "Hopper-v5", "--steps", "-5"], "positive"),
    (["--algo", "td3", "--env", "Hopper-v5", "--episodes", "5"], "use --steps"),
    (["--algo", "td3", "--env", "Hopper-v5", "--device", "tpu"], "unknown device"),
    (["--algo", "td3", "--env", "CartPole-v1"], "needs a continuous action space"),
    (["--algo", "dqn", "--env", "Hopper-v5"], "needs a discrete action space"),
    (["--algo", "ac", "--env", "CliffWalking-v1", "--set", "hidden=[20,-1]"], "out of range"),
])
def test_bad_input_exits_2_names_the_problem_and_writes_nothing(args, message, results):
    result = suite_cli("run", *args, "--results", str(results))
    assert result.returncode == 2
    assert message in result.stderr
    assert not results.exists()


def test_a_stored_run_is_never_overwritten_by_a_different_configuration(results):
    base = ["run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", "300",
            "--results", str(results), "--set", *SMALL_NETS]
    suite_cli(*base, check=True)
    stored = (results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "eval.csv").read_text()
    result = suite_cli(*base, "tau=0.1")
    assert result.returncode == 2 and "different configuration" in result.stderr and "algo_config" in result.stderr
    assert (results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "eval.csv").read_text() == stored


@pytest.mark.parametrize("algo", ["dqn", "reinforce", "ac"])
@pytest.mark.parametrize("env", ["CartPole-v1", "CliffWalking-v1"])
def test_discrete_baselines_run_on_the_smoke_profile(algo, env, results):
    suite_cli("run", "--algo", algo, "--env", env, "--profile", "smoke", "--episodes", "6",
              "--results", str(results), check=True)
    episodes = pd.read_csv(results / "smoke" / env / algo / "seed-0" / "episodes.csv")
    assert list(episodes["episode"]) == list(range(6))
    status = json.loads((results / "smoke" / env / algo / "seed-0" / "status.json").read_text())
    assert status["state"] == "done" and "episodes_to_max_return" in status


def test_cliffwalking_observations_are_one_hot_and_episodes_time_limited():
    from suite.envs.registry import env_spec, make_env
    env = make_env(env_spec("CliffWalking-v1"))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (48,) and obs.sum() == 1.0 and obs[36] == 1.0   # the start state, row 3 column 0
    steps, truncated = 0, False
    while not truncated:
        obs, _, terminated, truncated, _ = env.step(0)                     # "up" forever never reaches the goal
        steps += 1
        assert not terminated
    assert steps == 200


def test_an_experiments_status_shows_a_run_in_progress_as_running_and_one_whose_process_died_as_partial(results,
                                                                                                        tmp_path):
    """The plan counts both as partial (a matrix would resume them); `suite status --experiment` tells them apart
    by whether the process the status names still lives."""
    import os
    import platform
    import subprocess
    import sys
    spec = tmp_path / "one.toml"
    spec.write_text('profile = "smoke"\n[methods.td3]\nalgo = "td3"\nset = { actor_hidden = [16], critic_hidden = [16] }\n'
                    '[[matrix]]\nenvs = ["InvertedPendulum-v5"]\nmethods = ["td3"]\nseeds = [0]\n')
    suite_cli("run", "--all", "--experiment", str(spec), "--results", str(results), check=True)
    status_path = results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "status.json"
    status = json.loads(status_path.read_text())
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    for pid, shown in ((os.getpid(), "running"), (int(dead.stdout), "partial")):
        status_path.write_text(json.dumps({**status, "state": "running", "pid": pid, "host": platform.node()}))
        rows = json.loads(suite_cli("status", "--experiment", str(spec), "--results", str(results), "--format",
                                    "json", check=True).stdout)
        assert [row["state"] for row in rows] == [shown]
