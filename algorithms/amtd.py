"""Active multi-step TD (`amtd`): TD3 that keeps one step per interval of K (Algorithm 1) and learns
from the adaptive multi-step target with context switches (Algorithm 2).

What changes against TD3, and only that: at each episode end the episode's steps are scored with the
current networks, the best of each interval is kept as a thinned trajectory, and the critics regress
on R_avg over l lookahead backups instead of the one-step target; a context classifier f(s, a),
trained on the sign of the advantage, switches backups off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F

from algorithms.adaptive_target import adaptive_target, multi_step_backups
from algorithms.policy_norms import deterministic_policy_gradient_sqnorm, gaussian_log_prob_sqnorm
from algorithms.selection import SelectionConfig, SelectsSteps
from algorithms.thinned_replay import SequenceBatch, Sequences, ThinnedReplay
from algorithms.thinning import gaps_and_accumulated_rewards
from baselines.common.batch import Batch
from baselines.common.episode import EpisodeBuffer
from baselines.common.networks import Critic, adam, gradient_step
from baselines.common.replay import replay_capacity
from baselines.common.targets import clipped_double_q_target
from baselines.td3 import TD3, Target, TD3Config
from suite.core.agent import Transition
from suite.core.config import param
from suite.core.errors import UsageError


@dataclass(frozen=True)
class AMTDConfig(TD3Config, SelectionConfig):
    lookahead: int = param(3, "number l of backups averaged in the target (paper: 3; 1 = selection only)", low=1)
    policy_term: Literal["gaussian", "dpg"] = param(
        "gaussian", "gaussian: ‖∇θ log π(a|s)‖² of the exploration Gaussian; dpg: ‖∇θ Q₁(s, μ(s))‖²")
    context: Literal["on", "off"] = param("on", "on: backups switched by the classifier; off: b ≡ 1 (eq:tdaverage)")
    updates: Literal["steps", "selected"] = param(
        "steps", "updates per episode: steps = the episode's environment steps; selected = one per kept step")
    classifier_lr: float = param(1e-3, "Adam learning rate of the context classifier", low=0, low_open=True)

    def check(self) -> None:
        super().check()
        if self.policy_term == "gaussian" and self.exploration_noise == 0:
            raise UsageError("policy_term=gaussian needs exploration_noise > 0 (log π of a Gaussian of zero width "
                             "is undefined); use policy_term=dpg, or score_terms=td")
        if self.schedule != "per-episode":
            raise UsageError("amtd selects its samples at each episode end, so schedule must be per-episode "
                             f"(got schedule={self.schedule!r})")

    def steps_before_learning(self) -> int:
        """A minibatch of kept steps: one step of each interval of K is stored, K at least min(intervals)."""
        return self.batch_size * min(self.intervals)


class AMTD(SelectsSteps, TD3):
    Config = AMTDConfig
    FIGURE_COLUMNS = {"context": r"context/b\d+_on", "target": "target/adaptive_minus_one_step"}
    """The episodes.csv columns of its own figures: the fraction of sampled backups b_j switched on (j ≥ 2),
    and the batch mean of (adaptive target − one-step target) that the factorial reads."""

    def __init__(self, config: AMTDConfig, info):
        super().__init__(config, info)
        self.episode = EpisodeBuffer()
        self.episode_noise: list[np.ndarray] = []
        self.episode_warm_up: list[bool] = []
        self.init_selection(config, info.seed)
        self.uses_classifier = config.context == "on" and config.lookahead > 1
        if self.uses_classifier:
            self.classifier = Critic(self.obs_dim, self.act_dim, config.critic_hidden, out_dim=2).to(self.device)
            self.classifier_optimizer = adam(self.classifier.parameters(), config.classifier_lr)
        self.exploration_sigma = self.config.exploration_noise * self.action_scale

    def build_buffer(self) -> ThinnedReplay:
        return ThinnedReplay(self.info.workdir / "replay", replay_capacity(self.config.buffer_size, self.info.max_transitions),
                             self.obs_dim, self.act_dim)

    # -- Algorithm 1: selection at the episode's end ------------------------------------------
    def store(self, transition: Transition) -> None:
        self.episode.add(transition)
        # The noise actually drawn for this step (before clipping to the bounds); none during the warm-up,
        # whose uniform actions the Gaussian did not generate (method.md §5).
        warm_up = self.env_steps < self.info.random_steps
        self.episode_warm_up.append(warm_up)
        self.episode_noise.append(np.zeros(self.act_dim, np.float32) if warm_up else self.last_exploration)

    def selection_terms(self, episode: Batch, noise: torch.Tensor,
                        warm_up: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """δ_t² and the policy term for every step of the episode, in one batched pass (current networks).
        Warm-up steps have no policy term: ∇θ log π = 0 for the uniform behaviour policy."""
        with torch.no_grad():
            q = self.critic.q1(episode.obs, episode.action)
            next_q = self.critic.q1(episode.next_obs, self.actor(episode.next_obs))
            td_error = episode.reward + self.config.gamma * (1.0 - episode.terminated) * next_q - q
        if self.config.policy_term == "gaussian":
            policy_term = gaussian_log_prob_sqnorm(self.actor, episode.obs, noise, self.exploration_sigma)
        else:
            policy_term = deterministic_policy_gradient_sqnorm(self.actor, self.critic.q1, episode.obs)
        return td_error.square(), torch.where(warm_up, 0.0, policy_term.detach())

    def end_episode(self) -> dict[str, float]:
        episode = self.episode.tensors(self.device)
        noise = torch.as_tensor(np.stack(self.episode_noise), device=self.device)
        warm_up = torch.as_tensor(self.episode_warm_up, device=self.device)
        self.episode.clear()
        self.episode_noise.clear()
        self.episode_warm_up.clear()
        choice = self.select_steps(episode.size, lambda: self.selection_terms(episode, noise, warm_up))
        gaps, accumulated = gaps_and_accumulated_rewards(episode.reward, choice.selected, self.config.gamma)
        ended_terminated = float(episode.terminated[-1])
        for n, t in enumerate(choice.selected.tolist()):
            self.buffer.add(obs=episode.obs[t], action=episode.action[t], reward=episode.reward[t],
                            next_obs=episode.next_obs[t], terminated=episode.terminated[t],
                            accumulated=accumulated[n], gap=gaps[n], episode=self.active_selection.episodes_seen,
                            episode_terminated=ended_terminated)
        steps = self.take_episode_steps()
        updates = steps if self.config.updates == "steps" else choice.selected.shape[0]
        return {**self.learn_at_episode_end(updates), **choice.diagnostics}

    # -- Algorithm 2: the adaptive multi-step target -------------------------------------------
    def sample_batch(self) -> SequenceBatch:
        return self.buffer.sample_sequences(self.config.batch_size, self.config.lookahead, self.device)

    def critic_target_values(self, batch: SequenceBatch) -> Target:
        lookahead = self.config.lookahead
        if lookahead == 1:
            return super().critic_target_values(batch)
        with torch.no_grad():
            size, seq = batch.reward.shape[0], batch.seq
            # One pass of the target actor and twin target critics over every state bootstrapped from:
            # s_{tᵢ+1} for R⁽¹⁾ and s_{t_{i+1}} … s_{t_{i+l−1}} for R⁽²⁾ … R⁽ˡ⁾.
            states = torch.cat([batch.next_obs, seq.obs[:, 1:].transpose(0, 1).reshape(-1, self.obs_dim)])
            next_q1, next_q2 = self.critic_target(states, self.target_action(states))
            one_step = clipped_double_q_target(batch.reward, batch.terminated, next_q1[:size], next_q2[:size],
                                               self.config.gamma)
            mean_q = ((next_q1[size:] + next_q2[size:]) / 2).view(lookahead - 1, size).transpose(0, 1)
            # Column c is backup j = c + 2: it sums segments i..i+c and bootstraps from tuple i+c+1.
            valid = seq.valid                           # tuple i+m is stored and in tuple i's episode
            segments_exist, bootstrap_exists = valid[:, :-1], valid[:, 1:]
            # Past the episode's end: after a termination every higher backup is the full return (the n-step
            # convention, method.md §5); after a truncation it would need s_T and is unavailable.
            terminal = ~bootstrap_exists & (seq.episode_terminated[:, :1] > 0)
            available = bootstrap_exists | terminal
            backups = multi_step_backups(torch.where(segments_exist, seq.accumulated[:, :-1], 0.0),
                                         torch.where(segments_exist, seq.gap[:, :-1], 0),
                                         torch.where(bootstrap_exists, mean_q, torch.zeros_like(mean_q)),
                                         terminal.to(mean_q.dtype), self.config.gamma)
            switches = self.context_switches(seq, bootstrap_exists)
            backup_on = (available & switches).to(mean_q.dtype).mean(dim=0)
            target = adaptive_target(one_step, backups, available, switches)
            # how far the multi-step target moves the critics' regression from TD3's: a diagnostic only
            return Target(target, {**{f"context/b{j}_on": fraction for j, fraction in enumerate(backup_on, start=2)},
                                   "target/adaptive_minus_one_step": (target - one_step).mean()})

    def context_switches(self, seq: Sequences, bootstrap_exists: torch.Tensor) -> torch.Tensor:
        """b_j = [f(s_{tᵢ}, a_{tᵢ}) == f(s_{t_{i+j−1}}, a_{t_{i+j−1}})]; 1 where the context is off or the
        episode has ended before tuple i+j−1."""
        if not self.uses_classifier:
            return torch.ones_like(bootstrap_exists)
        size, lookahead = bootstrap_exists.shape[0], self.config.lookahead
        obs = seq.obs.transpose(0, 1).reshape(-1, self.obs_dim)
        actions = seq.action.transpose(0, 1).reshape(-1, self.act_dim)
        labels = self.classifier(obs, actions).argmax(dim=-1).view(lookahead, size).transpose(0, 1)
        same = labels[:, 1:] == labels[:, :1]
        return same | ~bootstrap_exists

    def update(self, batch: SequenceBatch) -> dict[str, torch.Tensor]:
        metrics = super().update(batch)
        if self.uses_classifier:
            metrics.update(self.train_classifier(batch))
        return metrics

    def train_classifier(self, batch: SequenceBatch) -> dict[str, torch.Tensor]:
        """Cross-entropy on y = 1[Q₁(s, a) − Q₁(s, μ(s)) > 0], the sign of the advantage (Algorithm 2)."""
        obs, actions = batch.obs, batch.action
        with torch.no_grad():
            label = (self.critic.q1(obs, actions) > self.critic.q1(obs, self.actor(obs))).long()
        logits = self.classifier(obs, actions)
        loss = F.cross_entropy(logits, label)
        gradient_step(self.classifier_optimizer, loss)
        return {"losses/classifier": loss.detach(),
                "context/classifier_accuracy": (logits.argmax(dim=-1) == label).float().mean()}

    # -- state ---------------------------------------------------------------------------------
    def modules(self):
        modules = super().modules()
        if self.uses_classifier:
            modules.update(classifier=self.classifier, classifier_optimizer=self.classifier_optimizer)
        return modules

