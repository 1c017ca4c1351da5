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

from algorithms.selection import ActiveSelection, SelectionConfig, SelectionTrace
from baselines.ac import ACConfig, ActorCritic
from baselines.common.policies import td0_error
from suite.core.config import param


@dataclass(frozen=True)
class ActiveACConfig(ACConfig, SelectionConfig):
    updates: Literal["steps", "selected"] = param(
        "steps", "gradient steps per episode: steps = as many as ac takes on the whole episode (epochs × "
                 "⌈T / batch⌉, cycling over the kept steps); selected = epochs passes over the kept steps only")


class ActiveActorCritic(ActorCritic):
    Config = ActiveACConfig

    def __init__(self, config: ActiveACConfig, info):
        super().__init__(config, info)
        self.active_selection = ActiveSelection(config, info.seed)
        self.last_trace: SelectionTrace | None = None

    def selection_terms(self, episode: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """δ_t² and H(π(·|s_t)) for every step of the episode, with the current networks."""
        with torch.no_grad():
            critic = self.nets.critic
            td_error = td0_error(episode["reward"], episode["terminated"], critic(episode["obs"]),
                                 critic(episode["next_obs"]), self.config.gamma)
            entropy = self.nets.actor.distribution(episode["obs"]).entropy()
        return td_error.square(), entropy

    def transitions_to_learn_from(self, episode: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], dict]:
        choice = self.active_selection.choose(episode["reward"].shape[0], lambda: self.selection_terms(episode))
        self.last_trace = choice.trace
        return {name: values[choice.selected] for name, values in episode.items()}, choice.diagnostics

    def gradient_steps(self, episode_length: int, kept: int) -> int:
        batches = kept if self.config.updates == "selected" else episode_length
        return self.config.epochs * math.ceil(batches / self.config.batch_size)

    def episode_trace(self) -> SelectionTrace | None:
        """How the episode just ended was scored and which steps were kept; None when not scored."""
        return self.last_trace

    def state_dict(self) -> dict:
        return {**super().state_dict(), "selector": self.active_selection.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.active_selection.load_state_dict(state["selector"])
