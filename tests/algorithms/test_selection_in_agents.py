"""Algorithm 1 inside the agents, in one process: amtd's score terms against an independent per-sample
autograd, the steps it stores at an episode end, and the selector's state across a checkpoint. Each test
names the bug it would catch."""

import numpy as np
import pytest
import torch

from algorithms.selection import IntervalSelector, argmax_in_intervals, selection_score
from baselines.common.batch import Batch
from agents import ACT, OBS, continuous_agent as agent_of, transitions

pytestmark = pytest.mark.pinned


def one_episode(count: int = 7, seed: int = 3) -> Batch:
    steps = list(transitions(count, terminate_last=True, seed=seed))
    stack = lambda name: torch.as_tensor(np.stack([getattr(t, name) for t in steps]), dtype=torch.float32)
    return Batch(obs=stack("obs"), action=stack("action"), reward=torch.tensor([t.reward for t in steps]),
                 next_obs=stack("next_obs"), terminated=torch.tensor([float(t.terminated) for t in steps]))


def per_sample_squared_gradient(actor, objective) -> torch.Tensor:
    """‖∇_θ objective(n)‖² one sample at a time, by autograd (what policy_norms computes in one pass)."""
    values = []
    for n in range(objective.__defaults__[0]):
        grads = torch.autograd.grad(objective(n), list(actor.parameters()))
        values.append(sum(g.square().sum() for g in grads))
    return torch.stack(values)


def test_amtds_td_term_is_the_squared_one_step_error_of_the_first_online_critic(tmp_path):
    """Catches: a target critic or the second critic in δ, a bootstrap past a termination, γ dropped, or δ not
    squared."""
    agent = agent_of("amtd", tmp_path, intervals=[2], gamma=0.9)
    with torch.no_grad():                                          # the online critics ≠ their targets
        for p in agent.critic.parameters():
            p.add_(0.1)
    episode = one_episode()
    noise, warm_up = torch.zeros(7, ACT), torch.zeros(7, dtype=torch.bool)
    td_term, _ = agent.selection_terms(episode, noise, warm_up)
    with torch.no_grad():
        q = agent.critic.q1(episode.obs, episode.action)
        next_q = agent.critic.q1(episode.next_obs, agent.actor(episode.next_obs))
    delta = episode.reward + 0.9 * (1 - episode.terminated) * next_q - q
    torch.testing.assert_close(td_term, delta.square())
    assert episode.terminated[-1] == 1 and td_term[-1] == pytest.approx(float((episode.reward[-1] - q[-1]) ** 2))


@pytest.mark.parametrize("policy_term", ["gaussian", "dpg"])
def test_amtds_policy_term_is_each_samples_squared_gradient_norm_and_zero_in_the_warm_up(policy_term, tmp_path):
    """Catches: the noise not divided by σ², σ not on the action's scale, the DPG norm of the wrong critic, or a
    warm-up step (uniform actions, ∇θ log π = 0) given a policy term."""
    agent = agent_of("amtd", tmp_path, intervals=[2], policy_term=policy_term, exploration_noise=0.3)
    episode = one_episode()
    noise = torch.as_tensor(np.random.default_rng(1).normal(size=(7, ACT)), dtype=torch.float32)
    warm_up = torch.tensor([True, True, False, False, False, False, False])
    _, policy = agent.selection_terms(episode, noise, warm_up)
    sigma = 0.3 * 2.0                                              # the action half-range is 2
    if policy_term == "gaussian":
        objective = lambda n, count=7: (noise[n] / sigma ** 2 * agent.actor(episode.obs[n:n + 1])[0]).sum()
    else:
        objective = lambda n, count=7: agent.critic.q1(episode.obs[n:n + 1], agent.actor(episode.obs[n:n + 1]))[0]
    expected = per_sample_squared_gradient(agent.actor, objective)
    torch.testing.assert_close(policy[2:], expected[2:], rtol=1e-4, atol=1e-6)
    assert policy[:2].tolist() == [0.0, 0.0] and (expected[:2] > 0).all()


def test_amtd_stores_the_argmax_of_its_score_in_each_interval_with_the_intervals_rewards(tmp_path):
    """Catches: the kept step off by one, scores from the wrong terms, or the thinned tuple's accumulated
    reward or gap not the ones of its own interval. K = 3 over 7 steps: intervals [0, 3), [3, 6), [6, 7)."""
    agent = agent_of("amtd", tmp_path, intervals=[3], gamma=0.5, batch_size=64)   # no update this episode
    episode = one_episode()
    rng = np.random.default_rng(5)
    noises = rng.normal(size=(7, ACT)).astype(np.float32)
    for transition, noise in zip(transitions(7, terminate_last=True, seed=3), noises):
        agent.last_exploration = noise
        agent.observe(transition)
    td_term, policy_term = agent.selection_terms(episode, torch.as_tensor(noises), torch.zeros(7, dtype=torch.bool))
    score = selection_score(td_term, policy_term, agent.config.beta, agent.config.score_norm).total
    kept = argmax_in_intervals(score, 3).tolist()
    diagnostics = agent.end_episode()
    assert agent.buffer.size == 3 and diagnostics["selection/kept"] == 3.0
    assert agent.episode_trace().kept.nonzero().flatten().tolist() == kept     # what the harness stores
    stored = agent.buffer.sequences(torch.arange(3), 2).seq           # each tuple and the next
    torch.testing.assert_close(stored.obs[:, 0], episode.obs[kept])
    ends = kept[1:] + [7]
    for n, (t, end) in enumerate(zip(kept, ends)):
        accumulated = sum(0.5 ** (k - t) * float(episode.reward[k]) for k in range(t, end))
        assert float(stored.accumulated[n, 0]) == pytest.approx(accumulated)
        assert int(stored.gap[n, 0]) == end - t


