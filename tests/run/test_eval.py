"""A trained agent back from its run directory: `suite eval` replays its last evaluation, writes a video,
and `load_policy` gives the same actions from policy.pt alone."""


import numpy as np
import pandas as pd
import pytest
import torch

from conftest import SMALL_NETS, suite_cli
from suite.envs.registry import env_spec, make_env
from suite.run.policy import load_policy


def smoke_run(results, algo: str, env: str, *sets: str) -> None:
    suite_cli("run", "--algo", algo, "--env", env, "--profile", "smoke", "--results", str(results),
              *(["--set", *sets] if sets else []), check=True)


@pytest.mark.parametrize("algo, env, sets", [("td3", "InvertedPendulum-v5", SMALL_NETS),
                                             ("dqn", "CartPole-v1", ["hidden=[16]"])])
def test_eval_repeats_the_last_evaluation_of_a_finished_run(algo, env, sets, results):
    smoke_run(results, algo, env, *sets)
    run_dir = results / "smoke" / env / algo / "seed-0"
    last = pd.read_csv(run_dir / "eval.csv")["return_mean"].iloc[-1]
    result = suite_cli("eval", str(run_dir), check=True)
    assert f"return {last:.2f}" in result.stdout and f"same seeds): {last:.2f}" in result.stdout
    assert "final agent" not in result.stdout and "otherwise" not in result.stdout
    fewer = suite_cli("eval", str(run_dir), "--episodes", "1", check=True)     # not the evaluation's episodes
    assert "1 episode," in fewer.stdout and "same seeds" not in fewer.stdout


def test_eval_says_when_the_final_agent_learnt_after_the_last_evaluation(results):
    """Reacher's 50-step episodes end on the budget's last step, after the evaluation taken there: the
    per-episode schedule then learns from that episode, so the stored agent is not the one evaluated."""
    smoke_run(results, "td3", "Reacher-v5", *SMALL_NETS)
    run_dir = results / "smoke" / "Reacher-v5" / "td3" / "seed-0"
    last = pd.read_csv(run_dir / "eval.csv").iloc[-1]
    final_episode = pd.read_csv(run_dir / "episodes.csv").iloc[-1]
    assert last["step"] == final_episode["step"] == 1000 and last["episode"] == final_episode["episode"]
    result = suite_cli("eval", str(run_dir), check=True)
    assert f"same seeds): {last['return_mean']:.2f}; it was taken before the end of the run's last episode" \
        in " ".join(result.stdout.split()) and "not the one evaluated" in result.stdout


def test_eval_writes_a_video_that_decodes_to_every_frame(results, tmp_path):
    imageio = pytest.importorskip("imageio.v2", reason="video needs imageio[ffmpeg] (the dev extra)")
    smoke_run(results, "ac", "CartPole-v1", "hidden=[16]")
    run_dir = results / "smoke" / "CartPole-v1" / "ac" / "seed-0"
    video = tmp_path / "cartpole.mp4"
    result = suite_cli("eval", str(run_dir), "--episodes", "2", "--seed", "5", "--video", str(video), check=True)
    frames = int(result.stdout.split("video: ")[1].split("(")[1].split()[0])
    with imageio.get_reader(video) as reader:
        decoded = sum(1 for _ in reader)
    assert decoded == frames > 2


def test_load_policy_acts_as_the_stored_agent(results):
    """policy.pt alone gives the stored agent's greedy action on every state of an episode (and so the same
    return): compared action by action, not by a return that any policy reaches on a task rewarding each step."""
    smoke_run(results, "td3", "InvertedPendulum-v5", *SMALL_NETS)
    run_dir = results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0"
    state = torch.load(run_dir / "policy.pt", weights_only=True)
    assert all(isinstance(v, torch.Tensor) for v in state.values()) and any(k.startswith("actor.") for k in state)
    policy = load_policy(run_dir)
    from suite.run.policy import load_agent
    agent, *_, scratch = load_agent(run_dir)
    env = make_env(env_spec("InvertedPendulum-v5"))
    obs, _ = env.reset(seed=3)
    steps, done = 0, False
    while not done:
        action = policy(obs)
        assert np.array_equal(action, agent.act(obs, explore=False))
        obs, _, terminated, truncated, _ = env.step(action)
        steps, done = steps + 1, terminated or truncated
    probes = np.random.default_rng(0).normal(size=(20, *obs.shape)).astype(np.float32)
    actions = np.stack([policy(o) for o in probes])
    assert all(np.array_equal(policy(o), agent.act(o, explore=False)) for o in probes)
    assert steps > 0 and np.unique(actions.round(6), axis=0).shape[0] > 1     # a policy, not a constant
    scratch.cleanup()


def test_eval_of_something_that_is_not_a_run_exits_2(tmp_path):
    result = suite_cli("eval", str(tmp_path))
    assert result.returncode == 2 and "not a run directory" in result.stderr


def test_eval_takes_the_path_suite_run_prints_and_a_method_directory_of_one_seed(results):
    printed = suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--results",
                        str(results), "--set", *SMALL_NETS, check=True).stdout
    run_dir = results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0"
    assert f"results in {run_dir.resolve()}" in printed
    assert suite_cli("eval", str(run_dir.parent), "--episodes", "1").returncode == 0
    (run_dir.parent / "seed-1").mkdir()
    (run_dir.parent / "seed-1" / "config.json").write_text((run_dir / "config.json").read_text())
    several = suite_cli("eval", str(run_dir.parent))
    assert several.returncode == 2 and "holds 2 runs; give one of them" in several.stderr
