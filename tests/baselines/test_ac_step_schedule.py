"""The actor-critic's per-step schedule (the paper's vanilla actor-critic): the TD(0) target and advantage
by hand, which networks change at each step, the target critic's τ, and active-ac's per-interval update."""

import pytest
import torch

from agents import constant, discrete_agent as agent_of, hand_set, transition


def snapshot(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def changed(before: list[torch.Tensor], module: torch.nn.Module) -> bool:
    return any(not torch.equal(a, b) for a, b in zip(before, module.parameters()))


def test_the_td0_target_and_advantage_by_hand(tmp_path):
    agent = agent_of("ac", tmp_path, gamma=0.9)
    batch = hand_set(agent)
    # r + γ V'(s') − V(s): 0.5 + 0.9 · 1 − 2 = −0.6; after a termination 0.5 − 2 = −1.5 (V' is the target critic)
    torch.testing.assert_close(agent.nets.td_target(batch, 0.9), torch.tensor([1.4, 0.5]))
    torch.testing.assert_close(agent.nets.td_error(batch, 0.9), torch.tensor([-0.6, -1.5]))


def test_the_step_schedule_updates_actor_critic_and_target_by_tau_at_every_step(tmp_path):
    agent = agent_of("ac", tmp_path, schedule="step", tau=0.25)
    for t in range(3):
        actor, critic, target = (snapshot(m) for m in (agent.nets.actor, agent.nets.critic, agent.nets.critic_target))
        agent.observe(transition(t))
        assert changed(actor, agent.nets.actor) and changed(critic, agent.nets.critic)
        for old, new, online in zip(target, agent.nets.critic_target.parameters(), agent.nets.critic.parameters()):
            torch.testing.assert_close(new, 0.75 * old + 0.25 * online)
    metrics = agent.end_episode()
    assert set(metrics) >= {"losses/critic", "losses/actor", "td/abs_error"}


def test_the_step_updates_descend_the_critic_toward_the_td_target_and_the_actor_along_delta(tmp_path):
    agent = agent_of("ac", tmp_path, schedule="step", gamma=0.9, critic_lr=1e-2, actor_lr=1e-2)
    constant(agent.nets.critic, 2.0)
    constant(agent.nets.critic_target, 1.0)
    step = transition(0)
    obs = torch.as_tensor(step.obs).unsqueeze(0)
    with torch.no_grad():
        before_value = float(agent.nets.critic(obs))
        before_probability = float(agent.nets.actor.distribution(obs).probs[0, step.action])
    agent.observe(step)                          # δ = 0.5 + 0.9 · 1 − 2 = −0.6 < 0
    with torch.no_grad():
        assert float(agent.nets.critic(obs)) < before_value                 # V(s) moves down toward 1.4
        assert float(agent.nets.actor.distribution(obs).probs[0, step.action]) < before_probability


def test_the_episode_schedule_learns_nothing_until_the_episode_ends(tmp_path):
    agent = agent_of("ac", tmp_path, schedule="episode")
    actor = snapshot(agent.nets.actor)
    for t in range(5):
        agent.observe(transition(t))
    assert not changed(actor, agent.nets.actor)
    agent.end_episode()
    assert changed(actor, agent.nets.actor)

@pytest.mark.parametrize("updates, steps_per_interval", [("selected", 1), ("steps", 4)])


def test_active_ac_on_the_step_schedule_learns_once_per_interval_from_its_kept_step(updates, steps_per_interval,
                                                                                     tmp_path):
    agent = agent_of("active-ac", tmp_path, schedule="step", intervals=[4], updates=updates)
    actor = snapshot(agent.nets.actor)
    for t in range(3):
        agent.observe(transition(t))
    assert not changed(actor, agent.nets.actor) and not agent.pending      # the interval is not over
    agent.observe(transition(3))
    assert changed(actor, agent.nets.actor) and len(agent.pending["losses/critic"]) == steps_per_interval
    for t in range(4, 6):                                                   # a last interval of 2 steps
        agent.observe(transition(t, terminated=t == 5))
    metrics = agent.end_episode()
    assert metrics["selection/kept"] == 2 and metrics["selection/interval"] == 4
    assert agent.interval is None


def test_active_ac_with_k_1_on_the_step_schedule_is_ac_number_for_number(tmp_path):
    plain = agent_of("ac", tmp_path / "ac", schedule="step")
    active = agent_of("active-ac", tmp_path / "active", schedule="step", intervals=[1])
    for t in range(12):
        plain.observe(transition(t, terminated=t == 11))
        active.observe(transition(t, terminated=t == 11))
    plain.end_episode()
    active.end_episode()
    for a, b in zip(plain.nets.parameters(), active.nets.parameters()):
        assert torch.equal(a, b)


def test_active_ac_selects_by_the_same_delta_that_trains(tmp_path):
    agent = agent_of("active-ac", tmp_path, gamma=0.9)
    td_term, _ = agent.selection_terms(hand_set(agent))
    torch.testing.assert_close(td_term, torch.tensor([0.36, 2.25]))        # δ² of (−0.6, −1.5), V' the target


def test_the_rmsprop_setting_gives_both_networks_a2cs_rmsprop(tmp_path):
    """RMSprop with α = 0.99 and ε = 1e-5 (A2C's, no momentum) at each network's own learning rate."""
    agent = agent_of("ac", tmp_path, optimizer="rmsprop", actor_lr=1e-3, critic_lr=1e-2)
    for optimizer, lr in ((agent.actor_optimizer, 1e-3), (agent.critic_optimizer, 1e-2)):
        group = optimizer.param_groups[0]
        assert isinstance(optimizer, torch.optim.RMSprop)
        assert (group["lr"], group["alpha"], group["eps"], group["momentum"]) == (lr, 0.99, 1e-5, 0)
    assert isinstance(agent_of("ac", tmp_path, optimizer="adam").actor_optimizer, torch.optim.Adam)
