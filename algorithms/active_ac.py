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
from baselines.common.policies import td0_error
from suite.core.config import param


@dataclass(frozen=True)
class ActiveACConfig(ACConfig, SelectionConfig):
    updates: Literal["steps", "selected"] = param(
        "steps", "gradient steps per episode: steps = as many as ac takes on the whole episode (epochs × "
                 "⌈T / batch⌉, cycling over the kept steps); selected = epochs passes over the kept steps only")


class ActiveActorCritic(SelectsSteps, ActorCritic):
    Config = ActiveACConfig

    def __init__(self, config: ActiveACConfig, info):
        super().__init__(config, info)
        self.init_selection(config, info.seed)

    def selection_terms(self, episode: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """δ_t² and H(π(·|s_t)) for every step of the episode, with the current networks."""
        with torch.no_grad():
            critic = self.nets.critic
            td_error = td0_error(episode.reward, episode.terminated, critic(episode.obs), critic(episode.next_obs),
                                 self.config.gamma)
            entropy = self.nets.actor.distribution(episode.obs).entropy()
        return td_error.square(), entropy

    def transitions_to_learn_from(self, episode: Batch) -> tuple[Batch, dict[str, float]]:
        choice = self.select_steps(episode.size, lambda: self.selection_terms(episode))
        return episode.rows(choice.selected), choice.diagnostics

    def gradient_steps(self, episode_length: int, kept: int) -> int:
        batches = kept if self.config.updates == "selected" else episode_length
        return self.config.epochs * math.ceil(batches / self.config.batch_size)