def test_the_interval_selectors_state_survives_a_checkpoint_with_its_random_stream():
    """Catches: the schedule position or the random-selection RNG left out of the state (a resumed run would
    keep other steps than an uninterrupted one)."""
    straight, resumed = IntervalSelector((4, 2), "random", seed=0), IntervalSelector((4, 2), "random", seed=0)
    no_score = lambda: None
    for _ in range(3):
        straight.select(9, no_score)
        resumed.select(9, no_score)
    restored = IntervalSelector((4, 2), "random", seed=123)
    restored.load_state_dict(resumed.state_dict())
    for _ in range(4):
        a, b = straight.select(9, no_score), restored.select(9, no_score)
        assert a[0].tolist() == b[0].tolist() and a[1] == b[1]


def test_the_selector_walks_its_schedule_one_episode_at_a_time_and_keeps_the_first_or_random_steps():
    """Catches: the episode counter not advanced (or by two), the `first` ablation not taken, or a random
    step drawn outside its interval (the short last one included)."""
    first = IntervalSelector((8, 4), "first", seed=0)
    picks = [first.select(10, lambda: None) for _ in range(3)]
    assert [interval for _, interval in picks] == [8, 4, 8] and first.episodes_seen == 3
    assert picks[0][0].tolist() == [0, 8] and picks[1][0].tolist() == [0, 4, 8]
    random = IntervalSelector((4,), "random", seed=0)
    draws = torch.stack([random.select(10, lambda: None)[0] for _ in range(300)])
    for column, (low, high) in enumerate([(0, 3), (4, 7), (8, 9)]):
        assert draws[:, column].min() == low and draws[:, column].max() == high


def test_the_trace_of_an_episode_has_every_part_of_the_score_and_marks_the_kept_steps(tmp_path):
    """Catches: a part of the score or the kept mask left out of, or swapped in, the stored trace."""
    from algorithms.selection import ActiveSelection, SelectionConfig
    selection = ActiveSelection(SelectionConfig(intervals=(2,), beta=0.5, score_norm="mean"), seed=0)
    td, policy = torch.tensor([1.0, 4.0, 0.0, 3.0, 2.0]), torch.tensor([4.0, 0.0, 8.0, 1.0, 7.0])
    trace = selection.choose(5, lambda: (td, policy)).trace
    rows = trace.rows()
    assert [r["t"] for r in rows] == [0, 1, 2, 3, 4] and {r["interval"] for r in rows} == {2}
    assert [r["td_term"] for r in rows] == td.tolist() and [r["policy_term"] for r in rows] == policy.tolist()
    assert [r["td_score"] for r in rows] == [0.5, 2.0, 0.0, 1.5, 1.0]
    assert [r["policy_score"] for r in rows] == [0.5, 0.0, 1.0, 0.125, 0.875]
    assert [r["score"] for r in rows] == [1.0, 2.0, 1.0, 1.625, 1.875]
    assert [r["selected"] for r in rows] == [False, True, False, True, True]


def test_a_sequence_never_reaches_a_row_past_the_stored_size(tmp_path):
    """Catches: rows at or past `size` counted as stored. After a resume the rows a killed run wrote past its
    checkpoint are still in the file, with the same episode id, until they are written again."""
    agent = agent_of("amtd", tmp_path, lookahead=3)
    for t in range(5):
        agent.buffer.add(obs=np.zeros(OBS), action=np.zeros(ACT), reward=0.0, next_obs=np.zeros(OBS), terminated=0.0,
                         accumulated=0.0, gap=1, episode=1, episode_terminated=0.0)
    agent.buffer.size, agent.buffer.position = 3, 3                # as a resume from a checkpoint at 3 rows leaves it
    valid = agent.buffer.sequences(torch.tensor([0, 1, 2]), 3).seq.valid
    assert valid.tolist() == [[True, True, True], [True, True, False], [True, False, False]]


def test_amtd_refuses_a_gaussian_policy_term_without_exploration_noise_and_only_that(tmp_path):
    """Catches: the check inverted or tied to another noise level, or its message no longer saying what to do."""
    from algorithms.amtd import AMTDConfig
    from suite.core.errors import UsageError
    with pytest.raises(UsageError) as refused:
        AMTDConfig(exploration_noise=0.0).check()
    assert str(refused.value) == ("policy_term=gaussian needs exploration_noise > 0 (log π of a Gaussian of zero "
                                  "width is undefined); use policy_term=dpg, or score_terms=td")
    AMTDConfig(exploration_noise=0.0, policy_term="dpg").check()
    AMTDConfig(exploration_noise=1.0).check()
    with pytest.raises(UsageError) as refused:
        AMTDConfig(schedule="per-step").check()
    assert str(refused.value) == ("amtd selects its samples at each episode end, so schedule must be per-episode "
                                  "(got schedule='per-step')")


@pytest.mark.parametrize("updates, expected", [("selected", 2), ("steps", 5)])
def test_active_acs_episode_schedule_takes_its_updates_from_the_kept_or_all_steps(updates, expected, tmp_path):
    """Catches: the two settings swapped, or the batches counted with the wrong division."""
    from agents import discrete_agent
    agent = discrete_agent("active-ac", tmp_path, schedule="episode", updates=updates, batch_size=2, epochs=1)
    assert agent.gradient_steps(episode_length=10, kept=4) == expected
