"""The baselines' parts that the learning tests only reach from outside, pinned in one process: the
actor-critic's loss and its episode schedule's batches, the metric averaging, the deterministic actor's map
to the action bounds and the optimisers' settings. Each test names the bug it would catch."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from baselines.ac import actor_critic_update
from baselines.common.metrics import mean_metrics
from baselines.common.networks import DeterministicActor, adam
from agents import discrete_agent as agent_of, hand_set, transition

pytestmark = pytest.mark.pinned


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


def test_adam_steps_by_the_learning_rate_it_is_given_in_the_order_of_operations_runs_were_computed_with():
    """Catches: the rate dropped (Adam's default 1e-3 is also the configs' default, so only another rate
    shows it), or another kernel (the for-each or the single-tensor loop): the same update in another order of
    operations, which departs in the last bit within 20 steps, so a run (and a study resumed across the
    change) would no longer compute the numbers it computed before."""
    def steps(make) -> torch.Tensor:
        parameter = torch.nn.Parameter(torch.zeros(1000))
        optimiser, grads = make([parameter]), torch.Generator().manual_seed(1)
        for _ in range(20):
            parameter.grad = torch.randn(1000, generator=grads)
            optimiser.step()
            if _ == 0:          # Adam's first step is lr · g / (|g| + ε): the rate, by hand
                torch.testing.assert_close(parameter.detach(), -0.02 * parameter.grad / (parameter.grad.abs() + 1e-8))
        return parameter.detach()
    ours = steps(lambda params: adam(params, 0.02))
    assert torch.equal(ours, steps(lambda params: torch.optim.Adam(params, lr=0.02, fused=True)))
    assert not torch.equal(ours, steps(lambda params: torch.optim.Adam(params, lr=0.02, foreach=True)))


def test_ddpg_regresses_on_its_target_networks_one_step_value_and_steps_the_actor_up_its_critic(tmp_path):
    """Catches: the online networks in DDPG's target, the actor loss's sign, targets not moved by τ, or a
    metric under another name."""
    import copy

    from baselines.common.batch import Batch
    from agents import OBS as OBS_C, continuous_agent
    agent = continuous_agent("ddpg", tmp_path, gamma=0.5, actor_lr=1e-4)
    with torch.no_grad():                                          # online ≠ target networks
        for p in [*agent.critic.parameters(), *agent.actor.parameters()]:
            p.add_(0.2)
    batch = Batch(obs=torch.rand(6, OBS_C), action=torch.rand(6, 2), reward=torch.arange(6.0),
                  next_obs=torch.rand(6, OBS_C), terminated=torch.tensor([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]))
    critic_target, actor_target = copy.deepcopy(agent.critic_target), copy.deepcopy(agent.actor_target)
    actor_before = copy.deepcopy(agent.actor)
    with torch.no_grad():
        target = batch.reward + 0.5 * (1 - batch.terminated) * critic_target(batch.next_obs,
                                                                              actor_target(batch.next_obs)).squeeze(-1)
        q = agent.critic(batch.obs, batch.action).squeeze(-1)
    metrics = agent.update(batch)
    assert set(metrics) == {"losses/critic", "losses/actor", "values/q", "td/abs_error"}
    torch.testing.assert_close(metrics["losses/critic"], F.mse_loss(q, target))
    torch.testing.assert_close(metrics["td/abs_error"], (target - q).abs().mean())
    torch.testing.assert_close(metrics["values/q"], q.mean())
    with torch.no_grad():                                          # the critic's step comes first
        before = agent.critic(batch.obs, actor_before(batch.obs)).mean()
        after = agent.critic(batch.obs, agent.actor(batch.obs)).mean()
    torch.testing.assert_close(metrics["losses/actor"], -before)      # −Q(s, μ(s)), whatever Q's sign
    assert float(after) > float(before)                              # the actor's step raised Q(s, μ(s))
    for moved, before, online in ((agent.critic_target, critic_target, agent.critic),
                                  (agent.actor_target, actor_target, agent.actor)):
        for p, b, o in zip(moved.parameters(), before.parameters(), online.parameters()):
            torch.testing.assert_close(p, (1 - agent.config.tau) * b + agent.config.tau * o)


def reinforce_agent(tmp_path, **overrides):
    from agents import discrete_agent
    return discrete_agent("reinforce", tmp_path, **overrides)


def test_reinforce_steps_on_minus_log_pi_times_the_standardised_return_minus_its_baseline(tmp_path):
    """Catches: returns-to-go discounted wrongly, the baseline not subtracted or not trained on the returns,
    the standardisation dropped, or the entropy bonus's sign. Rewards 1, 0, 2 with γ = 0.5: G = 1.5, 1, 2."""
    import copy
    agent = reinforce_agent(tmp_path, gamma=0.5, entropy_coef=0.1)
    policy, value = copy.deepcopy(agent.policy), copy.deepcopy(agent.value)
    steps = [transition(t, terminated=t == 2) for t in range(3)]
    rewards = [1.0, 0.0, 2.0]
    for step, reward in zip(steps, rewards):
        agent.observe(step.__class__(step.obs, step.action, reward, step.next_obs, step.terminated, step.truncated))
    obs = torch.as_tensor(np.stack([s.obs for s in steps]))
    actions = torch.tensor([s.action for s in steps])
    returns = torch.tensor([1.5, 1.0, 2.0])
    with torch.no_grad():
        v = value(obs)
        advantage = returns - v
        advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        distribution = policy.distribution(obs)
        expected_policy = -(distribution.log_prob(actions) * advantage).mean() - 0.1 * distribution.entropy().mean()
    metrics = agent.end_episode()
    assert metrics["losses/value"] == pytest.approx(float(F.mse_loss(v, returns)), rel=1e-5)
    assert metrics["losses/policy"] == pytest.approx(float(expected_policy), rel=1e-5)
    assert metrics["policy/entropy"] == pytest.approx(float(distribution.entropy().mean()), rel=1e-5)
    assert len(agent.episode) == 0                                  # the next episode starts empty


