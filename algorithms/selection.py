"""Active sample selection (Algorithm 1): keep the most significant step of every interval of K steps.

Pure functions over one episode's per-step tensors, so that the scores of a whole episode are computed
in one batched pass at its end (the same choice as the per-step loop of Algorithm 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch


def interval_for_episode(intervals: tuple[int, ...], episode: int) -> int:
    """K for episode e is K_{e mod M} of the schedule 𝒦 = [K₁ … K_M] (Algorithm 1)."""
    return intervals[episode % len(intervals)]


def interval_starts(length: int, interval: int) -> torch.Tensor:
    """The first step of each interval of `interval` steps; the last interval may be shorter."""
    return torch.arange(0, length, interval)


def argmax_in_intervals(scores: torch.Tensor, interval: int) -> torch.Tensor:
    """The step of highest score inside each interval (`eq:selection`, `eq:selection2`).

    Ties go to the earliest step. The tail of a short last interval is padded with −inf, so it never wins.
    """
    length = scores.shape[0]
    count = -(-length // interval)
    padded = torch.full((count * interval,), -torch.inf, dtype=scores.dtype)
    padded[:length] = scores
    return interval_starts(length, interval) + padded.view(count, interval).argmax(dim=1)


def random_in_intervals(length: int, interval: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """One uniformly random step inside each interval (the ablation that shows whether the score matters)."""
    starts = interval_starts(length, interval)
    sizes = torch.clamp(length - starts, max=interval)
    offsets = (torch.rand(starts.shape[0], generator=generator) * sizes).long()
    return starts + offsets


def first_in_intervals(length: int, interval: int) -> torch.Tensor:
    """Always the first step of each interval (fixed-stride thinning: the second ablation)."""
    return interval_starts(length, interval)


def discrete_scores(td_error: torch.Tensor, entropy: torch.Tensor, beta: float) -> torch.Tensor:
    """L(t) = δ_t² + β · H(π(·|s_t)) (`eq:selection`)."""
    return td_error.square() + beta * entropy


def continuous_scores(td_error: torch.Tensor, policy_term: torch.Tensor, beta: float) -> torch.Tensor:
    """L(t) = δ_t² + β · ‖∇_θ log π_θ(a_t|s_t)‖² (`eq:selection2`); `policy_term` is the squared norm."""
    return td_error.square() + beta * policy_term


class IntervalSelector:
    """Algorithm 1's outer loop for one agent: which K this episode uses, and which steps it keeps.

    `scores` is called only when the steps are chosen by score and K > 1, so K = 1 (and the ablations)
    cost nothing and draw no random numbers of the agent's.
    """

    def __init__(self, intervals: tuple[int, ...], selection: str, seed: int):
        self.intervals = intervals
        self.selection = selection
        self.episodes_seen = 0
        self.generator = torch.Generator().manual_seed(seed)

    def select(self, length: int, scores: Callable[[], torch.Tensor]) -> tuple[torch.Tensor, int]:
        interval = interval_for_episode(self.intervals, self.episodes_seen)
        self.episodes_seen += 1
        if interval == 1:
            return torch.arange(length), interval
        if self.selection == "random":
            return random_in_intervals(length, interval, self.generator), interval
        if self.selection == "first":
            return first_in_intervals(length, interval), interval
        return argmax_in_intervals(scores(), interval), interval

    def state_dict(self) -> dict:
        return {"episodes_seen": self.episodes_seen, "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self.episodes_seen = state["episodes_seen"]
        self.generator.set_state(state["generator"])


@dataclass(frozen=True)
class SelectionTrace:
    """Per step of an episode: the score's terms, the score, and whether the step was kept (the paper's
    interval figure, as data). Kept as tensors, cheap to make every episode; `rows()` only when stored."""

    td_term: torch.Tensor
    policy_term: torch.Tensor
    score: torch.Tensor
    kept: torch.Tensor
    interval: int

    def rows(self) -> list[dict]:
        columns = zip(self.td_term.tolist(), self.policy_term.tolist(), self.score.tolist(), self.kept.tolist())
        return [{"t": t, "interval": self.interval, "td_term": td, "policy_term": policy, "score": score,
                 "selected": keep} for t, (td, policy, score, keep) in enumerate(columns)]


def selection_trace(terms: dict[str, torch.Tensor], selected: torch.Tensor, interval: int) -> SelectionTrace | None:
    """The trace of an episode's selection; None when the steps were not scored (the random and first
    ablations)."""
    if not terms:
        return None
    kept = torch.zeros_like(terms["score"], dtype=torch.bool)
    kept[selected] = True
    return SelectionTrace(terms["td_term"], terms["policy_term"], terms["score"], kept, interval)
