"""amtd's parts that no hand-computed target reaches, pinned in one process: which agents have a context
classifier, how many updates an episode buys, which steps count as warm-up, the target's plumbing on
states that differ, and the diagnostics it logs. Each test names the bug it would catch."""

import gymnasium as gym
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from algorithms.adaptive_target import adaptive_target, multi_step_backups
from suite.core.agent import EnvInfo
from agents import BOX, OBS, agent_with_two_episodes, continuous_agent as agent_of, targets, transitions

pytestmark = pytest.mark.pinned


@pytest.mark.parametrize("context, lookahead, has_classifier", [("on", 3, True), ("on", 2, True), ("off", 3, False),
                                                                 ("on", 1, False)])
def test_the_classifier_exists_only_where_it_can_switch_a_backup_off(context, lookahead, has_classifier, tmp_path):
    """Catches: `context == on or l > 1` (a classifier trained with the context off), `l ≥ 1` or `l > 2` (none
    at l = 2, whose second backup it switches), or more than the two classes of the sign of the advantage."""
    agent = agent_of("amtd", tmp_path, context=context, lookahead=lookahead)
    assert agent.uses_classifier == has_classifier and hasattr(agent, "classifier") == has_classifier
    if has_classifier:
        assert agent.classifier(torch.zeros(4, OBS), torch.zeros(4, 2)).shape == (4, 2)
        assert "classifier" in agent.modules()


@pytest.mark.parametrize("updates, expected", [("steps", 7), ("selected", 3)])
def test_an_episode_buys_one_update_per_environment_step_or_per_kept_step(updates, expected, tmp_path):
    """Catches: the two settings of `updates` swapped or ignored. K = 3 over 7 steps keeps 3."""
    agent = agent_of("amtd", tmp_path, intervals=[3], updates=updates, batch_size=2)
    for transition in transitions(7, terminate_last=True):
        agent.observe(transition)
    agent.end_episode()
    assert agent.buffer.size == 3 and agent.updates == expected


def test_only_the_warm_up_steps_record_no_exploration_noise(tmp_path):
    """Catches: the first step after the warm-up (step random_steps) counted in it (`<=`), or the noise of
    every step zeroed or kept."""
    info = EnvInfo(observation_space=gym.spaces.Box(-1, 1, (OBS,), np.float32), action_space=BOX, random_steps=3,
                   seed=0, device="cpu", workdir=tmp_path, max_transitions=64)
    from algorithms.amtd import AMTD, AMTDConfig
    agent = AMTD(AMTDConfig(actor_hidden=(8,), critic_hidden=(8,), batch_size=4), info)
    for t, transition in enumerate(transitions(5)):
        agent.last_exploration = np.full(2, t + 1.0, np.float32)
        agent.observe(transition)
    assert agent.episode_warm_up == [True, True, True, False, False]
    assert [float(noise[0]) for noise in agent.episode_noise] == [0.0, 0.0, 0.0, 4.0, 5.0]


def test_the_adaptive_target_bootstraps_each_backup_from_its_own_tuples_state(tmp_path):
    """Catches: the states of the l − 1 later tuples gathered in the wrong order (transposed sequence axes),
    so that a backup bootstraps from another row's or another tuple's state. Random networks (the value
    depends on the state), one episode of 6 distinct tuples, starts 0–2 so that every backup is available."""
    agent = agent_of("amtd", tmp_path, context="off", lookahead=3, policy_noise=0.0, gamma=0.9)
    rng = np.random.default_rng(0)
    for t in range(6):
        agent.buffer.add(obs=rng.uniform(-1, 1, OBS), action=rng.uniform(-2, 2, 2), reward=float(t),
                         next_obs=rng.uniform(-1, 1, OBS), terminated=0.0, accumulated=1.0 + t, gap=2, episode=1,
                         episode_terminated=0.0)
    batch = agent.buffer.sequences(torch.arange(3), 3)
    seq = batch.seq
    one_step, mean_q = [], []
    with torch.no_grad():
        for i in range(3):
            states = torch.stack([batch.next_obs[i], seq.obs[i, 1], seq.obs[i, 2]])
            q1, q2 = agent.critic_target(states, agent.actor_target(states))
            one_step.append(batch.reward[i] + 0.9 * torch.minimum(q1[0], q2[0]))
            mean_q.append((q1[1:] + q2[1:]) / 2)
    backups = multi_step_backups(seq.accumulated[:, :-1], seq.gap[:, :-1], torch.stack(mean_q), torch.zeros(3, 2), 0.9)
    on = torch.ones(3, 2, dtype=torch.bool)
    expected = adaptive_target(torch.stack(one_step), backups, on, on)
    torch.testing.assert_close(agent.critic_target_values(batch).values, expected)


