"""Active sample selection (Algorithm 1): keep the most significant step of every interval of K steps.

Functions over one episode's per-step tensors, so that the scores of a whole episode are computed in one
batched pass at its end (the same choice as the per-step loop of Algorithm 1); `IntervalSelector`,
`ActiveSelection` and the `SelectsSteps` mixin hold the state across episodes (the K of each episode, the
random generator, the last trace) for the agents that select.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal, NamedTuple

import torch

from suite.core.config import param

ScoreNorm = Literal["rank", "mean", "none"]
ScoreTerms = Literal["both", "td", "policy"]

NEGLIGIBLE = 1e-12
"""A score term whose largest value in the episode is at most this is zero there (a saturated actor, warm-up
steps, a critic that fits exactly): normalising it would rank float noise."""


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


def normalised_term(values: torch.Tensor, norm: ScoreNorm) -> torch.Tensor:
    """One term of the score on a scale of its own within the episode (method.md §5), so that β weighs
    quantities of one unit: `mean` divides by the episode's mean, `rank` replaces each value by its dense
    rank scaled to [0, 1] (ties share a rank), `none` keeps the raw values (the paper's literal sum).
    A term that is negligible over the whole episode, or constant under `rank`, is zero."""
    if norm == "none":
        return values
    if values.numel() == 0 or float(values.abs().max()) <= NEGLIGIBLE:
        return torch.zeros_like(values)
    if norm == "mean":
        return values / values.mean()
    distinct, rank = torch.unique(values, return_inverse=True)
    if distinct.numel() == 1:
        return torch.zeros_like(values)
    return rank.to(values.dtype) / (distinct.numel() - 1)


class Score(NamedTuple):
    """L(t) per step and its two summands, kept apart for the selection trace."""

    td: torch.Tensor        # N(δ_t²)
    policy: torch.Tensor    # β · N(P_t)
    total: torch.Tensor     # L(t)


def selection_score(td_term: torch.Tensor, policy_term: torch.Tensor, beta: float, norm: ScoreNorm = "none",
                    terms: ScoreTerms = "both") -> Score:
    """L(t) = N(δ_t²) + β · N(P_t) (`eq:selection`, `eq:selection2`), N the normalisation `norm`, P the policy
    term (discrete: H(π(·|s_t)); continuous: ‖∇_θ log π_θ(a_t|s_t)‖²). `terms` keeps one end point alone:
    `td` is N(δ²) (the same choice as β = 0), `policy` is N(P)."""
    td, policy = normalised_term(td_term, norm), normalised_term(policy_term, norm)
    if terms == "td":
        policy = torch.zeros_like(policy)
    elif terms == "policy":
        td = torch.zeros_like(td)
    else:
        policy = beta * policy
    return Score(td, policy, td + policy)


def agreement(term: torch.Tensor, selected: torch.Tensor, interval: int) -> float | None:
    """The fraction of intervals whose kept step is the argmax of `term` alone (chance: 1/K), over the
    intervals where the term is not negligible (in a warm-up interval the policy term is zero and its
    argmax would be the first step); None where there is no such interval."""
    length = term.shape[0]
    count = -(-length // interval)
    padded = torch.zeros(count * interval, dtype=term.dtype)
    padded[:length] = term.abs()
    informative = padded.view(count, interval).amax(dim=1) > NEGLIGIBLE
    if not bool(informative.any()):
        return None
    return float((argmax_in_intervals(term, interval) == selected)[informative].double().mean())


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

    def next_interval(self) -> int:
        """K of the episode that starts now (the schedule advances by one episode)."""
        interval = interval_for_episode(self.intervals, self.episodes_seen)
        self.episodes_seen += 1
        return interval

    def select(self, length: int, scores: Callable[[], torch.Tensor]) -> tuple[torch.Tensor, int]:
        interval = self.next_interval()
        return self.select_with(length, interval, scores), interval

    def select_with(self, length: int, interval: int, scores: Callable[[], torch.Tensor]) -> torch.Tensor:
        """The kept steps of `length` steps cut into intervals of `interval` (one index for one interval)."""
        if interval == 1:
            return torch.arange(length)
        if self.selection == "random":
            return random_in_intervals(length, interval, self.generator)
        if self.selection == "first":
            return first_in_intervals(length, interval)
        return argmax_in_intervals(scores(), interval)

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
    """δ_t², raw."""
    policy_term: torch.Tensor
    """The policy term, raw."""
    td_score: torch.Tensor
    """N(δ_t²): the TD error's share of the score."""
    policy_score: torch.Tensor
    """β·N(P_t): the policy term's share of the score."""
    score: torch.Tensor
    kept: torch.Tensor
    interval: int

    def rows(self) -> list[dict]:
        columns = zip(self.td_term.tolist(), self.policy_term.tolist(), self.td_score.tolist(),
                      self.policy_score.tolist(), self.score.tolist(), self.kept.tolist())
        return [{"t": t, "interval": self.interval, "td_term": td, "policy_term": policy, "td_score": td_score,
                 "policy_score": policy_score, "score": score, "selected": keep}
                for t, (td, policy, td_score, policy_score, score, keep) in enumerate(columns)]


def selection_trace(terms: dict[str, torch.Tensor], selected: torch.Tensor, interval: int) -> SelectionTrace | None:
    """The trace of an episode's selection; None when the steps were not scored (the random and first
    ablations)."""
    if not terms:
        return None
    kept = torch.zeros_like(terms["score"], dtype=torch.bool)
    kept[selected] = True
    return SelectionTrace(terms["td_term"], terms["policy_term"], terms["td_score"], terms["policy_score"],
                          terms["score"], kept, interval)


@dataclass(frozen=True)
class SelectionConfig:
    """The settings of Algorithm 1 that `amtd` and `active-ac` share."""

    intervals: tuple[int, ...] = param((4,), "interval schedule 𝒦: episode e uses K_{e mod M} (e.g. [8,4,2,1] "
                                       "coarse-to-fine); [1] keeps every step (the underlying algorithm)", low=1)
    beta: float = param(1.0, "weight β of the policy term in the score; on a normalised score 1 weighs both terms "
                             "equally and 0 is the TD error alone (paper, raw sum: 0.1)", low=0)
    score_norm: ScoreNorm = param("mean", "each term of the score within the episode: mean (divided by its mean), "
                                  "rank (dense rank in [0, 1]) or none (the paper's literal sum)")
    score_terms: ScoreTerms = param("both", "both: N(δ²) + β·N(policy term); td or policy: that term alone")
    selection: Literal["score", "random", "first"] = param(
        "score", "score: the argmax of the score per interval; random / first: the ablations")


class EpisodeSelection(NamedTuple):
    """What the selection of one episode decided, and why."""

    selected: torch.Tensor
    interval: int
    trace: SelectionTrace | None
    diagnostics: dict[str, float]


class ActiveSelection:
    """Algorithm 1 for one agent (`amtd`, `active-ac`): K for the episode, the kept steps, their trace and
    diagnostics. `terms()` returns the episode's raw (δ², policy term); it is called only when the steps
    are chosen by score."""

    def __init__(self, config: SelectionConfig, seed: int):
        self.config = config
        self.selector = IntervalSelector(config.intervals, config.selection, seed)

    def _scorer(self, terms: Callable[[], tuple[torch.Tensor, torch.Tensor]], scored: dict) -> Callable:
        """The score of every step from its raw terms, its parts kept in `scored` for the trace."""
        config = self.config

        def scores() -> torch.Tensor:
            td_term, policy_term = terms()
            score = selection_score(td_term, policy_term, config.beta, config.score_norm, config.score_terms)
            scored.update(td_term=td_term, policy_term=policy_term, td_score=score.td, policy_score=score.policy,
                          score=score.total)
            return score.total

        return scores

    def start_episode(self) -> int:
        """K for an episode whose intervals are chosen one at a time (`choose_in_interval`)."""
        return self.selector.next_interval()

    def choose_in_interval(self, length: int, interval: int,
                           terms: Callable[[], tuple[torch.Tensor, torch.Tensor]]) -> torch.Tensor:
        """Algorithm 1's `t % K == 0` branch: the kept step of the interval just ended (its `length` steps),
        scored with the networks as they are now, each term normalised over the interval."""
        return self.selector.select_with(length, interval, self._scorer(terms, {}))

    def choose(self, length: int, terms: Callable[[], tuple[torch.Tensor, torch.Tensor]]) -> EpisodeSelection:
        scored: dict = {}
        selected, interval = self.selector.select(length, self._scorer(terms, scored))
        ends = torch.cat([selected[1:], torch.tensor([length])])
        diagnostics = {"selection/interval": float(interval), "selection/kept": float(selected.shape[0]),
                       "selection/mean_gap": float((ends - selected).double().mean())}
        if scored:
            diagnostics.update({"selection/td_term": float(scored["td_term"].mean()),
                                "selection/policy_term": float(scored["policy_term"].mean())})
            for name in ("td", "policy"):
                share = agreement(scored[f"{name}_term"], selected, interval)
                if share is not None:
                    diagnostics[f"selection/agree_{name}"] = share
        return EpisodeSelection(selected, interval, selection_trace(scored, selected, interval), diagnostics)

    @property
    def episodes_seen(self) -> int:
        return self.selector.episodes_seen

    def state_dict(self) -> dict:
        return self.selector.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.selector.load_state_dict(state)


class SelectsSteps:
    """The selector plumbing `amtd` and `active-ac` share, mixed in ahead of their base agent: the episode's
    selection (`select_steps`), its trace for the harness (`episode_trace`, the ExplainsEpisodes protocol),
    and the selector's state inside the agent's checkpoint."""

    def init_selection(self, config: SelectionConfig, seed: int) -> None:
        self.active_selection = ActiveSelection(config, seed)
        self.last_trace: SelectionTrace | None = None

    def select_steps(self, length: int, terms: Callable[[], tuple[torch.Tensor, torch.Tensor]]) -> EpisodeSelection:
        """Algorithm 1 over the episode just ended; its trace is kept for `episode_trace`."""
        choice = self.active_selection.choose(length, terms)
        self.last_trace = choice.trace
        return choice

    def episode_trace(self) -> SelectionTrace | None:
        """How the episode just ended was scored and which steps were kept; None when not scored."""
        return self.last_trace

    def state_dict(self) -> dict:
        return {**super().state_dict(), "selector": self.active_selection.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.active_selection.load_state_dict(state["selector"])
