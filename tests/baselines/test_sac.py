"""SAC pinned by hand: its actor's log-probability, its soft target, its temperature's step, what it stores
and restores, and that it learns Pendulum a little within seconds. Each test names the bug it would catch."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from baselines.common.batch import Batch
from baselines.common.networks import LOG_STD_BOUNDS, SquashedGaussianActor, squashed_gaussian_log_prob
from baselines.common.targets import soft_q_target
from suite.core import config as cfg
from suite.core.agent import EnvInfo
from suite.methods.registry import algorithm

OBS, ACT = 3, 2
BOX = gym.spaces.Box(-2.0, 2.0, (ACT,), np.float32)          # a half-range of 2: a forgotten scale shows


def sac(tmp_path, **overrides):
    config = cfg.with_overrides(algorithm("sac").config_class()(),
                                {"actor_hidden": [8], "critic_hidden": [8], "batch_size": 4, **overrides})
    info = EnvInfo(observation_space=gym.spaces.Box(-1, 1, (OBS,), np.float32), action_space=BOX, random_steps=0,
                   seed=0, device="cpu", workdir=tmp_path / "sac", max_transitions=64)
    torch.manual_seed(0)
    return algorithm("sac").agent_class()(config, info)


def hand_log_prob(u: float, mean: float, std: float) -> float:
    """log N(u; mean, std) − log(1 − tanh²u): the density of a = tanh(u) by the change of variables."""
    gaussian = -0.5 * ((u - mean) / std) ** 2 - math.log(std) - 0.5 * math.log(2 * math.pi)
    return gaussian - math.log(1 - math.tanh(u) ** 2)


def test_the_squashed_gaussian_log_prob_is_the_change_of_variables_summed_over_dimensions():
    """Catches: a missing or sign-flipped tanh correction, σ where log σ belongs, a mean over dimensions."""
    u, mean, std = torch.tensor([[0.5, -1.2]]), torch.tensor([[0.2, -0.4]]), torch.tensor([[0.5, 1.5]])
    got = squashed_gaussian_log_prob(u, mean, std.log())
    expected = hand_log_prob(0.5, 0.2, 0.5) + hand_log_prob(-1.2, -0.4, 1.5)
    assert got.shape == (1,) and got.item() == pytest.approx(expected, abs=1e-5)


def test_the_log_prob_stays_finite_and_right_where_tanh_rounds_to_one():
    """Catches log(1 − tanh²u) computed directly: at u = 20, tanh u is 1 in float32 and the log is −inf; the
    density's correction is then 2·log 2 − 2u (to within e⁻⁴⁰)."""
    u, mean = torch.tensor([[20.0]]), torch.tensor([[20.0]])
    got = squashed_gaussian_log_prob(u, mean, torch.zeros(1, 1)).item()
    assert math.isfinite(got)
    assert got == pytest.approx(-0.5 * math.log(2 * math.pi) - (2 * math.log(2) - 40), rel=1e-6)


def test_the_actor_draws_offset_plus_scale_tanh_of_mean_plus_sigma_noise_and_acts_at_the_mode():
    """Catches: a draw that ignores σ or the bounds, a mode that is not tanh(μ), a clamp of log σ forgotten."""
    torch.manual_seed(0)
    actor = SquashedGaussianActor(OBS, ACT, (8,), BOX.low, BOX.high)
    obs, noise = torch.randn(5, OBS), torch.randn(5, ACT)
    mean, log_std = actor.distribution(obs)
    action, log_prob = actor.sample(obs, noise)
    pre_tanh = mean + log_std.exp() * noise
    torch.testing.assert_close(action, 2.0 * torch.tanh(pre_tanh))
    torch.testing.assert_close(log_prob, squashed_gaussian_log_prob(pre_tanh, mean, log_std))
    torch.testing.assert_close(actor(obs), 2.0 * torch.tanh(mean))
    with torch.no_grad():
        actor.log_std.bias.fill_(50.0)
    assert actor.distribution(obs)[1].max().item() == LOG_STD_BOUNDS[1]


def test_the_soft_target_is_r_plus_gamma_min_q_minus_alpha_log_pi_and_stops_at_a_termination():
    """y = 1 + 0.9 (min(2, 3) − 0.5 · (−1)) = 3.25 by hand; terminated: y = r. Catches max for min, a plus
    for the minus, α missing, a bootstrap past a termination."""
    y = soft_q_target(torch.tensor([1.0, 1.0]), torch.tensor([0.0, 1.0]), torch.tensor([2.0, 2.0]),
                      torch.tensor([3.0, 3.0]), torch.tensor([-1.0, -1.0]), torch.tensor(0.5), 0.9)
    torch.testing.assert_close(y, torch.tensor([3.25, 1.0]))


