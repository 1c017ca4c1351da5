"""Every update pinned: which networks change on which update, the smoothed target action, the classifier's
label, and what reaches each buffer, each against an independent computation on small seeded agents. Each
test names the bug it would catch."""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch

from agents import ACT, OBS, continuous_agent as agent_of, transitions
from baselines.common.batch import Batch
from baselines.common.networks import gradient_step, soft_update
from baselines.common.replay import ReplayBuffer
from suite.core.agent import Transition

pytestmark = pytest.mark.pinned


def parameters(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def same(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a, b))

@pytest.mark.parametrize("algo", ["td3", "amtd"])


def test_td3_updates_the_actor_and_both_targets_every_second_update_and_the_targets_by_tau(algo, tmp_path):
    """Catches: a policy delay of 1, targets updated every step, or a τ applied the wrong way round."""
    agent = agent_of(algo, tmp_path, intervals=[1], lookahead=1) if algo == "amtd" else agent_of(algo, tmp_path)
    for transition in transitions(12, truncate_last=True):
        agent.observe(transition)
    if algo == "amtd":
        agent.end_episode()                                        # stores the episode (and trains on it)
    nets = {name: parameters(getattr(agent, name)) for name in ("actor", "critic", "actor_target", "critic_target")}
    agent.updates = 0
    agent.train(1)                                                 # update 1 of 2: the critic only
    assert not same(parameters(agent.critic), nets["critic"])
    for name in ("actor", "actor_target", "critic_target"):
        assert same(parameters(getattr(agent, name)), nets[name]), name
    expected_critic_target = copy.deepcopy(agent.critic_target)
    expected_actor_target = copy.deepcopy(agent.actor_target)
    agent.train(1)                                                 # update 2 of 2: actor, then both targets
    assert not same(parameters(agent.actor), nets["actor"])
    soft_update(expected_critic_target, agent.critic, agent.config.tau)
    soft_update(expected_actor_target, agent.actor, agent.config.tau)
    for got, want in ((agent.critic_target, expected_critic_target), (agent.actor_target, expected_actor_target)):
        for p, q in zip(got.parameters(), want.parameters()):
            torch.testing.assert_close(p, q)
    target = parameters(agent.critic_target)[0]
    online = parameters(agent.critic)[0]
    before = nets["critic_target"][0]
    torch.testing.assert_close(target, (1 - agent.config.tau) * before + agent.config.tau * online)


def test_soft_update_moves_a_target_by_tau_toward_its_source():
    """Catches: θ' ← τθ' + (1 − τ)θ (the rates swapped)."""
    target, source = torch.nn.Linear(1, 1, bias=False), torch.nn.Linear(1, 1, bias=False)
    with torch.no_grad():
        target.weight.fill_(1.0)
        source.weight.fill_(3.0)
    soft_update(target, source, 0.25)
    assert target.weight.item() == pytest.approx(1.5)              # 0.75 · 1 + 0.25 · 3


def test_the_smoothed_target_action_is_the_target_actor_plus_clipped_scaled_noise_within_bounds(tmp_path):
    """Catches: no smoothing noise, noise not clipped, noise not scaled to the action range, no clamp."""
    agent = agent_of("td3", tmp_path)
    next_obs = torch.rand(256, OBS) * 2 - 1
    torch.manual_seed(7)
    smoothed = agent.target_action(next_obs)
    with torch.no_grad():
        mu = agent.actor_target(next_obs)
    torch.manual_seed(7)
    noise = (torch.randn_like(mu) * 0.2 * 2.0).clamp(-0.5 * 2.0, 0.5 * 2.0)
    torch.testing.assert_close(smoothed, (mu + noise).clamp(-2.0, 2.0))
    assert (smoothed - mu).abs().max() > 0.3                       # the noise is there, on the action's scale


