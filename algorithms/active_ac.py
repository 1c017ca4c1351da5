"""Active TD(0) actor-critic (`active-ac`): the paper's discrete experiment.

The vanilla actor-critic (`ac`, same networks and hyperparameters), except that of every interval of K
steps only the step of highest δ_t² + β·H(π(·|s_t)) (`eq:selection`) enters the replay buffer. With
K = 1 every step is kept and the agent is `ac`, number for number.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from algorithms.selection import IntervalSelector, SelectionTrace, discrete_scores, selection_trace
from baselines.ac import ACConfig, ActorCritic
from baselines.common.policies import td0_error
from suite.config import param


@dataclass(frozen=True)
class ActiveACConfig(ACConfig):
    intervals: tuple[int, ...] = param((4,), "interval schedule 𝒦 (episode e uses K_{e mod M}); K > 1 by "
                                       "default since K = 1 is the vanilla actor-critic (method.md §2)", low=1)
    beta: float = param(0.1, "weight β of the policy entropy in the selection score (paper)", low=0)
    selection: Literal["score", "random", "first"] = param(
        "score", "score: argmax of δ² + β·H per interval; random / first: the ablations")


class ActiveActorCritic(ActorCritic):
    Config = ActiveACConfig

    def __init__(self, config: ActiveACConfig, info):
        super().__init__(config, info)
        self.selector = IntervalSelector(config.intervals, config.selection, info.seed)
        self.last_trace: SelectionTrace | None = None

    def transitions_to_learn_from(self, episode: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], dict]:
        diagnostics: dict[str, float] = {}
        terms: dict[str, torch.Tensor] = {}

        def scores() -> torch.Tensor:
            with torch.no_grad():
                critic = self.nets.critic
                td_error = td0_error(episode["reward"], episode["terminated"], critic(episode["obs"]),
                                     critic(episode["next_obs"]), self.config.gamma)
                entropy = self.nets.actor.distribution(episode["obs"]).entropy()
            diagnostics.update({"selection/td_term": float(td_error.square().mean()),
                                "selection/policy_term": float(entropy.mean())})
            terms.update(td_term=td_error.square(), policy_term=entropy,
                         score=discrete_scores(td_error, entropy, self.config.beta))
            return terms["score"]

        length = episode["reward"].shape[0]
        selected, interval = self.selector.select(length, scores)
        self.last_trace = selection_trace(terms, selected, interval)
        gaps = torch.diff(torch.cat([selected, torch.tensor([length])]))
        diagnostics.update({"selection/interval": float(interval), "selection/kept": float(selected.shape[0]),
                            "selection/mean_gap": float(gaps.double().mean())})
        return {name: values[selected] for name, values in episode.items()}, diagnostics

    def episode_trace(self) -> SelectionTrace | None:
        """How the episode just ended was scored and which steps were kept; None when not scored."""
        return self.last_trace

    def state_dict(self) -> dict:
        return {**super().state_dict(), "selector": self.selector.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.selector.load_state_dict(state["selector"])
