"""Active TD(0) actor-critic (`active-ac`): the paper's discrete experiment.

The vanilla actor-critic (`ac`, same networks and hyperparameters), except that of every interval of K
steps only the step of highest N(δ_t²) + β·N(H(π(·|s_t))) (`eq:selection`, normalised as method.md §5)
is learnt from, with as many gradient steps as `ac` takes on the whole episode (`updates=steps`), so
that the comparison is about which samples, not how many updates. With K = 1 every step is kept and
the agent is `ac`, number for number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import torch

from algorithms.selection import SelectionConfig, SelectsSteps
from baselines.ac import ACConfig, ActorCritic
from baselines.common.batch import Batch
from suite.core.config import param


@dataclass(frozen=True)
class ActiveACConfig(ACConfig, SelectionConfig):
    updates: Literal["steps", "selected"] = param(
        "steps", "gradient steps: steps = as many as ac takes (episode schedule: epochs × ⌈T / batch⌉ cycling over "
                 "the kept steps; step schedule: K per interval, on its kept step); selected = one per kept step "
                 "(step schedule) or epochs passes over the kept steps (episode schedule)")


class ActiveActorCritic(SelectsSteps, ActorCritic):
    Config = ActiveACConfig

    def __init__(self, config: ActiveACConfig, info):
        super().__init__(config, info)
        self.init_selection(config, info.seed)
        self.interval: int | None = None
        """K of the episode under way (step schedule); None between episodes."""
        self.interval_start = 0
        self.kept = 0

    def selection_terms(self, steps: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """δ_t² (the δ that trains, `ActorCriticNets.td_error`) and H(π(·|s_t)) for every step, with the
        current networks."""
        with torch.no_grad():
            entropy = self.nets.actor.distribution(steps.obs).entropy()
        return self.nets.td_error(steps, self.config.gamma).square(), entropy

    # -- the episode schedule: Algorithm 1 over the whole episode at its end --------------------
    def transitions_to_learn_from(self, episode: Batch) -> tuple[Batch, dict[str, float]]:
        choice = self.select_steps(episode.size, lambda: self.selection_terms(episode))
        return episode.rows(choice.selected), choice.diagnostics

    def gradient_steps(self, episode_length: int, kept: int) -> int:
        batches = kept if self.config.updates == "selected" else episode_length
        return self.config.epochs * math.ceil(batches / self.config.batch_size)

    # -- the step schedule: Algorithm 1's `t % K == 0`, learnt from at once ----------------------
    def learn_online(self) -> None:
        """At the end of each interval of K steps: the step of highest score in it, scored with the networks
        as they are now, and TD(0) on it at once (the paper's on-policy "immediately update")."""
        if self.interval is None:
            self.interval, self.interval_start, self.kept = self.active_selection.start_episode(), 0, 0
        if len(self.episode) - self.interval_start == self.interval:
            self._learn_from_interval()

    def _learn_from_interval(self) -> None:
        steps = self.episode.tensors(self.device, start=self.interval_start)
        chosen = self.active_selection.choose_in_interval(steps.size, self.interval,
                                                          lambda: self.selection_terms(steps))
        self.update(steps.rows(chosen), steps=1 if self.config.updates == "selected" else steps.size)
        self.kept += int(chosen.shape[0])
        self.interval_start = len(self.episode)

    def finish_online_episode(self) -> dict[str, float]:
        """The episode's last, possibly shorter, interval; then the episode's selection diagnostics."""
        if self.interval is None:
            return {}
        if len(self.episode) > self.interval_start:
            self._learn_from_interval()
        diagnostics = {"selection/interval": float(self.interval), "selection/kept": float(self.kept)}
        self.interval = None
        self.last_trace = None
        return diagnostics

    def state_dict(self) -> dict:
        if self.interval is not None:
            raise RuntimeError("active-ac is checkpointed only between episodes")
        return super().state_dict()
