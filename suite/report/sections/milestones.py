"""Where an experiment names `milestones` (budget points, e.g. 10⁵ … 10⁶ steps): each claim's difference at
every one of them, with its interval, on the final score and on the paper's Max Average Return up to that
point, the published numbers beside them (labelled), and the curves over the whole budget with the
milestones marked. It answers whether a gap measured at a small budget closes at a larger one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.ticker import FuncFormatter, NullFormatter

from suite.report import aggregate, compare, figures, tables
from suite.report.metrics import of_method
from suite.report.record import Record
from suite.report.sections import Part, of_the_experiment
from suite.report.words import plural, plus_minus

COLUMNS = ["env", "method", "baseline", "milestone", "seeds", "baseline_seeds", "mean", "std", "baseline_mean",
           "baseline_std", "difference", "ci_low", "ci_high", "max_average_return", "baseline_max_average_return"]


def _scores_at(evaluations: pd.DataFrame, milestone: int) -> pd.Series:
    """Per seed, the final score of the run cut at `milestone`: the mean of its last evaluations up to it."""
    upto = evaluations[evaluations.step <= milestone]
    return upto.groupby("seed").apply(lambda c: aggregate.final_score(c["return_mean"], c["step"]),
                                      include_groups=False).dropna()


def table(record: Record) -> pd.DataFrame:
    """One row per claim (or compared pair, where there are no claims) and milestone."""
    experiment = record.experiment
    pairs = list(dict.fromkeys([(c.env, c.method, c.baseline) for c in experiment.claims]
                               + [(env, a, b) for a, b in experiment.compare for env in experiment.envs()]))
    rows = []
    for env, method, baseline in pairs:
        ours, theirs = of_method(record.evaluations, env, method), of_method(record.evaluations, env, baseline)
        if ours.empty or theirs.empty:
            continue
        reached = min(ours.step.max(), theirs.step.max())          # a milestone past the runs' last evaluation waits
        for milestone in (m for m in experiment.milestones if m <= reached):
            x, y = _scores_at(ours, milestone).to_numpy(), _scores_at(theirs, milestone).to_numpy()
            if not len(x) or not len(y):
                continue
            low, high = compare.difference_interval(x, y)
            best = [tables.max_average_return(frame[frame.step <= milestone]) for frame in (ours, theirs)]
            rows.append({"env": env, "method": method, "baseline": baseline, "milestone": milestone,
                         "seeds": len(x), "baseline_seeds": len(y), "mean": x.mean(), "std": compare.spread(x),
                         "baseline_mean": y.mean(), "baseline_std": compare.spread(y),
                         "difference": x.mean() - y.mean(), "ci_low": low, "ci_high": high,
                         "max_average_return": best[0].value if best[0] else np.nan,
                         "baseline_max_average_return": best[1].value if best[1] else np.nan})
    return pd.DataFrame(rows, columns=COLUMNS)


def _side(row) -> str:
    if row.ci_high < 0:
        return "below zero"
    if row.ci_low > 0:
        return "above zero"
    return "includes zero"


def _reading(rows: pd.DataFrame, names: dict[str, str]) -> str:
    """The gap at the first milestone against the gap at the last, said plainly."""
    first, last = rows.iloc[0], rows.iloc[-1]
    said = (f"{names[first.method]} − {names[first.baseline]}: {first.difference:+.0f} "
            f"[{first.ci_low:+.0f}, {first.ci_high:+.0f}] at {first.milestone:,} steps (interval {_side(first)}), "
            f"{last.difference:+.0f} [{last.ci_low:+.0f}, {last.ci_high:+.0f}] at {last.milestone:,} (interval "
            f"{_side(last)}; {last.seeds} vs {plural(last.baseline_seeds, 'seed')}, final scores)")
    before, after = _side(first), _side(last)
    if before == after:
        verdict = "the gap does not change side" + ("" if before == "includes zero" else ": it lasts")
    elif after == "includes zero":
        verdict = f"the gap {before} at the first milestone is not resolved at the last"
    else:
        verdict = f"the gap turns from {before} to {after}"
    return f"{said}: {verdict}. An interval over this few seeds is wide; it is a bootstrap interval, not a test."


def _figure(record: Record, rows: pd.DataFrame, path: Path) -> None:
    """(a) the evaluation curves over the whole budget, milestones dashed; (b) the difference at each milestone
    with its 95% bootstrap interval."""
    env, method, baseline = rows.iloc[0][["env", "method", "baseline"]]
    fig, axes = figures.plt.subplots(1, 2, figsize=(13.0, 4.8), gridspec_kw={"width_ratios": [3, 2]})
    ax = axes[0]
    figures.draw_curves(ax, {m: of_method(record.evaluations, env, m) for m in (method, baseline)}, record.names,
                        record.colours, figures.EVALUATION,
                        f"(a) {record.task_names[env]}: mean over seeds, shaded ± 1 sample std (cut to the seeds' "
                        "range)")
    ax.title.set_fontsize(10)
    ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:,.0f}"))
    figures.mark_milestones(ax, tuple(int(m) for m in rows.milestone))
    ax = axes[1]
    ax.errorbar(rows.milestone, rows.difference, yerr=[rows.difference - rows.ci_low, rows.ci_high - rows.difference],
                fmt="o", capsize=4, color=record.colours[method])
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(list(rows.milestone), [f"{m:,}" for m in rows.milestone], fontsize=8)
    ax.set_xlabel("milestone (environment steps)")
    ax.set_ylabel(f"final score: {record.names[method]} − {record.names[baseline]}")
    ax.set_title("(b) the difference at each milestone, 95% bootstrap interval", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    figures.save(fig, path)


def shows(record: Record) -> bool:
    return of_the_experiment(record) and bool(record.experiment.milestones)


def write(record: Record, out: Path) -> Part:
    found = table(record)
    found.to_csv(out / "milestones.csv", index=False)
    part = Part(["## The claims at each milestone", "",
                 "Each claim's two methods compared on the runs cut at each milestone: the final score there (the "
                 "mean of the last three evaluations up to it), the difference of the means with a 95% bootstrap "
                 "interval over seeds, and the Max Average Return up to it (the paper's statistic: the best point of "
                 "the seed-averaged curve). The published number is the paper's Table 1 at its own budget, "
                 "**as published**, never a measurement of this suite.", ""], [out / "milestones.csv"])
    if found.empty:
        return Part(part.lines + ["No claim has finished runs of both methods yet.", ""], part.files)
    published = tables.published()
    for (env, method, baseline), rows in found.groupby(["env", "method", "baseline"], sort=False):
        name, names = record.task_names[env], record.md_names
        shown = published[published.task == env].set_index("method")
        text = lambda m: (f"{shown.loc[record.names[m], 'max_average_return']:g} at "
                          f"{int(shown.loc[record.names[m], 'budget_steps']):,} steps"
                          if record.names[m] in shown.index else "—")
        part.lines += [f"### {name}: {names[method]} against {names[baseline]}", "",
                       f"Published (the paper's Table 1): {names[method]} {text(method)}, {names[baseline]} "
                       f"{text(baseline)}.", "",
                       "| milestone (steps) | seeds | final score, mean ± sample std | difference [95% CI] | "
                       "Max Average Return up to it |", "|---|---|---|---|---|"]
        part.lines += [f"| {r.milestone:,} | {r.seeds} vs {r.baseline_seeds} | {plus_minus(r.mean, r.std)} vs "
                       f"{plus_minus(r.baseline_mean, r.baseline_std)} | {r.difference:+.1f} [{r.ci_low:+.1f}, "
                       f"{r.ci_high:+.1f}] | {r.max_average_return:.1f} vs {r.baseline_max_average_return:.1f} |"
                       for r in rows.itertuples()]
        part.lines += ["", _reading(rows.reset_index(drop=True), names), ""]
    path = out / "fig_milestones"
    _figure(record, found[(found.env == found.env.iloc[0]) & (found.method == found.method.iloc[0])
                          & (found.baseline == found.baseline.iloc[0])].reset_index(drop=True), path)
    part.lines += ["![milestones](fig_milestones.png) ([PDF](fig_milestones.pdf))", ""]
    part.files += [path.with_suffix(".png"), path.with_suffix(".pdf")]
    return part