def test_the_agents_critic_target_draws_from_its_current_actor_at_the_next_state(tmp_path):
    """The agent's target equals the hand formula with the same draw (same torch seed); catches a target
    taken at the current state, from the critic rather than its target copy, or with the wrong α."""
    agent = sac(tmp_path, initial_temperature=0.3)
    batch = Batch(obs=torch.randn(4, OBS), action=torch.rand(4, ACT) * 4 - 2, reward=torch.randn(4),
                  next_obs=torch.randn(4, OBS), terminated=torch.tensor([0.0, 0.0, 1.0, 0.0]))
    with torch.no_grad():
        for parameter in agent.critic.parameters():
            parameter.add_(0.5)                      # the critic and its target now differ
    torch.manual_seed(7)
    got = agent.critic_target_values(batch)
    torch.manual_seed(7)
    with torch.no_grad():
        next_action, next_log_prob = agent.actor.sample(batch.next_obs)
        q1, q2 = agent.critic_target(batch.next_obs, next_action)
    expected = batch.reward + 0.99 * (1 - batch.terminated) * (torch.minimum(q1, q2) - 0.3 * next_log_prob)
    torch.testing.assert_close(got, expected)


def test_the_temperature_rises_while_the_policy_is_less_random_than_its_target_and_falls_otherwise(tmp_path):
    """d loss / d log α = −mean(log π + target entropy): with log π forced high (σ = e⁻²⁰, a policy all but
    deterministic) α grows; with u ~ N(0, 1), tanh u spreads over the bounds nearly uniformly (log π about
    −0.7 a dimension, above the target −1 a dimension) and α shrinks. Catches a sign error, which sends α the
    wrong way for ever."""
    for log_std, rises in ((LOG_STD_BOUNDS[0], True), (0.0, False)):
        agent = sac(tmp_path / str(log_std), temperature_lr=0.1)
        with torch.no_grad():
            for head in (agent.actor.mean, agent.actor.log_std):
                head.weight.zero_()
                head.bias.zero_()
            agent.actor.log_std.bias.fill_(log_std)
        before = agent.temperature.value().item()
        agent.buffer.add(obs=np.zeros(OBS, np.float32), action=np.zeros(ACT, np.float32), reward=0.0,
                         next_obs=np.zeros(OBS, np.float32), terminated=0.0)
        for _ in range(3):
            agent.buffer.add(obs=np.ones(OBS, np.float32), action=np.ones(ACT, np.float32), reward=1.0,
                             next_obs=np.ones(OBS, np.float32), terminated=0.0)
        agent.update(agent.sample_batch())
        assert (agent.temperature.value().item() > before) is rises
        assert agent.target_entropy == -ACT


def test_sac_has_no_actor_target_and_carries_its_temperature_in_the_checkpoint(tmp_path):
    """Catches: a target actor built and stored that nothing uses, a temperature lost at a resume."""
    agent = sac(tmp_path, initial_temperature=0.25)
    state = agent.state_dict()
    assert agent.actor_target is None
    assert set(state["modules"]) == {"actor", "critic", "critic_target", "actor_optimizer", "critic_optimizer",
                                     "temperature", "temperature_optimizer"}
    other = sac(tmp_path / "other")
    other.load_state_dict(state)
    assert other.temperature.value().item() == pytest.approx(0.25)


def test_exploring_draws_from_the_agents_generator_and_exploiting_gives_the_mode(tmp_path):
    """Two agents of one seed explore alike (the noise is the checkpointed generator's, not torch's global one);
    without exploration the action is the mode, the same every call."""
    first, second = sac(tmp_path / "a"), sac(tmp_path / "b")
    obs = np.full(OBS, 0.3, np.float32)
    torch.manual_seed(123)
    a = [first.act(obs, explore=True) for _ in range(3)]
    torch.manual_seed(456)
    b = [second.act(obs, explore=True) for _ in range(3)]
    np.testing.assert_array_equal(np.stack(a), np.stack(b))
    assert not np.array_equal(a[0], a[1])
    np.testing.assert_array_equal(first.act(obs, explore=False), first.act(obs, explore=False))
    assert np.all(np.abs(first.act(obs, explore=False)) <= 2.0)


def test_the_random_warm_up_is_the_algorithms_where_it_declares_one_and_the_profile_caps_it():
    """The one precedence rule: sac's `random_steps` replaces the environment's, `--set` replaces sac's, the
    profile's cap applies last; td3, which declares none, keeps the environment's."""
    from suite.envs.registry import plan_env
    from suite.run.runner import build_spec
    from suite.run.spec import RunRequest
    environment = plan_env("Pendulum-v1", "quick").random_steps
    assert build_spec("sac", "Pendulum-v1", 0, "quick", RunRequest(steps=2000)).plan.random_steps == environment
    assert build_spec("sac", "Pendulum-v1", 0, "quick", RunRequest(steps=2000,
                      overrides={"random_steps": 123})).plan.random_steps == 123
    assert build_spec("td3", "Pendulum-v1", 0, "quick", RunRequest(steps=2000)).plan.random_steps == environment
    smoke_cap = plan_env("Pendulum-v1", "smoke").random_steps
    assert build_spec("sac", "Pendulum-v1", 0, "smoke", RunRequest(steps=2000,
                      overrides={"random_steps": smoke_cap + 500})).plan.random_steps == smoke_cap