def test_a_saturated_target_actor_plus_noise_is_clamped_to_each_bound(tmp_path):
    """Catches: the clamp to the low or the high bound dropped (an actor at its bounds plus noise leaves them)."""
    agent = agent_of("td3", tmp_path)
    with torch.no_grad():
        last = agent.actor_target.body[-1]
        last.weight.zero_()
        last.bias.copy_(torch.tensor([20.0, -20.0]))          # μ'(s') = (2, −2): the high and the low bound
    torch.manual_seed(0)
    smoothed = agent.target_action(torch.rand(256, OBS))
    assert smoothed[:, 0].max() == 2.0 and smoothed[:, 1].min() == -2.0
    assert (smoothed[:, 0] < 2.0).any() and (smoothed[:, 1] > -2.0).any()   # noise inward is kept


def test_the_actor_step_raises_the_first_critics_value_of_its_action(tmp_path):
    """Catches: the actor loss's sign flipped (the actor would descend Q), or the actor following the second
    critic. A small learning rate, so that one Adam step moves the value the way its gradient says."""
    agent = agent_of("td3", tmp_path, actor_lr=1e-4, policy_delay=1)
    for transition in transitions(12):
        agent.observe(transition)
    obs = torch.rand(64, OBS) * 2 - 1
    batch = Batch(obs=obs, action=torch.rand(64, ACT), reward=torch.zeros(64), next_obs=obs,
                  terminated=torch.zeros(64))
    critic = copy.deepcopy(agent.critic)
    before = critic.q1(obs, agent.actor(obs)).mean().item()
    agent.critic.load_state_dict(critic.state_dict())
    agent.critic_optimizer = torch.optim.SGD(agent.critic.parameters(), lr=0.0)   # the critic held still
    metrics = agent.update(batch)
    after = critic.q1(obs, agent.actor(obs)).mean().item()
    assert after > before and metrics["losses/actor"].item() == pytest.approx(-before, abs=1e-5)

@pytest.mark.parametrize("delay, actor_updates", [(2, [2, 4, 6]), (3, [3, 6])])


def test_the_actor_is_updated_on_every_policy_delay_th_critic_update(delay, actor_updates, tmp_path):
    """Catches: a delay counted from the wrong update ((u − 1) % d is (u + 1) % d for d = 2, not for 3)."""
    agent = agent_of("td3", tmp_path, policy_delay=delay)
    for transition in transitions(12):
        agent.observe(transition)
    agent.updates = 0
    changed = []
    for update in range(1, 7):
        before = parameters(agent.actor)
        agent.train(1)
        if not same(parameters(agent.actor), before):
            changed.append(update)
    assert changed == actor_updates


def test_the_td3_update_reports_its_loss_value_and_td_error_by_hand(tmp_path):
    """Catches: a metric under another name (episodes.csv's columns) or |target + Q| for the TD error."""
    agent = agent_of("td3", tmp_path)
    batch = Batch(obs=torch.rand(5, OBS), action=torch.rand(5, ACT), reward=torch.arange(5.0),
                  next_obs=torch.rand(5, OBS), terminated=torch.zeros(5))
    torch.manual_seed(1)
    target = agent.critic_target_values(batch).values
    with torch.no_grad():
        q1, q2 = agent.critic(batch.obs, batch.action)
    torch.manual_seed(1)
    metrics = agent.update(batch)
    assert set(metrics) == {"losses/critic", "values/q1", "td/abs_error"}          # update 1 of 2: no actor
    torch.testing.assert_close(metrics["td/abs_error"], (target - q1).abs().mean())
    torch.testing.assert_close(metrics["values/q1"], q1.mean())
    torch.testing.assert_close(metrics["losses/critic"], ((q1 - target) ** 2).mean() + ((q2 - target) ** 2).mean())


def test_the_td3_critic_target_is_r_plus_gamma_min_of_the_twin_targets_at_the_smoothed_action(tmp_path):
    """Catches: the max of the twins, the online critic in the target, or no bootstrap after a truncation."""
    agent = agent_of("td3", tmp_path)
    batch = Batch(obs=torch.rand(5, OBS), action=torch.rand(5, ACT), reward=torch.arange(5.0),
                  next_obs=torch.rand(5, OBS), terminated=torch.tensor([0.0, 1.0, 0.0, 0.0, 0.0]))
    with torch.no_grad():                                          # target critic ≠ critic: train the online one
        for p in agent.critic.parameters():
            p.add_(0.5)
    torch.manual_seed(3)
    target = agent.critic_target_values(batch).values
    torch.manual_seed(3)
    action = agent.target_action(batch.next_obs)
    with torch.no_grad():
        q1, q2 = agent.critic_target(batch.next_obs, action)
    expected = batch.reward + agent.config.gamma * (1 - batch.terminated) * torch.minimum(q1, q2)
    torch.testing.assert_close(target, expected)