def test_reinforce_without_a_baseline_uses_the_returns_and_trains_no_value(tmp_path):
    """Catches: the baseline switch ignored."""
    import copy
    agent = reinforce_agent(tmp_path, baseline=False, normalize_advantages=False)
    value = copy.deepcopy(agent.value)
    for t in range(3):
        agent.observe(transition(t, terminated=t == 2))
    metrics = agent.end_episode()
    assert "losses/value" not in metrics
    assert all(torch.equal(a, b) for a, b in zip(value.parameters(), agent.value.parameters()))


def test_dqn_regresses_its_q_of_the_taken_action_on_the_target_networks_max(tmp_path):
    """Catches: the online network in the target, the max replaced, the taken action's Q not the one
    regressed, or a metric under another name."""
    from baselines.common.batch import Batch
    from agents import discrete_agent
    agent = discrete_agent("dqn", tmp_path, gamma=0.5)
    with torch.no_grad():
        for p in agent.q.parameters():
            p.add_(0.3)                                            # online ≠ target
    batch = Batch(obs=torch.rand(5, 4), action=torch.tensor([0, 1, 2, 1, 0]), reward=torch.arange(5.0),
                  next_obs=torch.rand(5, 4), terminated=torch.tensor([0.0, 0.0, 1.0, 0.0, 0.0]))
    with torch.no_grad():
        target = batch.reward + 0.5 * (1 - batch.terminated) * agent.q_target(batch.next_obs).max(dim=1).values
        q = agent.q(batch.obs)[torch.arange(5), batch.action]
    metrics = agent.update(batch)
    assert set(metrics) == {"losses/td", "values/q"}
    torch.testing.assert_close(metrics["losses/td"], F.smooth_l1_loss(q, target))
    torch.testing.assert_close(metrics["values/q"], q.mean())


def discrete(algo, tmp_path, **overrides):
    from agents import discrete_agent
    return discrete_agent(algo, tmp_path, **overrides)


@pytest.mark.parametrize("algo, module", [("ac", "actor"), ("reinforce", "policy"), ("dqn", "q")])
def test_a_policy_file_names_its_module_as_the_stored_runs_do(algo, module, tmp_path):
    """Catches: a renamed policy module: its own policy.pt would load, the committed runs' would not."""
    from suite.run.policy import policy_state
    keys = policy_state(discrete(algo, tmp_path)).keys()
    assert keys and all(key.startswith(f"{module}.") for key in keys)


