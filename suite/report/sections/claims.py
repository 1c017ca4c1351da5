"""The paper's claims, one by one: what it published, what was measured, and whether this budget supports
it (each table one Holm family); then the verdicts counted and the aggregate of each claimed pair. Every
verdict names what it compared: the statistic, the budget and the seeds."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from suite.report import compare, identity, tables
from suite.report.record import Record
from suite.report.sections import Part
from suite.report.sections.aggregates import aggregates
from suite.report.sections.code_identity import run_versions
from suite.report.words import plural, plus_minus


def families(record: Record) -> dict[str, pd.DataFrame]:
    """Family → a row per claim of it, Holm over the family."""
    def compute(record: Record) -> dict[str, pd.DataFrame]:
        claims, scores = record.experiment.claims, record.planned(record.scores)
        return {family: compare.family(scores, [(c.env, c.method, c.baseline) for c in claims if c.family == family])
                for family in dict.fromkeys(c.family for c in claims)}
    return record.once("claims", compute)


def _method_text() -> str:
    return ("Published: the paper's Table 1 (Max Average Return at its budget; its TD3 row is the TD3 paper's, over "
            "10 trials), or a figure's ordering where the paper states one and Table 1 has no number (—). Measured: "
            "the final score of each run (the mean of its last three evaluations after the untrained one) at this "
            "experiment's budget, which is not the paper's statistic nor, in general, its budget: a verdict is about "
            "the final score at the budget it names. It compares the two methods' final scores (the difference of "
            "the means with a 95% bootstrap interval over seeds, and the Mann-Whitney rank test, its p exact (ties "
            "included: every split of the pooled scores counted) and adjusted by Holm's method over the claims of ")


def write(record: Record, out: Path) -> Part:
    experiment = record.experiment
    if not experiment.claims:
        return Part()
    found = families(record)
    verdicts: list[str] = []
    published = tables.published()
    several = len(found) > 1
    lines = ["## The paper's claims, one by one", "",
             _method_text() + ("each table below, one family" if several else "this table")
             + "): *supported* where the interval lies on the claimed side of zero and the adjusted p < "
             f"{compare.ALPHA:g}, *contradicted* where it lies on the other side and the adjusted p < "
             f"{compare.ALPHA:g}, *not resolved* otherwise or where either method has fewer than "
             f"{compare.MIN_SEEDS} seeds (the smallest two-sided p that {compare.MIN_SEEDS} against {compare.MIN_SEEDS} "
             f"seeds can give is {compare.smallest_p(compare.MIN_SEEDS, compare.MIN_SEEDS):.2f}; tied scores "
             "only raise it).", ""]
    for name, family in found.items():
        claims = [c for c in experiment.claims if c.family == name]
        if several:
            lines += [f"### {name} ({plural(len(claims), 'claim')})", ""]
        if not compare.family_can_resolve(family):
            lines += [compare.cannot_resolve(family, "test"), ""]
        lines += ["| claim (paper) | published | measured (final score, mean ± sample std) | difference [95% CI] | "
                  "P(method > baseline) | Mann-Whitney p (Holm) | verdict |", "|---|---|---|---|---|---|---|"]
        for claim, r in zip(claims, family.itertuples()):
            lines.append(_claim_row(record, published, claim, r, verdicts))
        lines.append("")
    return Part(lines + _in_short(record, verdicts))


def _claim_row(record: Record, published: pd.DataFrame, claim, r, verdicts: list[str]) -> str:
    """One claim's row of its table; its verdict appended to `verdicts`."""
    name = record.task_names.get(claim.env, claim.env)
    method, baseline = record.md_names[claim.method], record.md_names[claim.baseline]
    rows = published[published.task == claim.env].set_index("method")
    text = lambda m: (f"{rows.loc[m, 'max_average_return']:g}" + ("" if pd.isna(rows.loc[m, 'std'])
                      else f" ± {rows.loc[m, 'std']:g}")) if m in rows.index else "—"
    said = f"{method} {'beats' if claim.paper == 'gain' else 'loses to'} {baseline} on {name}"
    if not r.seeds or not r.baseline_seeds:
        verdicts.append("not measured yet")
        return f"| {said} | {text(method)} vs {text(baseline)} | {r.verdict} | | | | not measured yet |"
    claimed_better = claim.paper == "gain"
    verdict = {"better": "supported" if claimed_better else "contradicted",
               "worse": "contradicted" if claimed_better else "supported"}.get(r.verdict, r.verdict)
    p_value = "—" if pd.isna(r.mann_whitney_p) else f"{r.mann_whitney_p:.3f} ({r.holm_p:.3f})"
    scope = f"final score at {record.budget_text(claim.env)}, {r.seeds} vs {plural(r.baseline_seeds, 'seed')}"
    verdicts.append("not resolved" if verdict == compare.TOO_FEW_SEEDS else verdict)
    if identity.mixed_versions(run_versions(record), record.planned(record.done), claim.env, claim.method,
                               claim.baseline):
        scope += "; its runs were computed under more than one set of package versions or CPU kernels: see Code identity"
    return (f"| {said} | {text(method)} vs {text(baseline)} | {plus_minus(r.mean, r.std)} vs "
            f"{plus_minus(r.baseline_mean, r.baseline_std)} ({r.seeds} vs {plural(r.baseline_seeds, 'seed')}) | "
            f"{r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] | {r.p_improvement:.2f} | "
            f"{p_value} | **{verdict}** ({scope}) |")


def _scope(record: Record, family: pd.DataFrame) -> str:
    """What the claims' verdicts compared, in one phrase: the statistic, the budgets and the seeds."""
    claims = record.experiment.claims
    family = family[family.seeds.gt(0) & family.baseline_seeds.gt(0)] if not family.empty else family
    budgets = sorted({record.budget_text(env) for env in family.env}) if not family.empty else []
    seeds = sorted({f"{r.seeds} vs {r.baseline_seeds}" for r in family.itertuples()}) if not family.empty else []
    seeds_text = f"{' / '.join(seeds)} seeds" if seeds else "no finished runs of both methods yet"
    return (f"the final score at {' / '.join(budgets) or 'the experiment budget'}, {seeds_text}, "
            f"the rank test's p Holm-adjusted over "
            + (f"the {plural(len(claims), 'claim')}" if len({c.family for c in claims}) == 1
               else "each family of claims") + "; the paper's "
            "claims are about the Max Average Return at its own budget")


def _in_short(record: Record, verdicts: list[str]) -> list[str]:
    """The verdicts counted with what they compared, and per pair of the claims the IQM of each method and
    P(method > baseline)."""
    names, found, summary = record.md_names, families(record), aggregates(record)
    family = pd.concat(found.values(), ignore_index=True) if found else pd.DataFrame()
    counts = {v: verdicts.count(v) for v in dict.fromkeys(verdicts)}
    lines = [f"**In short:** of the paper's {plural(len(verdicts), 'claim')} tested here ({_scope(record, family)}), "
             + ", ".join(f"{n} {v}" for v, n in counts.items()) + "."]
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