@pytest.mark.parametrize("algo", ["td3", "ddpg"])


def test_a_truncation_is_stored_as_not_terminal_and_a_termination_as_terminal(algo, tmp_path):
    """Catches: `terminated or truncated` stored as the termination flag."""
    agent = agent_of(algo, tmp_path)
    for transition in [*transitions(3, truncate_last=True), *transitions(3, terminate_last=True, seed=1)]:
        agent.observe(transition)
    assert agent.buffer.tensors["terminated"][:6].tolist() == [0, 0, 0, 0, 0, 1]


def test_the_thinned_buffer_keeps_truncation_and_termination_apart(tmp_path):
    """Catches the same bug in amtd's thinned store, for a tuple and for its episode's end."""
    agent = agent_of("amtd", tmp_path, intervals=[1])
    for transition in transitions(4, truncate_last=True):
        agent.observe(transition)
    agent.end_episode()
    for transition in transitions(4, terminate_last=True, seed=1):
        agent.observe(transition)
    agent.end_episode()
    rows = agent.buffer.tensors
    assert rows["terminated"][:8].tolist() == [0, 0, 0, 0, 0, 0, 0, 1]
    assert rows["episode_terminated"][:8].tolist() == [0] * 4 + [1] * 4


def test_a_time_limit_reached_by_the_harness_stores_no_termination(tmp_path, monkeypatch):
    """Pendulum never terminates and truncates at 200 steps: nothing in the buffer may say terminated."""
    from suite.run.rundir import RunDir
    from suite.run.runner import build_spec, execute
    from suite.run.spec import RunRequest
    monkeypatch.setattr(RunDir, "drop_agent_workdir", lambda self: None)    # keep the finished run's buffer to read
    spec = build_spec("td3", "Pendulum-v1", 0, "smoke", RunRequest(steps=450,
                      overrides={"actor_hidden": [8], "critic_hidden": [8]}))
    execute(spec, tmp_path)
    stored = np.load(spec.key.directory(tmp_path) / "checkpoint" / "agent" / "replay" / "terminated.npy")
    assert stored.shape[0] == 450 and not stored.any()


def test_sampled_indices_come_only_from_filled_rows():
    """Catches: sampling over the capacity instead of the filled size."""
    buffer = ReplayBuffer.__new__(ReplayBuffer)
    buffer.size, buffer.capacity = 5, 100
    torch.manual_seed(0)
    indices = buffer.sample_indices(2000)
    assert indices.max() < 5 and set(indices.tolist()) == set(range(5))


def test_the_context_classifier_learns_the_sign_of_the_advantage(tmp_path):
    """Catches: the label's sign flipped (y = 1[Q(s,a) < Q(s,μ(s))]) or the classifier never trained."""
    agent = agent_of("amtd", tmp_path, classifier_lr=1e-2)

    class Advantage(torch.nn.Module):
        """Q₁(s, a) = a₀, and μ(s) = 0: the advantage's sign is the sign of a₀."""

        def q1(self, obs, action):
            return action[:, 0]

    class Zero(torch.nn.Module):
        def forward(self, obs):
            return torch.zeros(obs.shape[0], ACT)

    agent.critic, agent.actor = Advantage(), Zero()
    generator = torch.Generator().manual_seed(0)
    for _ in range(300):
        obs, action = torch.rand(64, OBS, generator=generator), torch.rand(64, ACT, generator=generator) * 4 - 2
        agent.train_classifier(Batch(obs=obs, action=action, reward=None, next_obs=None, terminated=None))
    obs, action = torch.rand(500, OBS), torch.rand(500, ACT) * 4 - 2
    predicted = agent.classifier(obs, action).argmax(dim=-1)
    assert (predicted == (action[:, 0] > 0).long()).float().mean() > 0.9