def test_the_targets_diagnostics_count_the_backups_on_and_the_shift_from_the_one_step_target(tmp_path):
    """Catches: a backup counted on where it is unavailable (`available | switches`), the fraction taken over
    the wrong axis, or the shift's sign. The two hand-computed episodes of test_amtd: backup 2 is available
    for 4 of the 5 tuples, backup 3 for 3; the one-step targets are 2, 2, 1, 2, 2."""
    agent = agent_with_two_episodes(tmp_path, context="off")
    metrics = agent.critic_target_values(agent.buffer.sequences(torch.arange(5), agent.config.lookahead)).metrics
    assert float(metrics["context/b2_on"]) == pytest.approx(0.8) and float(metrics["context/b3_on"]) == pytest.approx(0.6)
    shift = targets(agent) - torch.tensor([2.0, 2.0, 1.0, 2.0, 2.0])
    assert float(metrics["target/adaptive_minus_one_step"]) == pytest.approx(float(shift.mean()))


def test_the_classifier_reports_its_loss_and_accuracy_on_the_batch_before_its_step(tmp_path):
    """Catches: the metrics under other names (episodes.csv's columns), or the accuracy counting the misses."""
    agent = agent_of("amtd", tmp_path, lookahead=3)
    obs, actions = torch.rand(32, OBS) * 2 - 1, torch.rand(32, 2) * 4 - 2
    with torch.no_grad():
        label = (agent.critic.q1(obs, actions) > agent.critic.q1(obs, agent.actor(obs))).long()
        logits = agent.classifier(obs, actions)

    class Batch:
        pass

    batch = Batch()
    batch.obs, batch.action = obs, actions
    metrics = agent.train_classifier(batch)
    assert set(metrics) == {"losses/classifier", "context/classifier_accuracy"}
    torch.testing.assert_close(metrics["losses/classifier"], F.cross_entropy(logits, label))
    assert float(metrics["context/classifier_accuracy"]) == pytest.approx(float((logits.argmax(-1) == label).float().mean()))


def test_each_switch_compares_the_classifiers_label_of_a_later_tuple_with_its_start_tuple(tmp_path):
    """Catches: the labels of the sequence gathered in the wrong order, so that b_j compares other rows' or
    other tuples' labels. A random classifier on 6 distinct tuples, checked row by row."""
    agent = agent_of("amtd", tmp_path, lookahead=3)
    rng = np.random.default_rng(1)
    for t in range(6):
        agent.buffer.add(obs=rng.uniform(-1, 1, OBS), action=rng.uniform(-2, 2, 2), reward=0.0,
                         next_obs=rng.uniform(-1, 1, OBS), terminated=0.0, accumulated=0.0, gap=1, episode=1,
                         episode_terminated=0.0)
    with torch.no_grad():
        last = agent.classifier.body[-1]
        last.weight.mul_(50.0)                                     # labels that vary from tuple to tuple
    seq = agent.buffer.sequences(torch.arange(4), 3).seq
    bootstrap = seq.valid[:, 1:]
    with torch.no_grad():
        switches = agent.context_switches(seq, bootstrap)
        labels = [[int(agent.classifier(seq.obs[i, m:m + 1], seq.action[i, m:m + 1]).argmax()) for m in range(3)]
                  for i in range(4)]
    expected = torch.tensor([[labels[i][j] == labels[i][0] or not bool(bootstrap[i, j - 1]) for j in (1, 2)]
                             for i in range(4)])
    assert torch.equal(switches, expected) and len({tuple(row) for row in labels}) > 1
