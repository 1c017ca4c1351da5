"""Active multi-step TD: the target gathered from a thinned replay, by hand; and K = 1, l = 1, b ≡ 1
reducing exactly to TD3."""

from agents import AMTD_GAMMA as GAMMA, agent_with_two_episodes, constant_critic, targets

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch

from algorithms.amtd import AMTD, AMTDConfig
from algorithms.thinning import gaps_and_accumulated_rewards
from conftest import SMALL_NETS, suite_cli
from suite.core.agent import EnvInfo


def test_adaptive_target_with_termination_and_truncation_inside_the_lookahead(tmp_path):
    agent = agent_with_two_episodes(tmp_path, context="off")
    expected = torch.tensor([
        # R1 = 1 + .5*2 = 2 ; R2 = 1.5 + .5²*3 = 2.25 ; R3 = 1.5 + .25*1.75 + .5⁵*3 = 2.03125
        (2 + 0.5 * 2.25 + 0.25 * 2.03125) / 1.75,
        # R2 = 1.75 + .5³*3 = 2.125 ; R3 ends in the terminated episode: 1.75 + .5³*1 = 1.875 (no bootstrap)
        (2 + 0.5 * 2.125 + 0.25 * 1.875) / 1.75,
        # the terminal tuple: R1 = 1, R2 = G = 1, R3 past the termination is the full return, 1 (method.md §5)
        (1 + 0.5 * 1 + 0.25 * 1) / 1.75,
        # truncated episode: R3 would reach past the truncation and is off
        (2 + 0.5 * 2.25) / 1.5,
        # the last tuple before a truncation: only R1
        2.0])
    torch.testing.assert_close(targets(agent), expected)


def test_past_a_termination_inside_a_segment_every_higher_backup_is_the_full_return(tmp_path):
    """K = 4: the episode keeps steps 0, 4 and 8 and terminates at step 9, inside the segment of tuple 2
    (2 steps); l = 4, so tuple 1's R⁽³⁾ and R⁽⁴⁾ both reach past the termination."""
    info = EnvInfo(gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)), 0, 0, "cpu", tmp_path)
    agent = AMTD(AMTDConfig(gamma=GAMMA, lookahead=4, context="off", critic_hidden=(1,), actor_hidden=(4,)), info)
    constant_critic(agent.critic_target.critic1, 2.0)
    constant_critic(agent.critic_target.critic2, 4.0)
    rewards = torch.tensor([1.0, 0.0, 2.0, 0.0, 1.0, 1.0, 0.0, 4.0, 2.0, 8.0])
    gaps, accumulated = gaps_and_accumulated_rewards(rewards, torch.tensor([0, 4, 8]), GAMMA)
    # G₀ = 1 + .25*2 = 1.5 ; G₁ = 1 + .5 + .5³*4 = 2 ; G₂ = 2 + .5*8 = 6 (the segment the episode ends in)
    torch.testing.assert_close(accumulated, torch.tensor([1.5, 2.0, 6.0]))
    for t, (g, gap) in enumerate(zip(accumulated.tolist(), gaps.tolist())):
        agent.buffer.add(obs=np.zeros(2), action=[0.0], reward=float(rewards[4 * t]), next_obs=np.zeros(2),
                         terminated=float(t == 2 and gap == 1), accumulated=g, gap=gap, episode=1,
                         episode_terminated=1.0)
    batch = agent.buffer.sequences(torch.arange(3), 4)
    full_from_1 = 2.0 + 0.5 ** 4 * 6.0            # Σ of tuple 1's and 2's segments: the return from step 4
    expected = torch.tensor([
        # R1 = 1 + .5*2 ; R2 = 1.5 + .5⁴*3 ; R3 = 1.5 + .5⁴*2 + .5⁸*3 ; R4 = 1.5 + .5⁴*2 + .5⁸*6 (full return)
        (2.0 + 0.5 * (1.5 + 0.5 ** 4 * 3) + 0.25 * (1.5 + 0.5 ** 4 * 2 + 0.5 ** 8 * 3)
         + 0.125 * (1.5 + 0.5 ** 4 * 2 + 0.5 ** 8 * 6)) / 1.875,
        # R1 = 1 + .5*2 ; R2 = 2 + .5⁴*3 ; R3 = R4 = the full return from step 4 (both stay on)
        (2.0 + 0.5 * (2.0 + 0.5 ** 4 * 3) + 0.25 * full_from_1 + 0.125 * full_from_1) / 1.875,
        # the last tuple (not itself terminal: its step 8 is followed by step 9): R1 = 2 + .5*2 ; R2..R4 = G₂ = 6
        (3.0 + 0.5 * 6.0 + 0.25 * 6.0 + 0.125 * 6.0) / 1.875])
    torch.testing.assert_close(agent.critic_target_values(batch).values, expected)


