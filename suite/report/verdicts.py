"""A claim's verdict, and whether it is confirmatory: which seeds it may be judged on, at which α, and
what earlier reports of the same experiment already read.

An experiment that declares an analysis plan (`[analysis]`) is judged only at its planned looks: at look
j, on the first n_j of the plan's seeds of each method, at α / (number of looks) (Bonferroni across looks,
Holm or nothing within a family), and a claim keeps the verdict of the first look at which it resolved.
Such a verdict is *confirmatory*. Any other is *exploratory*: no plan was declared, or an earlier report
read the same claim on seeds that were not a planned look (seeds added after a verdict was read).

A report records every look it took in `looks.json` beside its README (the claim and the seeds of each
method), so that a later report into the same folder knows what was read before without being told.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from enum import StrEnum
from pathlib import Path

import pandas as pd

from suite.matrix.experiment import Analysis
from suite.report import compare
from suite.run import store

LOOKS_FILE = "looks.json"
FORMAT = "amtd-suite looks"


class Verdict(StrEnum):
    SUPPORTED = "supported"
    CONTRADICTED = "contradicted"
    NOT_RESOLVED = "not resolved"
    NOT_MEASURED = "not measured yet"
    WAITING = "waiting for its planned look"
    NOTHING_LEARNT = "neither learnt past the untrained policy at this budget"

    @property
    def counted(self) -> bool:
        """Whether the verdict says something about the claim (supported or contradicted)."""
        return self in (Verdict.SUPPORTED, Verdict.CONTRADICTED)


class Standing(StrEnum):
    CONFIRMATORY = "confirmatory"
    EXPLORATORY = "exploratory"


@dataclass(frozen=True)
class Look:
    """The seeds one report judged a claim on."""

    family: str
    env: str
    method: str
    baseline: str
    seeds: tuple[int, ...]
    baseline_seeds: tuple[int, ...]

    @property
    def claim(self) -> tuple[str, str, str, str]:
        return (self.family, self.env, self.method, self.baseline)


class UnreadableLooks(ValueError):
    """The report folder's looks.json cannot be trusted: what was read before is unknown."""


def read_looks(out: Path) -> list[Look]:
    """The looks recorded by the report already in `out` (none where it has no looks.json); UnreadableLooks
    where the file is not one this suite wrote (a report folder is data: it is read, never trusted)."""
    path = Path(out) / LOOKS_FILE
    if not (path.exists() or path.is_symlink()):
        return []
    try:
        data = store.read_json(path)
        if data.get("format") != FORMAT:
            raise ValueError("not a looks file")
        looks = [Look(str(r["family"]), str(r["env"]), str(r["method"]), str(r["baseline"]),
                      tuple(int(s) for s in r["seeds"]), tuple(int(s) for s in r["baseline_seeds"]))
                 for r in data["looks"]]
    except (store.UnreadableFile, ValueError, KeyError, TypeError, AttributeError) as error:
        raise UnreadableLooks(f"{path} cannot be read ({error}): which verdicts were read before is unknown, so "
                              "every verdict is exploratory") from None
    return looks


def write_looks(out: Path, looks: list[Look]) -> Path:
    path = Path(out) / LOOKS_FILE
    rows = [{**asdict(look), "seeds": list(look.seeds), "baseline_seeds": list(look.baseline_seeds)} for look in looks]
    path.write_text(json.dumps({"format": FORMAT, "looks": rows}, indent=1) + "\n")
    return path


def with_look(earlier: list[Look], look: Look) -> list[Look]:
    """The record after this report: `look` appended unless an earlier report took the very same one, or it had
    too few seeds for any verdict (under compare.MIN_SEEDS of a method: nothing could be read from it)."""
    if look in earlier or min(len(look.seeds), len(look.baseline_seeds)) < compare.MIN_SEEDS:
        return earlier
    return [*earlier, look]


def planned_looks(analysis: Analysis) -> list[tuple[int, ...]]:
    """The seeds of each planned look, in order: the first n_j of the plan's seeds."""
    counts = analysis.looks or (len(analysis.seeds),)
    return [analysis.seeds[:n] for n in counts]


def judge_family(scores: pd.DataFrame, tests: list[tuple[str, str, str]], analysis: Analysis | None
                 ) -> list[tuple[tuple[int, ...] | None, pd.DataFrame, float]] | None:
    """The looks a family of claims is judged at: (the seeds of the look, its `compare.family` frame, its α).
    Without a plan, one look on every finished seed at compare.ALPHA. With one, every planned look that is
    complete (each method of each claim has all of the look's seeds), on exactly those seeds, at the plan's α
    per look; None where not even the first is complete (no verdict may be read yet)."""
    if analysis is None:
        return [(None, compare.family(scores, tests), compare.ALPHA)]
    looks = []
    for seeds in planned_looks(analysis):
        sub = scores[scores.seed.isin(seeds)]
        if not all(set(seeds) <= set(sub[(sub.env == env) & (sub.algo == m)].seed)
                   for env, method, baseline in tests for m in (method, baseline)):
            break
        looks.append((seeds, compare.family(sub, tests, analysis.alpha_per_look, analysis.multiplicity),
                      analysis.alpha_per_look))
    return looks or None


def chosen_look(looks: list[tuple[tuple[int, ...] | None, pd.DataFrame, float]], index: int):
    """Claim `index`'s look: the first at which it resolved (a sequential design stops there), else the last."""
    resolved = [look for look in looks if look[1].iloc[index].verdict in ("better", "worse")]
    return (resolved or looks[-1:])[0]


def standing(analysis: Analysis | None, look: Look, earlier: list[Look], history_known: bool = True
             ) -> tuple[Standing, str]:
    """Confirmatory or exploratory, and why (a phrase for the report)."""
    if not history_known:
        return Standing.EXPLORATORY, "the record of earlier looks is unreadable"
    before = [e for e in earlier if e.claim == look.claim and (e.seeds, e.baseline_seeds) != (look.seeds,
                                                                                             look.baseline_seeds)]
    if analysis is None:
        first = f"; a later look: first judged on {_seeds(before[0])}" if before else ""
        return Standing.EXPLORATORY, "no analysis plan declared" + first
    planned = planned_looks(analysis)
    unplanned = [e for e in before if e.seeds not in planned or e.baseline_seeds not in planned]
    if unplanned:
        return Standing.EXPLORATORY, f"an unplanned look came first ({_seeds(unplanned[0])})"
    return Standing.CONFIRMATORY, f"the plan's look at {len(look.seeds)} seeds a method"


def _seeds(look: Look) -> str:
    return f"{len(look.seeds)} vs {len(look.baseline_seeds)} seeds"
