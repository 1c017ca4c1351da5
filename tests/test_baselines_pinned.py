"""The baselines' parts that the learning tests only reach from outside, pinned in one process: the
actor-critic's loss and its episode schedule's batches, the metric averaging, the deterministic actor's map
to the action bounds and the optimisers' settings. Each test names the bug it would catch."""

import gymnasium as gym
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from baselines.ac import actor_critic_update
from baselines.common.metrics import mean_metrics
from baselines.common.networks import DeterministicActor, adam
from test_ac_step_schedule import agent_of, hand_set, transition


def test_the_actor_critic_losses_are_the_td0_regression_and_minus_log_pi_delta_minus_c_entropy(tmp_path):
    """Catches: the entropy bonus with the wrong sign, δ dividing log π, or a metric under another name.
    V ≡ 2, V' ≡ 1, rewards 0.5, γ = 0.9: targets 1.4 and 0.5 (terminal), δ = −0.6 and −1.5."""
    agent = agent_of("ac", tmp_path, gamma=0.9, entropy_coef=0.1)
    batch = hand_set(agent)
    with torch.no_grad():
        distribution = agent.nets.actor.distribution(batch.obs)
        delta = torch.tensor([-0.6, -1.5])
        entropy = distribution.entropy().mean()
        actor_loss = -(distribution.log_prob(batch.action) * delta).mean() - 0.1 * entropy
    metrics = actor_critic_update(agent.nets, agent.actor_optimizer, agent.critic_optimizer, batch, agent.config)
    assert set(metrics) == {"losses/critic", "losses/actor", "policy/entropy", "td/abs_error"}
    assert float(metrics["losses/critic"]) == pytest.approx((0.6 ** 2 + 1.5 ** 2) / 2)
    assert float(metrics["td/abs_error"]) == pytest.approx(1.05)
    assert float(metrics["losses/actor"]) == pytest.approx(float(actor_loss))
    assert float(metrics["policy/entropy"]) == pytest.approx(float(entropy))


def test_the_episode_schedule_takes_epochs_passes_in_consecutive_batches(tmp_path):
    """Catches: a batch that is the whole episode, starts at 0 every time, runs to the end, or updates twice.
    5 transitions, batches of 2, 2 epochs: rows [0, 1], [2, 3], [4], then again."""
    agent = agent_of("ac", tmp_path, schedule="episode", batch_size=2, epochs=2)
    seen = []
    agent.update = lambda batch, steps: seen.append((batch.obs.argmax(dim=1).tolist(), steps))
    for t in range(5):
        agent.observe(transition(t, terminated=t == 4))
    agent.end_episode()
    rows = [[0, 1], [2, 3], [0]]                                   # transition t has the one-hot obs t mod 4
    assert seen == [(r, 1) for r in rows + rows]


def test_metrics_are_averaged_over_the_updates_that_report_them():
    """Catches: the empty case inverted (every episode's metrics dropped), or a metric averaged over the
    updates that lack it."""
    assert mean_metrics([]) == {}
    chunks = [{"a": torch.tensor(1.0), "b": torch.tensor(4.0)}, {"a": torch.tensor(3.0)}]
    assert mean_metrics(chunks) == {"a": 2.0, "b": 4.0} and list(mean_metrics(chunks)) == ["a", "b"]


def test_the_deterministic_actor_maps_its_pre_activation_onto_asymmetric_bounds():
    """Catches: the half-range or the midpoint wrong (a symmetric box hides the midpoint), or tanh divided."""
    actor = DeterministicActor(3, 2, (4,), low=np.array([-1.0, 0.0]), high=np.array([3.0, 1.0]))
    pre = torch.tensor([[-50.0, -50.0], [0.0, 0.0], [50.0, 50.0], [0.5, -0.5]])
    expected = torch.tensor([[-1.0, 0.0], [1.0, 0.5], [3.0, 1.0],
                             [1.0 + 2.0 * np.tanh(0.5), 0.5 - 0.5 * np.tanh(0.5)]], dtype=torch.float32)
    torch.testing.assert_close(actor.squash(pre), expected)


def test_adam_takes_the_learning_rate_it_is_given():
    """Catches: the rate dropped (Adam's default 1e-3 is also the configs' default, so only another rate
    shows it)."""
    assert adam([torch.nn.Parameter(torch.zeros(1))], 0.02).param_groups[0]["lr"] == 0.02