@pytest.mark.parametrize("algo", ["ac", "reinforce"])
def test_a_softmax_agent_samples_when_exploring_and_takes_its_mode_otherwise(algo, tmp_path):
    """Catches: the explore flag dropped (training on the greedy action: no exploration at all)."""
    agent = discrete(algo, tmp_path)
    obs = np.eye(4, dtype=np.float32)[0]
    assert len({agent.act(obs, explore=True) for _ in range(200)}) > 1
    assert len({agent.act(obs, explore=False) for _ in range(20)}) == 1


def test_dqn_explores_from_its_own_seed_only_when_asked_and_logs_its_epsilon(tmp_path):
    """Catches: an unseeded exploration RNG, ε-greedy acting during evaluation, a step counted twice, the
    logged ε under another name, or an update before learning_starts or off the train_every beat."""
    from baselines.dqn import epsilon_at
    twins = [discrete("dqn", tmp_path / name, learning_starts=6, train_every=4, batch_size=2) for name in "ab"]
    obs = np.eye(4, dtype=np.float32)[1]
    draws = [[agent.act(obs, explore=True) for _ in range(30)] for agent in twins]
    assert draws[0] == draws[1] and len(set(draws[0])) > 1            # ε = 1 at step 0, the same seed
    greedy = int(twins[0].q(torch.as_tensor(obs)).argmax())
    assert {twins[0].act(obs, explore=False) for _ in range(30)} == {greedy}
    agent = twins[0]
    trained = []
    for t in range(13):
        agent.observe(transition(t))
        trained.append(len(agent.pending))
    assert agent.env_steps == 13
    assert [t + 1 for t, (was, now) in enumerate(zip([0, *trained], trained)) if now > was] == [8, 12]  # ≥ 6, every 4th
    metrics = agent.end_episode()
    assert metrics["explore/epsilon"] == epsilon_at(13, agent.config)
    assert {"losses/td", "values/q"} <= metrics.keys()                 # the episode's updates, averaged


def test_off_policy_metrics_are_the_mean_of_the_updates_that_report_them(tmp_path):
    """Catches: a metric summed, subtracted or counted wrongly over an episode's updates."""
    from agents import continuous_agent
    agent = continuous_agent("td3", tmp_path)
    values = iter([{"a": torch.tensor(1.0), "b": torch.tensor(4.0)}, {"a": torch.tensor(2.0)},
                   {"a": torch.tensor(6.0), "b": torch.tensor(8.0)}])
    agent.sample_batch = lambda: None
    agent.update = lambda batch: next(values)
    averaged = agent.train(3)
    assert {name: float(value) for name, value in averaged.items()} == {"a": 3.0, "b": 6.0}
    assert agent.updates == 3


def test_reinforce_standardises_advantages_only_when_asked_and_only_over_two_or_more_steps(tmp_path):
    """Catches: the standardisation applied when switched off, or to a one-step episode (the std of one
    value is NaN) or skipped for a two-step one."""
    import copy
    for normalize, steps in ((False, 3), (True, 1), (True, 2)):
        agent = reinforce_agent(tmp_path / f"{normalize}-{steps}", gamma=1.0, baseline=False,
                                normalize_advantages=normalize)
        policy = copy.deepcopy(agent.policy)
        episode = [transition(t, terminated=t == steps - 1) for t in range(steps)]
        for step in episode:
            agent.observe(step)
        obs = torch.as_tensor(np.stack([s.obs for s in episode]))
        returns = torch.tensor([0.5 * (steps - t) for t in range(steps)])
        advantage = (returns - returns.mean()) / (returns.std() + 1e-8) if normalize and steps > 1 else returns
        with torch.no_grad():
            expected = -(policy.distribution(obs).log_prob(torch.tensor([s.action for s in episode]))
                         * advantage).mean()
        assert agent.end_episode()["losses/policy"] == pytest.approx(float(expected), rel=1e-5)