def test_dqn_copies_its_target_network_every_target_update_every_steps_and_only_then(tmp_path):
    """Catches: a target copied every step, never, or on the wrong period."""
    space = gym.spaces.Discrete(3)
    agent = agent_of("dqn", tmp_path, space=space, hidden=[8], learning_starts=1, train_every=1, gradient_steps=1,
                     target_update_every=5, batch_size=2)
    rng = np.random.default_rng(0)
    copied_at = []
    for step in range(1, 16):
        agent.observe(Transition(rng.uniform(-1, 1, OBS).astype(np.float32), int(rng.integers(3)), 1.0,
                                 rng.uniform(-1, 1, OBS).astype(np.float32), False, False))
        if same(parameters(agent.q_target), parameters(agent.q)):
            copied_at.append(step)
    assert copied_at == [5, 10, 15]


def play(agent, count: int, seed: int = 0) -> dict[str, float]:
    """`count` steps of one episode (its last terminal), then the episode's end; returns its metrics."""
    for transition in transitions(count, terminate_last=True, seed=seed):
        agent.observe(transition)
    return agent.end_episode()


def test_the_per_episode_schedule_trains_once_a_batch_is_stored_and_reports_its_updates(tmp_path):
    """Catches: the first update deferred until the buffer holds more than a batch, an episode's metrics
    dropped, or the update count logged under another name. Batches of 4: 3 steps train nothing, the
    4th stored row makes the next episode end take as many updates as its steps."""
    agent = agent_of("td3", tmp_path)
    first = play(agent, 3)
    assert first == {"updates": 0.0} and agent.updates == 0
    second = play(agent, 1, seed=1)                                # the buffer now holds exactly one batch
    assert agent.updates == 1 and second["updates"] == 1.0
    assert {"losses/critic", "values/q1", "td/abs_error"} <= second.keys()
    third = play(agent, 5, seed=2)
    assert agent.updates == third["updates"] == 6.0


def test_the_per_step_schedule_takes_no_extra_updates_at_an_episode_end(tmp_path):
    """Catches: the episode-end burst of the per-episode schedule also taken under per-step (twice the updates)."""
    agent = agent_of("td3", tmp_path, schedule="per-step")
    play(agent, 10)
    assert agent.updates == 10 - 4 + 1                             # one per step from the 4th stored row on


def test_the_checkpoint_names_of_an_off_policy_agent_are_the_ones_stored_runs_hold(tmp_path):
    """Catches: a renamed module or counter: it round-trips in a fresh run, but every checkpoint already on
    disk (a study's, mid-run) could no longer be resumed."""
    state = agent_of("td3", tmp_path).state_dict()
    assert set(state["modules"]) == {"actor", "actor_target", "critic", "critic_target", "actor_optimizer",
                                     "critic_optimizer"}
    assert set(state["counters"]) == {"env_steps", "episode_steps", "updates"}
    assert set(state) == {"modules", "rng", "buffer", "counters"}


def test_a_gradient_above_the_clip_is_scaled_to_its_norm_and_one_below_it_is_left_alone():
    """With plain SGD at rate 1 a step moves the weights by minus the (clipped) gradient: a loss whose gradient
    norm is 5 moves them by exactly 0.5 (`max_grad_norm = 0.5`); one of norm 0.3 by 0.3; 0 means no clip."""
    for scale, clip, moved in ((5.0, 0.5, 0.5), (0.3, 0.5, 0.3), (5.0, 0.0, 5.0)):
        layer = torch.nn.Linear(1, 1, bias=False)
        with torch.no_grad():
            layer.weight.fill_(0.0)
        before = layer.weight.detach().clone()
        gradient_step(torch.optim.SGD(layer.parameters(), lr=1.0), scale * layer(torch.ones(1, 1)).sum(), layer, clip)
        assert (layer.weight - before).norm().item() == pytest.approx(moved)
