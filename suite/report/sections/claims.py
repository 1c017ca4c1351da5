"""The paper's claims, one by one: what it published, what was measured, and whether this budget supports
it (each table one Holm family); then the verdicts counted and the aggregate of each claimed pair. Every
verdict names what it compared: the statistic, the budget and the seeds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from suite.matrix.experiment import Claim
from suite.report import compare, identity, tables, verdicts
from suite.report.findings import aggregates, run_versions
from suite.report.record import Record
from suite.report.verdicts import Look, Standing, Verdict, planned_looks, with_look
from suite.report.sections import Part, of_the_experiment
from suite.report.words import plural, plus_minus


@dataclass(frozen=True)
class Judged:
    """One claim as this report judges it: its comparison row (a `compare.family` row; no seeds where
    nothing was measured), the verdict, whether it is confirmatory and why, and the look it took."""

    claim: Claim
    row: Any
    verdict: Verdict
    detail: str
    standing: Standing | None
    why: str
    look: Look | None
    alpha: float


def families(record: Record) -> dict[str, list[Judged]]:
    """Family → its claims judged: on every finished seed where no plan is declared; at the plan's looks, on
    its seeds, at its α per look, where one is (`suite.report.verdicts`)."""
    return record.derived(_judge)


def _judge(record: Record) -> dict[str, list[Judged]]:
    analysis, scores = record.experiment.analysis, record.planned(record.scores)
    found = {}
    for name in dict.fromkeys(c.family for c in record.experiment.claims):
        claims = [c for c in record.experiment.claims if c.family == name]
        looks = verdicts.judge_family(scores, [(c.env, c.method, c.baseline) for c in claims], analysis)
        found[name] = [_judged(record, claim, index, looks, scores) for index, claim in enumerate(claims)]
    return found


def _judged(record: Record, claim: Claim, index: int, looks: list | None, scores: pd.DataFrame) -> Judged:
    analysis = record.experiment.analysis
    if looks is None:                               # a plan whose first look is not complete
        row = _row(compare.family(scores, [(claim.env, claim.method, claim.baseline)]), 0)
        first = planned_looks(analysis)[0]
        done = [int(((scores.env == claim.env) & (scores.algo == m) & scores.seed.isin(first)).sum())
                for m in (claim.method, claim.baseline)]
        return Judged(claim, row, Verdict.WAITING, f"its first look is at {len(first)} seeds a method ({done[0]} vs "
                      f"{done[1]} of them finished)", None, "", None, analysis.alpha_per_look)
    seeds, frame, alpha = verdicts.chosen_look(looks, index)
    row = _row(frame, index)
    if not row.seeds or not row.baseline_seeds:
        return Judged(claim, row, Verdict.NOT_MEASURED, "", None, "", None, alpha)
    used = scores[(scores.env == claim.env) & (scores.seed.isin(seeds) if seeds is not None else True)]
    look = Look(claim.family, claim.env, claim.method, claim.baseline,
                tuple(sorted(int(s) for s in used[used.algo == claim.method].seed)),
                tuple(sorted(int(s) for s in used[used.algo == claim.baseline].seed)))
    standing, why = verdicts.standing(analysis, look, record.earlier_looks, record.looks_known)
    gain = claim.paper == "gain"
    verdict = {"better": Verdict.SUPPORTED if gain else Verdict.CONTRADICTED,
               "worse": Verdict.CONTRADICTED if gain else Verdict.SUPPORTED}.get(row.verdict, Verdict.NOT_RESOLVED)
    detail = ""
    if _below_untrained(record, claim, look):
        verdict, detail = Verdict.NOTHING_LEARNT, ("every run of both ends below its own untrained evaluation; "
                                                   f"the test would have said {row.verdict}")
    return Judged(claim, row, verdict, detail, standing, why, look, alpha)


def _row(frame: pd.DataFrame, index: int):
    """Row `index` of a `compare.family` frame as a named tuple (its fields the frame's columns)."""
    return next(frame.iloc[[index]].itertuples(index=False))


def _below_untrained(record: Record, claim: Claim, look: Look) -> bool:
    """Whether every run judged, of both methods, ends below its own step-0 evaluation: a comparison of two
    policies worse than the one they started from says nothing about learning."""
    evaluations, scores = record.planned(record.evaluations), record.planned(record.scores)
    at_zero = evaluations[(evaluations.env == claim.env) & (evaluations.step == 0)]
    start = at_zero.set_index(["algo", "seed"])["return_mean"]
    final = scores[scores.env == claim.env].set_index(["algo", "seed"])["score"]
    runs = [(claim.method, s) for s in look.seeds] + [(claim.baseline, s) for s in look.baseline_seeds]
    return all(run in start.index and run in final.index and final.loc[run] < start.loc[run] for run in runs)


def _method_text(holm: bool) -> str:
    return ("Published: the paper's Table 1 (Max Average Return at its budget; its TD3 row is the TD3 paper's, over "
            "10 trials), or a figure's ordering where the paper states one and Table 1 has no number (—). Measured: "
            "the final score of each run (the mean of its last three evaluations after the untrained one) at this "
            "experiment's budget, which is not the paper's statistic nor, in general, its budget: a verdict is about "
            "the final score at the budget it names. It compares the two methods' final scores (the difference of "
            "the means with a 95% bootstrap interval over seeds, and the Mann-Whitney rank test, its p exact (ties "
            "included: every split of the pooled scores counted)"
            + (" and adjusted by Holm's method over the claims of " if holm
               else ", not adjusted, the plan testing each claim alone: the claims of "))


def shows(record: Record) -> bool:
    return of_the_experiment(record) and bool(record.experiment.claims)


def write(record: Record, out: Path) -> Part:
    found = families(record)
    published = tables.published()
    several = len(found) > 1
    lines = ["## The paper's claims, one by one", "",
             _method_text(_holm(record)) + ("each table below, one family" if several else "this table")
             + "): *supported* where the interval lies on the claimed side of zero and the adjusted p < "
             f"{compare.ALPHA:g}, *contradicted* where it lies on the other side and the adjusted p < "
             f"{compare.ALPHA:g}, *not resolved* otherwise or where either method has fewer than "
             f"{compare.MIN_SEEDS} seeds (the smallest two-sided p that {compare.MIN_SEEDS} against {compare.MIN_SEEDS} "
             f"seeds can give is {compare.smallest_p(compare.MIN_SEEDS, compare.MIN_SEEDS):.2f}; tied scores "
             f"only raise it); *{Verdict.NOTHING_LEARNT}* where every run of both methods ends below its own "
             "untrained evaluation (counted neither way).", "", _standing_text(record), ""]
    for name, judged in found.items():
        if several:
            lines += [f"### {name} ({plural(len(judged), 'claim')})", ""]
        measured = pd.DataFrame([j.row for j in judged if j.verdict != Verdict.WAITING])
        if not measured.empty and not compare.family_can_resolve(measured):
            lines += [compare.cannot_resolve(measured, "test"), ""]
        lines += ["| claim (paper) | published | measured (final score, mean ± sample std) | difference [95% CI] | "
                  "P(method > baseline) | Mann-Whitney p (Holm) | verdict | standing |",
                  "|---|---|---|---|---|---|---|---|"]
        lines += [_claim_row(record, published, j) for j in judged]
        lines.append("")
    looks = list(record.earlier_looks)
    for judged in (j for family in found.values() for j in family if j.look is not None):
        looks = with_look(looks, judged.look)
    return Part(lines + _in_short(record), [verdicts.write_looks(out, looks)])


def _standing_text(record: Record) -> str:
    analysis = record.experiment.analysis
    if analysis is None:
        return ("*Standing:* this experiment declares no analysis plan, so every verdict is **exploratory**: its "
                "seeds and test were not fixed before its runs (a study that declares them, with `[analysis]` in its "
                "file, is judged only at its planned looks and its verdicts are confirmatory).")
    counts = ", ".join(str(len(seeds)) for seeds in planned_looks(analysis))
    registered = analysis.registered or "no date given"
    return (f"*Standing:* the analysis plan declared in the experiment file ({registered}): "
            f"seeds {', '.join(map(str, analysis.seeds))}, the {analysis.statistic} score, the {analysis.test} test, "
            f"α = {analysis.alpha:g} split over {plural(len(planned_looks(analysis)), 'look')} (at {counts} seeds a "
            f"method: α = {analysis.alpha_per_look:.4g} each), multiplicity {analysis.multiplicity}. A verdict is "
            "taken only at a planned look, on the plan's first seeds, and is **confirmatory** unless an earlier "
            "report read the claim on other seeds (`looks.json` records each look).")


def _claim_row(record: Record, published: pd.DataFrame, judged: Judged) -> str:
    """One claim's row of its table."""
    claim, r = judged.claim, judged.row
    name = record.task_names.get(claim.env, claim.env)
    method, baseline = record.md_names[claim.method], record.md_names[claim.baseline]
    rows = published[published.task == claim.env].set_index("method")
    text = lambda m: (f"{rows.loc[m, 'max_average_return']:g}" + ("" if pd.isna(rows.loc[m, 'std'])
                      else f" ± {rows.loc[m, 'std']:g}")) if m in rows.index else "—"
    said = f"{method} {'beats' if claim.paper == 'gain' else 'loses to'} {baseline} on {name}"
    if judged.verdict == Verdict.NOT_MEASURED:
        return f"| {said} | {text(method)} vs {text(baseline)} | {r.verdict} | | | | {Verdict.NOT_MEASURED} | |"
    if judged.verdict == Verdict.WAITING:
        return (f"| {said} | {text(method)} vs {text(baseline)} | withheld until the planned look | | | | "
                f"{Verdict.WAITING}: {judged.detail} | |")
    p_value = "—" if pd.isna(r.mann_whitney_p) else f"{r.mann_whitney_p:.3f} ({r.holm_p:.3f})"
    scope = f"final score at {record.budget_text(claim.env)}, {r.seeds} vs {plural(r.baseline_seeds, 'seed')}"
    if judged.alpha != compare.ALPHA:
        scope += f", α = {judged.alpha:.4g}"
    if identity.mixed_versions(run_versions(record), record.planned(record.done), claim.env, claim.method,
                               claim.baseline):
        scope += "; its runs were computed under more than one set of package versions or CPU kernels: see Code identity"
    detail = f"; {judged.detail}" if judged.detail else ""
    shown = compare.TOO_FEW_SEEDS if r.verdict == compare.TOO_FEW_SEEDS else judged.verdict
    return (f"| {said} | {text(method)} vs {text(baseline)} | {plus_minus(r.mean, r.std)} vs "
            f"{plus_minus(r.baseline_mean, r.baseline_std)} ({r.seeds} vs {plural(r.baseline_seeds, 'seed')}) | "
            f"{r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] | {r.p_improvement:.2f} | "
            f"{p_value} | **{shown}** ({scope}{detail}) | {judged.standing} ({judged.why}) |")


def _counted(judged: list[Judged]) -> str:
    """'2 contradicted, 3 supported, 15 not resolved; all 20 exploratory', or the two standings apart."""
    def counts(group: list[Judged]) -> str:
        tally = {v: sum(j.verdict == v for j in group) for v in dict.fromkeys(j.verdict for j in group)}
        return ", ".join(f"{n} {v}" for v, n in tally.items())
    standings = {s: [j for j in judged if j.standing == s] for s in Standing}
    unjudged = [j for j in judged if j.standing is None]
    parts = [f"{s} ({len(group)}): {counts(group)}" for s, group in standings.items() if group]
    if unjudged:
        parts.append(f"not judged ({len(unjudged)}): {counts(unjudged)}")
    if len(parts) == 1 and not unjudged:
        only = next(s for s, group in standings.items() if group)
        return f"{counts(judged)}; all {len(judged)} {only}"
    return "; ".join(parts)


def _scope(record: Record, family: pd.DataFrame) -> str:
    """What the claims' verdicts compared, in one phrase: the statistic, the budgets and the seeds."""
    claims = record.experiment.claims
    family = family[family.seeds.gt(0) & family.baseline_seeds.gt(0)] if not family.empty else family
    budgets = sorted({record.budget_text(env) for env in family.env}) if not family.empty else []
    seeds = sorted({f"{r.seeds} vs {r.baseline_seeds}" for r in family.itertuples()}) if not family.empty else []
    seeds_text = f"{' / '.join(seeds)} seeds" if seeds else "no claim judged yet on seeds of both methods"
    over = (f"the {plural(len(claims), 'claim')}" if len({c.family for c in claims}) == 1 else "each family of claims")
    adjustment = ("the rank test's p not adjusted (the plan tests each claim alone)" if not _holm(record)
                  else f"the rank test's p Holm-adjusted over {over}")
    return (f"the final score at {' / '.join(budgets) or 'the experiment budget'}, {seeds_text}, {adjustment}; the "
            "paper's claims are about the Max Average Return at its own budget")


def _holm(record: Record) -> bool:
    analysis = record.experiment.analysis
    return analysis is None or analysis.multiplicity == "holm"


def _in_short(record: Record) -> list[str]:
    """The verdicts counted (confirmatory and exploratory apart) with what they compared, and per pair of the
    claims the IQM of each method and P(method > baseline)."""
    names, found, summary = record.md_names, families(record), aggregates(record)
    judged = [j for family in found.values() for j in family]
    measured = [j.row for j in judged if j.verdict not in (Verdict.WAITING, Verdict.NOT_MEASURED)]
    family = pd.DataFrame(measured) if measured else pd.DataFrame(columns=compare.COLUMNS)
    lines = [f"**In short:** of the paper's {plural(len(judged), 'claim')} tested here ({_scope(record, family)}), "
             + _counted(judged) + "."]
    rows = summary.summary.set_index("algo") if not summary.summary.empty else None
    pairs = []
    for method, baseline in dict.fromkeys((c.method, c.baseline) for c in record.experiment.claims):
        if rows is None or method not in rows.index or baseline not in rows.index:
            continue
        iqm = lambda m: (f"{names[m]} {rows.loc[m, 'iqm']:.3f} [{rows.loc[m, 'ci_low']:.3f}, "
                         f"{rows.loc[m, 'ci_high']:.3f}] ({'IQM' if rows.loc[m, 'runs'] >= 4 else 'mean'} of "
                         f"{plural(int(rows.loc[m, 'runs']), 'run')})")
        p = summary.improvements.get((method, baseline))
        pairs.append(f"{iqm(method)} against {iqm(baseline)}"
                     + (f", P({names[method]} > {names[baseline]}) = {p:.2f} averaged over tasks" if p is not None
                        else ""))
    if pairs:
        lines.append("Over all their runs (final scores normalised per task between fixed points, 0 = a random policy "
                     "and 1 = a fixed reference, listed in the aggregate section; 95% stratified-bootstrap intervals; "
                     "0.5 is a tie for P): " + "; ".join(pairs) + ".")
    return [" ".join(lines), ""]
