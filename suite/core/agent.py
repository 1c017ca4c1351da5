"""The line between the harness and an algorithm.

The harness owns the loop, budget, evaluation, checkpoints and storage. An agent only answers
"which action?" (`act`), hears what happened (`observe`, `end_episode`) and hands over its state.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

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
    """A directory the agent may keep large state in (a memory-mapped replay buffer); it survives resume and
    is removed when the run finishes."""
    max_transitions: int | None = None
    """The most transitions the run can produce (its budget in steps, or episodes × the time limit); None
    where unbounded. A replay buffer needs no more rows than this."""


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


@runtime_checkable
class Agent(Protocol):
    """What the harness calls, in this order: `Agent(config, info)` once; then per episode, `act` and
    `observe` once per step (`act` is skipped during the random warm-up steps, `observe` never is), and
    `end_episode` once the episode terminated or was truncated (not when the budget cuts it); `act(...,
    explore=False)` between episodes for evaluations; `state_dict` at checkpoints, `load_state_dict` on
    resume, straight after construction. An agent learns in `observe` or `end_episode`, as its schedule
    says, and owns its randomness (seeded from `info.seed`, saved in its state)."""

    Config: ClassVar[type]
    """The agent's typed configuration: a frozen dataclass of `suite.core.config.param` fields. It may define
    `check()` (refuse combinations of values, UsageError) and `steps_before_learning()` (the fewest environment
    steps before its first update: a run whose budget ends sooner is refused). Optional too, outside the
    protocol: a class attribute `FIGURE_COLUMNS`, the episodes.csv columns the report's own figures of this
    agent read, by figure (e.g. {"context": "context/b[0-9]+_on"}, a regular expression), so that the report
    names no algorithm and no column of its own."""

    def __init__(self, config: Any, info: EnvInfo) -> None:
        ...

    def act(self, obs: np.ndarray, explore: bool) -> Any:
        """An action for `obs`; `explore=False` is the evaluation policy (no noise, greedy)."""

    def observe(self, transition: Transition) -> None:
        """One environment step, in order; an agent may learn here (per-step schedules)."""

    def end_episode(self) -> dict[str, float]:
        """The episode is over; learn if the schedule says so and return the metrics to log (episodes.csv,
        one column each; a NaN or infinite value fails the run as diverged)."""

    def policy_modules(self) -> dict[str, Any]:
        """The torch modules that `act(obs, explore=False)` uses; a finished run stores their weights alone
        as policy.pt, and `suite.run.policy.load_policy` puts them back into a fresh agent."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: networks, optimisers, RNGs, buffer cursor."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        ...


@runtime_checkable
class ExplainsEpisodes(Protocol):
    """Optional: an agent that can say, per step, how it treated the episode that just ended (amtd's
    selection scores): an object with per-step tensors `score` and `kept` and a `rows()` method for the
    stored table (algorithms.selection.SelectionTrace). The harness stores the first episode after each
    evaluation and shows the latest one in the viewer."""

    def episode_trace(self) -> Any:
        """The trace of the episode that `end_episode` just closed, or None (called after it)."""