def test_context_switch_turns_a_backup_off(tmp_path):
    agent = agent_with_two_episodes(tmp_path, context="on")
    # a classifier f(s, a) = 1[a > 0.5], by hand-set weights of its critic-shaped body
    with torch.no_grad():
        first, last = agent.classifier.body[0], agent.classifier.body[-1]
        first.weight.zero_()
        first.bias.zero_()
        first.weight[0, 2] = 1.0
        last.weight.copy_(torch.tensor([[0.0], [1.0]]))
        last.bias.copy_(torch.tensor([0.5, 0.0]))
    # start 0: f = 1, tuple 1 f = 0 → b2 = 0 ; tuple 2 f = 1 → b3 = 1
    torch.testing.assert_close(targets(agent)[0], torch.tensor((2 + 0.25 * 2.03125) / 1.25))


def test_bad_method_settings_are_refused(results):
    """Each bad setting is refused before anything is written, naming the problem (in process; one through
    the CLI for its exit code)."""
    from suite.core import config as cfg
    from suite.core.errors import UsageError
    from suite.run.runner import build_spec
    from suite.run.spec import RunRequest
    for setting, message in [("intervals=[4,0]", "out of range"), ("beta=-1", "out of range"),
                             ("lookahead=0", "out of range"), ("selection=best", "valid choices"),
                             ("schedule=per-step", "per-episode")]:
        with pytest.raises(UsageError, match=message):
            build_spec("amtd", "Hopper-v5", 0, "quick", RunRequest(overrides=cfg.parse_assignments([setting])))
    result = suite_cli("run", "--algo", "amtd", "--env", "Hopper-v5", "--results", str(results), "--set", "beta=-1")
    assert result.returncode == 2 and "out of range" in result.stderr
    assert not results.exists()

@pytest.mark.parametrize("selection", ["score", "random", "first"])


def test_amtd_runs_and_logs_its_diagnostics(selection, results):
    suite_cli("run", "--algo", "amtd", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", "600",
              "--results", str(results), "--set", *SMALL_NETS, f"selection={selection}",
              "intervals=[8,4,2,1]", check=True)
    episodes = pd.read_csv(results / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0" / "episodes.csv")
    assert {"selection/kept", "selection/mean_gap", "context/b2_on", "context/b3_on",
            "context/classifier_accuracy"} <= set(episodes.columns)
    assert list(episodes["selection/interval"].iloc[:4]) == [8, 4, 2, 1]
    kept = episodes["selection/kept"]
    assert (kept == np.ceil(episodes["length"] / episodes["selection/interval"])).all()
    traces = sorted((results / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0" / "traces").glob("*.csv"))
    if selection != "score":
        assert traces == []                                    # nothing scored, nothing to explain
        return
    evaluations = pd.read_csv(results / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0" / "eval.csv")
    assert 1 <= len(traces) <= len(evaluations)
    for path in traces:
        trace = pd.read_csv(path)
        episode = episodes[episodes.episode == int(path.stem.split("-")[1])].iloc[0]
        assert len(trace) == episode["length"] and trace["interval"].iloc[0] == episode["selection/interval"]
        chunks = trace.groupby(trace["t"] // trace["interval"])
        assert (chunks["score"].idxmax() == trace.index[trace["selected"]]).all()


def test_with_every_step_kept_one_lookahead_and_no_switches_amtd_is_td3(tmp_path):
    common = ["--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", "1500", "--set", *SMALL_NETS]
    suite_cli("run", "--algo", "td3", *common, "--results", str(tmp_path / "td3"), check=True)
    suite_cli("run", "--algo", "amtd", *common, "intervals=[1]", "lookahead=1", "context=off",
              "--results", str(tmp_path / "amtd"), check=True)
    td3 = pd.read_csv(tmp_path / "td3" / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "eval.csv")
    amtd = pd.read_csv(tmp_path / "amtd" / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0" / "eval.csv")
    pd.testing.assert_frame_equal(td3, amtd)
