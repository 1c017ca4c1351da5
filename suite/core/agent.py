"""The line between the harness and an algorithm.

The harness owns the loop, budget, evaluation, checkpoints and storage. An agent only answers
"which action?" (`act`), hears what happened (`observe`, `end_episode`) and hands over its state.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np


@dataclass(frozen=True)
class EnvInfo:
    """What an agent may know of its task and its surroundings when it is built."""

    observation_space: gym.spaces.Box
    action_space: gym.Space
    random_steps: int
    seed: int
    device: str
    workdir: Path
    """A directory the agent may keep large state in (a memory-mapped replay buffer); it survives resume."""


@dataclass(frozen=True)
class Transition:
    obs: np.ndarray
    action: Any
    reward: float
    next_obs: np.ndarray
    terminated: bool
    """The MDP ended (no bootstrap past it)."""
    truncated: bool
    """A time limit cut the episode: the next state still has a value."""


class Agent(Protocol):
    def act(self, obs: np.ndarray, explore: bool) -> Any:
        """An action for `obs`; `explore=False` is the evaluation policy (no noise, greedy)."""

    def observe(self, transition: Transition) -> None:
        """One environment step, in order; an agent may learn here (per-step schedules)."""

    def end_episode(self) -> dict[str, float]:
        """The episode is over; learn if the schedule says so and return metrics to log."""

    def policy_modules(self) -> dict[str, Any]:
        """The torch modules that `act(obs, explore=False)` uses; a finished run stores their weights alone
        as policy.pt, and `suite.run.policy.load_policy` puts them back into a fresh agent."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: networks, optimisers, RNGs, buffer cursor."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        ...


class ExplainsEpisodes(Protocol):
    """Optional: an agent that can say, per step, how it treated the episode that just ended (amtd's
    selection scores): an object with per-step tensors `score` and `kept` and a `rows()` method for the
    stored table (algorithms.selection.SelectionTrace). The harness stores the first episode after each
    evaluation and shows the latest one in the viewer."""

    def episode_trace(self):
        ...
