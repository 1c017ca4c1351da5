"""The batched per-sample gradient norms equal a loop of single-sample backward passes."""

import torch

from algorithms.policy_norms import deterministic_policy_gradient_sqnorm, gaussian_log_prob_sqnorm
from baselines.common.networks import Critic, DeterministicActor


def loop_of_single_backward_passes(actor, per_sample_objective, n):
    norms = []
    for i in range(n):
        actor.zero_grad()
        per_sample_objective(i).backward()
        norms.append(sum(p.grad.square().sum() for p in actor.parameters()))
    return torch.stack(norms)


def test_gaussian_log_prob_norm_matches_single_sample_gradients():
    torch.manual_seed(0)
    actor = DeterministicActor(5, 3, (16, 8), low=[-2.0] * 3, high=[2.0] * 3).double()
    obs, noise = torch.randn(7, 5, dtype=torch.float64), torch.randn(7, 3, dtype=torch.float64)
    sigma = torch.tensor([0.2, 0.1, 0.3], dtype=torch.float64)
    with torch.no_grad():
        actions = actor(obs) + noise          # the drawn action, before any clipping

    def log_prob(i):
        mu = actor(obs[i:i + 1])
        return (-(actions[i:i + 1] - mu).square() / (2 * sigma.square())).sum()

    expected = loop_of_single_backward_passes(actor, log_prob, 7)
    torch.testing.assert_close(gaussian_log_prob_sqnorm(actor, obs, noise, sigma), expected)


def test_dpg_norm_matches_single_sample_gradients():
    torch.manual_seed(1)
    actor = DeterministicActor(4, 2, (12,), low=[-1.0] * 2, high=[1.0] * 2).double()
    critic = Critic(4, 2, (10,)).double()
    obs = torch.randn(6, 4, dtype=torch.float64)
    q1 = lambda s, a: critic(s, a).squeeze(-1)
    expected = loop_of_single_backward_passes(actor, lambda i: q1(obs[i:i + 1], actor(obs[i:i + 1])).sum(), 6)
    torch.testing.assert_close(deterministic_policy_gradient_sqnorm(actor, q1, obs), expected)
