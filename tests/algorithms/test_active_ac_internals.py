"""active-ac's choice of steps on both schedules, pinned in one process: which rows it learns from, what it
keeps for the trace, and when it may be checkpointed. (Each test names the bug it catches.)"""

import copy

import numpy as np
import pytest
import torch

from algorithms.selection import argmax_in_intervals, selection_score
from algorithms.thinning import gaps_and_accumulated_rewards
from agents import discrete_agent as agent_of, transition

pytestmark = pytest.mark.pinned


def rewarded(t: int, terminated: bool = False):
    """transition(t) with a reward that differs per step, so that δ² differs per step."""
    base = transition(t, terminated)
    return type(base)(base.obs, base.action, 0.1 * ((7 * t) % 5), base.next_obs, base.terminated, base.truncated)


def test_the_episode_schedule_learns_from_exactly_the_argmax_of_each_interval(tmp_path):
    """Catches: the batch of every step (or of the wrong steps) returned, the score's terms swapped or β
    ignored, the trace's kept flags not the learnt rows."""
    agent = agent_of("active-ac", tmp_path, schedule="episode", intervals=[4], beta=0.5)
    for t in range(10):
        agent.observe(rewarded(t, terminated=t == 9))
    episode = agent.episode.tensors(agent.device)
    td_term, entropy = agent.selection_terms(episode)
    expected = argmax_in_intervals(selection_score(td_term, entropy, 0.5, "mean").total, 4)
    assert expected.tolist() != [0, 4, 8]                                # the score decides, not the stride
    chosen, diagnostics = agent.transitions_to_learn_from(episode)
    torch.testing.assert_close(chosen.obs, episode.obs[expected])
    torch.testing.assert_close(chosen.reward, episode.reward[expected])
    assert diagnostics["selection/kept"] == 3 and diagnostics["selection/interval"] == 4
    trace = agent.episode_trace()
    assert trace.kept.dtype == torch.bool and trace.kept.nonzero().flatten().tolist() == expected.tolist()
    assert [row["selected"] for row in trace.rows()] == [t in expected.tolist() for t in range(10)]
    assert all(type(row["selected"]) is bool for row in trace.rows())   # stored as True/False, not 1.0/0.0


def test_the_step_schedule_updates_on_the_kept_row_of_each_interval_alone(tmp_path):
    """Catches: the update given every row of the interval, or a row other than the interval's argmax."""
    agent = agent_of("active-ac", tmp_path, schedule="step", intervals=[4], updates="selected")
    seen = []
    learn = agent.update

    def recording(batch, steps):
        seen.append((batch.obs.clone(), batch.reward.clone()))
        return learn(batch, steps=steps)

    agent.update = recording
    for t in range(3):
        agent.observe(rewarded(t))
    before = copy.deepcopy(agent)                                         # the networks that score the interval
    before.episode.add(rewarded(3))
    interval = before.episode.tensors(before.device)
    td_term, entropy = before.selection_terms(interval)
    agent.observe(rewarded(3))
    best = int(argmax_in_intervals(selection_score(td_term, entropy, 1.0, "mean").total, 4)[0])
    assert len(seen) == 1 and seen[0][0].shape[0] == 1
    torch.testing.assert_close(seen[0][1], interval.reward[best:best + 1])


def test_the_step_schedule_leaves_no_trace_and_refuses_a_checkpoint_inside_an_episode(tmp_path):
    """Catches: a trace (or an empty string standing for none) left from the step schedule, and a checkpoint
    taken mid-episode (the interval's state is not saved) or refused with another message."""
    agent = agent_of("active-ac", tmp_path, schedule="step", intervals=[4])
    for t in range(2):
        agent.observe(rewarded(t))
    with pytest.raises(RuntimeError, match="active-ac is checkpointed only between episodes"):
        agent.state_dict()
    for t in range(2, 6):
        agent.observe(rewarded(t, terminated=t == 5))
    agent.end_episode()
    assert agent.episode_trace() is None
    agent.state_dict()                                                    # between episodes: allowed


def test_accumulated_rewards_over_long_gaps_keep_double_precision_until_the_end():
    """Catches: the discounted suffix sums kept in float32, whose difference loses digits over 2,000 steps of
    large rewards (G = S_t − γ^Δ S_t+Δ cancels two numbers ~100× larger than itself)."""
    rng = np.random.default_rng(0)
    rewards = (100.0 + rng.random(2000)).astype(np.float32)
    selected = np.arange(0, 2000, 4)
    gamma = 0.99
    gaps, accumulated = gaps_and_accumulated_rewards(torch.from_numpy(rewards), torch.from_numpy(selected), gamma)
    exact = [sum(gamma ** k * float(rewards[t + k]) for k in range(4)) for t in selected]
    assert gaps.tolist() == [4] * 500
    np.testing.assert_allclose(accumulated.numpy(), exact, rtol=2e-7)
