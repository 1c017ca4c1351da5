"""Assemble a report directory from the results store: read only, never re-run anything.

What the report shows is the experiment's (`experiments/*.toml`): Table 1 per matrix block, the figures
it lists (each a row of panels), and the aggregate comparisons it names. Any other finished run of the
profile is listed in a table of its own, so a run outside the experiment is never silently dropped.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from suite.core.errors import UsageError
from suite.core.names import markdown_cell, one_line
from suite.envs.registry import env_spec, plan_env
from suite.matrix.experiment import Experiment
from suite.matrix.plan import planned_cells
from suite.methods.registry import algorithms
from suite.report import aggregate, compare, factorial, figures, identity, power, tables
from suite.run import store
from suite.run.provenance import git_commit
from suite.run.state import RunState


def _select(frame: pd.DataFrame, env: str, algo: str) -> pd.DataFrame:
    if frame.empty:
        return frame
    return frame[(frame.env == env) & (frame.algo == algo)]


def _display_names(experiment: Experiment, runs: pd.DataFrame) -> dict[str, str]:
    """Method → display name: the registry's, then the stored runs' own, then the experiment's; each one line
    (a stored name comes from a results directory somebody else may have written)."""
    display = {name: entry.display for name, entry in algorithms().items()}
    display.update({r.algo: r.display for r in runs.itertuples() if isinstance(r.display, str)})
    display.update({name: method.display for name, method in experiment.methods.items()})
    return {name: one_line(text) for name, text in display.items()}


def _x_of(envs) -> str:
    """What evaluation curves are aligned on: episodes where every environment is discrete, else steps."""
    return "episode" if all(env_spec(env).kind == "discrete" for env in envs) else "step"


KEY = ["profile", "env", "algo", "seed"]


def _read_stores(stores: list[Path], reader) -> pd.DataFrame:
    frames = [frame for frame in (reader(results) for results in stores) if not frame.empty]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _load_runs(stores: list[Path]) -> pd.DataFrame:
    """The runs of every store; a run (profile, env, method, seed) stored in two of them is refused by name,
    since the report could not say which one its numbers are from."""
    runs = _read_stores(stores, store.load_runs)
    twice = runs[runs.duplicated(KEY, keep=False)] if not runs.empty else runs
    if not twice.empty:
        copies = twice.groupby(KEY, sort=False)["path"].apply(list)
        first = copies.iloc[0]
        raise UsageError(f"the same run is in two of the results directories: {first[0]} and {first[1]}"
                         + (f" ({len(copies)} runs in all stored more than once)" if len(copies) > 1 else "")
                         + "; report them separately or remove one copy")
    return runs


@dataclass
class Stored:
    """What a report is written from, read from the stores once: every section reads it, none re-reads."""
    experiment: Experiment
    stores: list[Path]
    runs: pd.DataFrame              # the profile's stored runs at the planned budgets
    off_budget: pd.DataFrame        # the profile's runs at another budget: listed, never counted
    done: pd.DataFrame              # the finished ones of `runs`
    evaluations: pd.DataFrame       # of the finished runs
    episodes: pd.DataFrame
    scores: pd.DataFrame            # each finished run's final score (`aggregate.run_scores`)
    budgets: dict[str, int]         # the planned budget per task
    display: dict[str, str]         # method → its name in text and figures
    cell: dict[str, str]            # ... as a Markdown table cell
    env_names: dict[str, str]
    colours: dict[str, str]         # method → its colour in every figure

    def budget_text(self, env: str) -> str:
        """A task's planned budget with its unit, as every verdict and caption names it."""
        return f"{self.budgets[env]:,} {env_spec(env).budget_unit}"

    def planned(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The rows of the (env, method) pairs the experiment's matrix plans: a finished run of the same
        profile on another task (another experiment's, or a one-off run) must not enter its statistics."""
        pairs = pd.DataFrame(_planned_pairs(self.experiment), columns=["env", "algo"])
        return frame if frame.empty else frame.merge(pairs)


@dataclass
class Findings:
    """What the report computed from `Stored`, for the index to state."""
    cells_per_table: list[dict]                     # Table 1, one dict per table (`tables.joined`)
    written: list[Path] = field(default_factory=list)
    missing: dict[str, list[str]] = field(default_factory=dict)   # task → methods a figure has no run of
    reached: list[str] = field(default_factory=list)              # the episodes-to-maximum tables' lines
    aggregate: pd.DataFrame = field(default_factory=pd.DataFrame)
    improvements: dict = field(default_factory=dict)              # (method, baseline) → P(method > baseline)
    left_out: list[str] = field(default_factory=list)             # tasks without fixed normalisation points
    comparisons: pd.DataFrame = field(default_factory=pd.DataFrame)
    claims: dict[str, pd.DataFrame] = field(default_factory=dict)  # family → a row per claim, Holm over it
    speed: pd.DataFrame = field(default_factory=pd.DataFrame)
    factorial: list[str] = field(default_factory=list)
    power: list[str] = field(default_factory=list)
    others: str | None = None


def _read(stores: list[Path], experiment: Experiment) -> Stored:
    profile = experiment.profile.name
    runs = _load_runs(stores)
    if runs.empty or (runs.profile == profile).sum() == 0:
        profiles = sorted(set(runs.profile)) if not runs.empty else []
        raise UsageError(f"no runs of profile {profile!r} under {', '.join(map(str, stores))}; profiles there: "
                         f"{', '.join(profiles) or 'none'}")
    runs = runs[runs.profile == profile]
    budgets = {env: plan_env(env, experiment.profile).budget for env in experiment.envs()}
    planned = runs.env.map(budgets)
    off_budget = runs[planned.notna() & runs.budget.notna() & (runs.budget != planned)]
    runs = runs.drop(off_budget.index)
    done = runs[runs.state == RunState.DONE]
    keep = lambda frame: frame if frame.empty else frame.merge(done[KEY])
    evaluations = keep(_read_stores(stores, store.load_evaluations))
    episodes = keep(_read_stores(stores, store.load_episodes))
    scores = aggregate.run_scores(evaluations) if not evaluations.empty else pd.DataFrame(
        columns=["env", "algo", "seed", "score"])
    display = _display_names(experiment, runs)
    return Stored(experiment=experiment, stores=stores, runs=runs, off_budget=off_budget, done=done,
                  evaluations=evaluations, episodes=episodes, scores=scores, budgets=budgets, display=display,
                  cell={name: markdown_cell(text) for name, text in display.items()},
                  env_names={env: env_spec(env).display for env in set(runs.env) | set(experiment.envs())},
                  colours=figures.palette(experiment.method_names(), fixed=list(algorithms())))


def read_stored(results: Path | list[Path], experiment: Experiment) -> Stored:
    """What a report of `experiment` is computed from, read from one store or several."""
    stores = [Path(results)] if isinstance(results, (str, Path)) else [Path(r) for r in results]
    return _read(stores, experiment)


def build_report(results: Path | list[Path], experiment: Experiment, out: Path) -> list[Path]:
    """The report of `experiment` from one results store or several (read together as one: e.g. the stores
    that each learning check wrote)."""
    stores = [Path(results)] if isinstance(results, (str, Path)) else [Path(r) for r in results]
    stored = _read(stores, experiment)
    out.mkdir(parents=True, exist_ok=True)
    found = Findings(cells_per_table=_tables(stored, out))
    found.written += [out / name for name in ("table1.md", "table1.tex", "table1_published.md", "table1_published.tex",
                                              "table1.csv", "table1_published.csv")]
    _figures(stored, found, out)
    _statistics(stored, found, out)
    found.others = _other_runs(stored)
    (out / "README.md").write_text(_index(stored, found, out))
    found.written.append(out / "README.md")
    return found.written


def _tables(stored: Stored, out: Path) -> list[dict]:
    """Table 1 measured (Markdown, LaTeX, CSV) and published, written to `out`; the measured cells per table."""
    cells_per_table = tables.joined([tables.table1(stored.evaluations, block.envs, block.methods, _x_of(block.envs))
                                     for block in stored.experiment.matrix])
    cells = {key: cell for table in cells_per_table for key, cell in table.items()}
    for name, text in (("table1.md", "\n".join(tables.render(c, stored.cell, stored.env_names, "markdown")
                                               for c in cells_per_table)),
                       ("table1.tex", "\n".join(tables.render(c, stored.display, stored.env_names, "latex")
                                                for c in cells_per_table)),
                       ("table1_published.md", tables.render_published("markdown")),
                       ("table1_published.tex", tables.render_published("latex"))):
        (out / name).write_text(text)
    tables.cells_frame(cells, stored.display).to_csv(out / "table1.csv", index=False)
    tables.published().to_csv(out / "table1_published.csv", index=False)
    return cells_per_table


def _figures(stored: Stored, found: Findings, out: Path) -> None:
    """The experiment's figures, in its order; which methods each panel lacks."""
    display, colours, env_names = stored.display, stored.colours, stored.env_names

    def lacks(absent: dict[str, list[str]]) -> None:
        for env, names in absent.items():
            found.missing[env] = sorted(set(found.missing.get(env, [])) | set(names))

    for figure in stored.experiment.figures:
        path = out / figure.name
        if figure.kind == "final-scores":
            lacks(figures.final_scores_figure(
                [(env, env_names[env]) for env in figure.envs], stored.scores, list(figure.methods), display, colours,
                figure.title, {env: stored.budget_text(env) for env in figure.envs}, path))
        elif figure.kind == "episodes-to-max":
            env = figure.envs[0]
            to_max = stored.done[stored.done.env == env][["algo", "seed", "path"]].copy()
            to_max["episodes_to_max_return"] = pd.to_numeric(pd.Series(
                [store.read_status(Path(p)).get("episodes_to_max_return") for p in to_max.path], index=to_max.index,
                dtype=object))
            found.missing[env] = figures.cliffwalking_figure(
                {m: _select(stored.episodes, env, m) for m in figure.methods}, to_max, display, colours,
                env_spec(env).max_return, env_names[env], path)
            found.reached += _episodes_to_max_table(to_max, figure.methods, stored.cell, env_names[env],
                                                    env_spec(env).max_return)
        else:
            discrete = all(env_spec(env).kind == "discrete" for env in figure.envs)
            source = stored.episodes if discrete or figure.metric is not None else stored.evaluations
            panels = [(env, env_names[env]) for env in figure.envs]
            data = {env: {m: _select(source, env, m) for m in figure.methods} for env in figure.envs}
            lacks(figures.curves_figure(panels, data, display, colours, "discrete" if discrete else "continuous",
                                        figure.title, path, figure.metric))
        found.written += [path.with_suffix(".png"), path.with_suffix(".pdf")]


def _other_runs(stored: Stored) -> str | None:
    """Table 1 cells of finished runs of the profile that the experiment does not plan."""
    extra = sorted({(r.env, r.algo) for r in stored.done.itertuples()} - set(_planned_pairs(stored.experiment)))
    if not extra or stored.evaluations.empty:
        return None
    cells = {(env, method): tables.max_average_return(_select(stored.evaluations, env, method), _x_of([env]))
             for env, method in extra}
    return tables.render(cells, stored.cell, stored.env_names, "markdown")


def _planned_pairs(experiment: Experiment) -> list[tuple[str, str]]:
    return list(dict.fromkeys((env, m) for block in experiment.matrix for env in block.envs for m in block.methods))


def _statistics(stored: Stored, found: Findings, out: Path) -> None:
    """Beyond the paper, over the planned pairs only: the aggregate per kind of task (normalised scores, IQM,
    performance profiles), the per-task comparisons and the claims (each table one Holm family), the context and
    selection figures, speed, and the factorial."""
    experiment = stored.experiment
    evaluations, episodes, done, scores = (stored.planned(frame) for frame in
                                           (stored.evaluations, stored.episodes, stored.done, stored.scores))
    by_kind: dict[str, list[str]] = {}
    for name in experiment.method_names():
        by_kind.setdefault(experiment.methods[name].kind, []).append(name)
    per_kind = {}
    for kind, methods in by_kind.items():
        chosen = scores[scores.algo.isin(methods)] if not scores.empty else scores
        normalised, without = aggregate.normalise(chosen) if not chosen.empty else (chosen, [])
        found.left_out += without
        per_kind[kind] = (methods, normalised)
    top = max([1.0, *(n["normalised"].max() for _, n in per_kind.values() if not n.empty)])
    thresholds = np.linspace(0, top, 51)          # a score may pass the reference (1): the profile shows it
    groups, frames = {}, []
    for kind, (methods, normalised) in per_kind.items():
        if normalised.empty:
            groups[kind] = (pd.DataFrame(columns=["algo", "iqm", "ci_low", "ci_high"]), {})
            continue
        summary = aggregate.summary(normalised)
        summary.insert(0, "group", kind)
        frames.append(summary)
        groups[kind] = (summary, aggregate.performance_profile(normalised, thresholds))
        for better, baseline in experiment.compare:
            if better in methods and baseline in methods:
                found.improvements[better, baseline] = aggregate.probability_of_improvement(normalised, better,
                                                                                            baseline)
    found.aggregate = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    found.aggregate.to_csv(out / "aggregate.csv", index=False)
    raw = pd.concat([compare.per_task(scores, better, baseline) for better, baseline in experiment.compare],
                    ignore_index=True) if not scores.empty and experiment.compare else pd.DataFrame()
    found.comparisons = compare.adjusted(raw)     # the table's rows are one family
    found.comparisons.to_csv(out / "comparisons.csv", index=False)
    families = dict.fromkeys(c.family for c in experiment.claims)
    found.claims = {family: compare.family(scores, [(c.env, c.method, c.baseline) for c in experiment.claims
                                                    if c.family == family]) for family in families}
    scores.to_csv(out / "final_scores.csv", index=False)
    figures.aggregate_figure(groups, stored.display, stored.colours, thresholds, out / "fig_aggregate")
    found.written += [out / "aggregate.csv", out / "comparisons.csv", out / "final_scores.csv",
                      out / "fig_aggregate.png", out / "fig_aggregate.pdf"]
    context = _first_logging(experiment, episodes, figures.CONTEXT_COLUMNS)
    env_names = {env: env_spec(env).display for env in experiment.envs()}
    if context and figures.context_figure(episodes[episodes.algo == context], stored.display[context],
                                          out / "fig_context", env_names):
        found.written += [out / "fig_context.png", out / "fig_context.pdf"]
    selection = _selection_trace(stored.stores, done, experiment)
    if selection is not None:
        trace, row = selection
        figures.selection_figure(trace, f"{stored.display[row.algo]}: selection in episode {row.episode} of "
                                 f"{row.env}, seed {row.seed}", out / "fig_selection")
        found.written += [out / "fig_selection.png", out / "fig_selection.pdf"]
    found.speed = done.groupby("algo")["steps_per_second"].median().rename("median env steps/s").reset_index()
    found.speed.to_csv(out / "steps_per_second.csv", index=False)
    found.written.append(out / "steps_per_second.csv")
    found.power, written = power.section(experiment, scores, stored.stores, stored.cell, stored.env_names, out)
    found.written += written
    design = experiment.factorial
    if design is not None:
        found.factorial = factorial.section(design, scores, episodes, stored.cell,
                                            stored.budget_text(design.env))


def _without_updates(episodes: pd.DataFrame) -> list[str]:
    """The finished runs whose episodes.csv counts no gradient update (`updates` 0 at the end); runs that do
    not log the count (stored before every agent logged it) are not judged."""
    if episodes.empty or "updates" not in episodes:
        return []
    last = episodes.groupby(["env", "algo", "seed"])["updates"].max()
    return [f"{env}/{algo}/seed-{seed}" for (env, algo, seed), count in last.items() if count == 0]


def _first_logging(experiment: Experiment, episodes: pd.DataFrame, pattern) -> str | None:
    """The first method, in the experiment's order, whose episodes log a column that `pattern` matches (a
    method that has context switches to draw logs them; the report names no algorithm)."""
    if episodes.empty:
        return None
    columns = [c for c in episodes.columns if pattern.fullmatch(c)]
    for method in experiment.method_names():
        rows = episodes[episodes.algo == method]
        if columns and not rows.empty and rows[columns].notna().any().any():
            return method
    return None


def _selection_trace(stores: list[Path], done: pd.DataFrame, experiment: Experiment) -> tuple[pd.DataFrame, object] | None:
    """The last stored trace (the most trained agent) of the first finished run that stored traces, in the
    experiment's order of methods, then of environments."""
    traces = _read_stores(stores, store.list_traces)
    if traces.empty:
        return None
    traces = traces.merge(done[KEY])
    methods = {m: i for i, m in enumerate(experiment.method_names())}
    traces = traces[traces.algo.isin(methods)]
    if traces.empty:
        return None
    rank = {env: i for i, env in enumerate(experiment.envs())}
    traces = traces.assign(method_rank=traces.algo.map(methods), rank=traces.env.map(rank).fillna(len(rank)))
    row = traces.sort_values(["method_rank", "rank", "env", "seed", "episode"],
                             ascending=[True, True, True, True, False]).iloc[0]
    return pd.read_csv(row.path), row


def _claims_section(stored: Stored, found: Findings) -> list[str]:
    """Claim by claim: what the paper published, what was measured, and whether this budget supports it;
    then the verdicts counted and the aggregate of each compared pair, for a reader who wants the answer.
    Every verdict names what it compared: the statistic, the budget and the seeds."""
    experiment = stored.experiment
    if not experiment.claims:
        return []
    verdicts: list[str] = []
    published = tables.published()
    several = len(found.claims) > 1
    lines = ["## The paper's claims, one by one", "",
             "Published: the paper's Table 1 (Max Average Return at its budget; its TD3 row is the TD3 paper's, over "
             "10 trials), or a figure's ordering where the paper states one and Table 1 has no number (—). Measured: "
             "the final score of each run (the mean of its last three evaluations after the untrained one) at this "
             "experiment's budget, which is not the paper's statistic nor, in general, its budget: a verdict is about "
             "the final score at the budget it names. It compares the two methods' final scores (the difference of "
             "the means with a 95% bootstrap interval over seeds, and the Mann-Whitney rank test, its p exact (ties "
             "included: every split of the pooled scores counted) and adjusted by "
             "Holm's method over the claims of " + ("each table below, one family" if several else "this table")
             + "): *supported* where the interval lies on the claimed side of zero and the adjusted p < "
             f"{compare.ALPHA:g}, *contradicted* where it lies on the other side and the adjusted p < "
             f"{compare.ALPHA:g}, *not resolved* otherwise or where either method has fewer than "
             f"{compare.MIN_SEEDS} seeds (the smallest two-sided p that {compare.MIN_SEEDS} against {compare.MIN_SEEDS} "
             f"seeds can give is {compare.smallest_p(compare.MIN_SEEDS, compare.MIN_SEEDS):.2f}; tied scores "
             "only raise it).", ""]
    for name, family in found.claims.items():
        claims = [c for c in experiment.claims if c.family == name]
        if several:
            lines += [f"### {name} ({_plural(len(claims), 'claim')})", ""]
        if not compare.family_can_resolve(family):
            lines += [compare.cannot_resolve(family, "test"), ""]
        lines += ["| claim (paper) | published | measured (final score, mean ± sample std) | difference [95% CI] | "
                  "P(method > baseline) | Mann-Whitney p (Holm) | verdict |", "|---|---|---|---|---|---|---|"]
        for claim, r in zip(claims, family.itertuples()):
            lines.append(_claim_row(stored, published, claim, r, verdicts))
        lines.append("")
    return lines + _in_short(stored, found, verdicts)


def _claim_row(stored: Stored, published: pd.DataFrame, claim, r, verdicts: list[str]) -> str:
    """One claim's row of its table; its verdict appended to `verdicts`."""
    display, env_names = stored.cell, stored.env_names
    name = env_names.get(claim.env, claim.env)
    method, baseline = display[claim.method], display[claim.baseline]
    rows = published[published.env == name].set_index("method")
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
    scope = (f"final score at {stored.budget_text(claim.env)}, {r.seeds} vs "
             f"{_plural(r.baseline_seeds, 'seed')}")
    verdicts.append("not resolved" if verdict == compare.TOO_FEW_SEEDS else verdict)
    if identity.mixed_versions(stored.planned(stored.done), claim.env, claim.method, claim.baseline):
        scope += "; its runs were computed under more than one set of package versions or CPU kernels: see Code identity"
    spread = lambda mean, std: f"{mean:.1f}" + ("" if pd.isna(std) else f" ± {std:.1f}")
    return (f"| {said} | {text(method)} vs {text(baseline)} | {spread(r.mean, r.std)} vs "
            f"{spread(r.baseline_mean, r.baseline_std)} ({r.seeds} vs {_plural(r.baseline_seeds, 'seed')}) | "
            f"{r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] | {r.p_improvement:.2f} | "
            f"{p_value} | **{verdict}** ({scope}) |")


def _scope(stored: Stored, family: pd.DataFrame) -> str:
    """What the claims' verdicts compared, in one phrase: the statistic, the budgets and the seeds."""
    claims = stored.experiment.claims
    family = family[family.seeds.gt(0) & family.baseline_seeds.gt(0)] if not family.empty else family
    budgets = sorted({stored.budget_text(env) for env in family.env}) if not family.empty else []
    seeds = sorted({f"{r.seeds} vs {r.baseline_seeds}" for r in family.itertuples()}) if not family.empty else []
    return (f"the final score at {' / '.join(budgets) or 'the experiment budget'}, {' / '.join(seeds) or 'no'} seeds, "
            f"the rank test's p Holm-adjusted over "
            + (f"the {_plural(len(claims), 'claim')}" if len({c.family for c in claims}) == 1
               else "each family of claims") + "; the paper's "
            "claims are about the Max Average Return at its own budget")


def _in_short(stored: Stored, found: Findings, verdicts: list[str]) -> list[str]:
    """The verdicts counted with what they compared, and per pair of the claims the IQM of each method and
    P(method > baseline)."""
    experiment, display = stored.experiment, stored.cell
    family = pd.concat(found.claims.values(), ignore_index=True) if found.claims else pd.DataFrame()
    counts = {v: verdicts.count(v) for v in dict.fromkeys(verdicts)}
    lines = [f"**In short:** of the paper's {_plural(len(verdicts), 'claim')} tested here ({_scope(stored, family)}), "
             + ", ".join(f"{n} {v}" for v, n in counts.items()) + "."]
    aggregate_rows = found.aggregate.set_index("algo") if not found.aggregate.empty else None
    pairs = []
    for method, baseline in dict.fromkeys((c.method, c.baseline) for c in experiment.claims):
        if aggregate_rows is None or method not in aggregate_rows.index or baseline not in aggregate_rows.index:
            continue
        iqm = lambda m: (f"{display[m]} {aggregate_rows.loc[m, 'iqm']:.3f} [{aggregate_rows.loc[m, 'ci_low']:.3f}, "
                         f"{aggregate_rows.loc[m, 'ci_high']:.3f}] ({_iqm_name(aggregate_rows.loc[m, 'runs'])} of "
                         f"{aggregate_rows.loc[m, 'runs']} runs)")
        p = found.improvements.get((method, baseline))
        pairs.append(f"{iqm(method)} against {iqm(baseline)}"
                     + (f", P({display[method]} > {display[baseline]}) = {p:.2f} averaged over tasks" if p is not None
                        else ""))
    if pairs:
        lines.append("Over all their runs (final scores normalised per task between fixed points, 0 = a random policy "
                     "and 1 = a fixed reference, listed in the aggregate section; 95% stratified-bootstrap intervals; "
                     "0.5 is a tie for P): " + "; ".join(pairs) + ".")
    return [" ".join(lines), ""]


def _iqm_name(runs: int) -> str:
    """IQM, or the mean where there are too few runs to trim (under 4)."""
    return "IQM" if runs >= 4 else "mean"


def _final_scores_table(experiment: Experiment, scores: pd.DataFrame, display, env_names) -> list[str]:
    """Every finished run's final score, per task and method in the experiment's order: with 3-5 seeds a reader
    should see the seeds themselves, not only their mean (one seed that fails moves a mean a long way)."""
    if scores.empty:
        return []
    lines = ["", "### Each run's final score", "", "The mean of each run's last three evaluations, the number the "
             "comparisons above are computed from (also `final_scores.csv`).", "",
             "| task | method | final score per seed |", "|---|---|---|"]
    for env in experiment.envs():
        for method in experiment.method_names():
            runs = scores[(scores.env == env) & (scores.algo == method)].sort_values("seed")
            if not runs.empty:
                lines.append(f"| {env_names.get(env, env)} | {display[method]} | "
                             + ", ".join(f"seed {r.seed}: {r.score:.1f}" for r in runs.itertuples()) + " |")
    return lines


def _episodes_to_max_table(to_max: pd.DataFrame, methods, display, name: str, max_return: float) -> list[str]:
    """Per method: how many seeds reached the task's maximum training return, and after how many episodes."""
    lines = [f"### {name}: training episodes until the return first reached {max_return:g}", "",
             "| method | seeds that reached it | episodes, per seed (— never) |", "|---|---|---|"]
    for method in methods:
        runs = to_max[to_max.algo == method].sort_values("seed")
        values = ", ".join(f"{int(v)}" if pd.notna(v) else "—" for v in runs["episodes_to_max_return"])
        lines.append(f"| {display[method]} | {int(runs['episodes_to_max_return'].notna().sum())} of {len(runs)} | "
                     f"{values or 'no finished run'} |")
    return lines + [""]


def planned_runs(experiment: Experiment) -> list[tuple[str, str, int]]:
    """(env, method, seed) of every run the experiment's matrix plans, in its order (`plan.planned_cells`)."""
    return list(dict.fromkeys((env, method, seed) for _, env, method, seed in planned_cells(experiment)))


def _anchors_table(experiment: Experiment, env_names) -> list[str]:
    """The fixed 0 and 1 points of the experiment's tasks and where each comes from."""
    anchors = aggregate.references()
    rows = [f"| {env_names.get(env, env)} | {anchors.loc[env, 'zero_return']:g} | {anchors.loc[env, 'zero_source']} | "
            f"{anchors.loc[env, 'reference_return']:g} | {anchors.loc[env, 'reference_source']} |"
            for env in experiment.envs() if env in anchors.index]
    if not rows:
        return []
    return (["The normalisation's fixed points (the random policies: "
             f"{int(anchors['random_episodes'].iloc[0])} episodes each, seeds {anchors['random_seeds'].iloc[0]}, "
             f"measured at commit {str(anchors['measured_commit'].iloc[0])[:12]} by "
             "`scripts/measure_score_references.py`):", "",
             "| task | 0 | from | 1 | from |", "|---|---|---|---|---|"] + rows + [""])


def _plural(count: int, word: str) -> str:
    return f"{count} {word}" + ("" if count == 1 else "s")


def _index(stored: Stored, found: Findings, out: Path) -> str:
    """The report's README: what was measured and how, then every section in the order a reader needs it."""
    experiment, runs, display, env_names = stored.experiment, stored.runs, stored.cell, stored.env_names
    profile = experiment.profile
    commits = sorted(set(runs["commit"].dropna()))
    seeds = sorted(set(runs.seed))
    planned = planned_runs(experiment)
    planned_seeds = sorted({seed for _, _, seed in planned})
    done = stored.done
    planned_done = set(zip(done.env, done.algo, done.seed)) & set(planned)
    lines = [f"# Report: experiment `{experiment.name}`, profile `{profile.name}`", "",
             experiment.description.strip(), "",
             f"Profile `{profile.name}`: {profile.description}.", "",
             f"Generated {datetime.date.today().isoformat()} by `suite report` at commit {git_commit()}, from "
             f"{_plural(len(runs), 'stored run')} (commits of the runs: {', '.join(c[:12] for c in commits)}).",
             "", f"Finished: {len(planned_done)} of the experiment's {len(planned)} planned runs (the others are "
             "listed at the end).",
             "", f"Seeds planned: {', '.join(map(str, planned_seeds))}"
             + ("" if seeds == planned_seeds else f" (stored: {', '.join(map(str, seeds)) or 'none'})") + ". Budgets: "
             + "; ".join(f"{env_names.get(env, env)} {budget:,} {env_spec(env).budget_unit}"
                         for env, budget in stored.budgets.items()) + ".", "",
             "Every number in `table1.*` and every curve is **measured** by this suite. The block "
             "`table1_published.*` is the paper's Table 1 **as published** (\"over 5 trials\", 10⁶ steps, Reacher 10⁵, "
             "BipedalWalker 3.5·10⁵; on the MuJoCo tasks its DDPG and TD3 rows repeat the TD3 paper's numbers, which "
             "are over 10 trials; `suite/data/published_results.csv` in this repository), shown for comparison and never mixed with the measured "
             "numbers. A measured cell names its number of seeds and its budget where they differ from the paper's.",
             ""]
    lines += _claims_section(stored, found)
    lines += found.factorial
    lines += found.power
    lines += ["## Max Average Return (measured)", "", "\n".join(tables.render(c, display, env_names, "markdown") for c in found.cells_per_table),
              "## Max Average Return (published, the paper's Table 1)", "", tables.render_published("markdown"),
              "## Figures", "", "Each curve is the mean over seeds at every point all of its seeds reached, shaded ± "
              "one sample standard deviation across seeds (ddof 1, as in the tables; none with one seed), of the evaluation return on "
              "continuous tasks and of the training return, smoothed, on discrete ones; the legend gives each "
              "method's number of seeds.", ""]
    for figure in experiment.figures:
        lines += [f"### {figure.title}", ""]
        if figure.metric is not None:
            lines += [f"Not the return: episodes.csv's `{figure.metric}` per training episode, smoothed over "
                      f"{figures.SMOOTHING} episodes, by episode; a method whose runs do not log it is named in "
                      "its panel.", ""]
        lines += [f"![{figure.name}]({figure.name}.png) ([PDF]({figure.name}.pdf))", ""]
    lines += found.reached
    lines += ["## Beyond the paper: aggregate scores", "", aggregate.__doc__.strip().replace("\n", " "), "",
              "![aggregate](fig_aggregate.png) ([PDF](fig_aggregate.pdf))", ""]
    lines += _anchors_table(experiment, env_names)
    if not found.aggregate.empty:
        lines += ["| group | method | runs (n) | tasks | IQM (the mean where n < 4) | 95% CI |", "|---|---|---|---|---|---|"]
        lines += [f"| {r.group} | {display[r.algo]} | {r.runs} | {r.tasks} | {r.iqm:.3f}"
                  f"{'' if r.runs >= 4 else ' (mean)'} | [{r.ci_low:.3f}, {r.ci_high:.3f}] |"
                  for r in found.aggregate.itertuples()]
        lines.append("")
        if found.aggregate.groupby("group")["tasks"].nunique().gt(1).any():
            lines += ["The methods of a group were not all run on the same tasks: compare IQMs only between methods "
                      "with the same tasks (the per-task comparisons below set methods side by side on one task).", ""]
    if found.left_out:
        lines += [f"Left out of the aggregate (no fixed 0 and 1 points for it in suite/data/score_references.csv): "
                  f"{', '.join(env_names.get(e, e) for e in found.left_out)}.", ""]
    lines += [f"- P({display[better]} > {display[baseline]}): {'n/a (missing runs)' if p is None else f'{p:.3f}'}"
              for (better, baseline), p in found.improvements.items()]
    if not found.comparisons.empty:
        lines += ["", "### Per task: the difference of final scores", "", compare.__doc__.strip().replace("\n", " "),
                  f"The family here is this table's {_plural(len(found.comparisons), 'row')}.", ""]
        if not compare.family_can_resolve(found.comparisons):
            lines += [compare.cannot_resolve(found.comparisons, "test"), ""]
        lines += ["| task | method | baseline | seeds | mean ± sample std | baseline mean ± sample std | difference [95% CI] | "
                  "P(method > baseline) | Mann-Whitney p | Holm-adjusted p | verdict |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {env_names.get(r.env, r.env)} | {display[r.method]} | {display[r.baseline]} | "
                  f"{r.seeds} vs {r.baseline_seeds} | {r.mean:.1f} ± {r.std:.1f} | {r.baseline_mean:.1f} ± "
                  f"{r.baseline_std:.1f} | {r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] | "
                  f"{r.p_improvement:.2f} | {'—' if pd.isna(r.mann_whitney_p) else f'{r.mann_whitney_p:.3f}'} | "
                  f"{'—' if pd.isna(r.holm_p) else f'{r.holm_p:.3f}'} | {r.verdict} |"
                  for r in found.comparisons.itertuples()]
    lines += _final_scores_table(experiment, stored.planned(stored.scores), display, env_names)
    if out / "fig_context.png" in found.written:
        lines += ["", "### The context switches of Active Multi-step TD", "",
                  "![context](fig_context.png) ([PDF](fig_context.pdf))"]
    if out / "fig_selection.png" in found.written:
        lines += ["", "### The selection pattern of one Active Multi-step TD episode", "",
                  "![selection](fig_selection.png) ([PDF](fig_selection.pdf))"]
    if not found.speed.empty:
        lines += ["", "### Speed", "", "The median over each method's finished runs of the environment steps per second "
                  "of wall time that each run recorded (a run that shared its machine with others, as a study's runs "
                  "do, records less than it would alone; `benchmarks/` measures speed).", "",
                  "| method | median env steps/s |", "|---|---|"]
        lines += [f"| {display.get(r.algo, r.algo)} | {r[2]:.1f} |" for r in found.speed.itertuples()]
    lines.append("")
    if found.others:
        lines += ["## Other finished runs of this profile (not in the experiment)", "",
                  "Max Average Return, as in Table 1: a cell names its seeds, and its budget where it differs from "
                  "the paper's.", "", found.others]
    lines += identity.section(stored.planned(done), experiment.method_names(), experiment.envs(), display,
                              env_names)
    tests = [(c.env, c.method, c.baseline) for c in experiment.claims] + [
        (r.env, r.method, r.baseline) for r in found.comparisons.itertuples()]
    lines += identity.versions_section(stored.planned(done), tests, display, env_names)
    not_done = stored.planned(runs[runs.state != RunState.DONE])   # not another experiment's runs
    lines += ["## Missing, failed and excluded runs", ""]
    absent = [f"{env_names.get(env, env)}: {', '.join(methods)}" for env, methods in found.missing.items() if methods]
    for cells in found.cells_per_table:
        absent += [f"{env_names.get(env, env)} (Table 1): {display[m]}" for (env, m), c in cells.items()
                   if c is None and display[m] not in found.missing.get(env, [])]
    lines += [f"- no finished run: {entry}" for entry in absent] or ["- every panel has all its methods"]
    lines += [markdown_cell(f"- {r.env}/{r.algo}/seed-{r.seed}: {r.state}" + (f" ({r.reason})" if r.reason else ""))
              for r in not_done.itertuples()]
    lines += [f"- took no gradient update (its curve is the untrained policy's): {', '.join(runs)}"
              for runs in [_without_updates(stored.planned(stored.episodes))] if runs]
    every_stored = pd.concat([runs, stored.off_budget])
    started = set(zip(every_stored.env, every_stored.algo, every_stored.seed))
    not_started = [f"{env}/{method}/seed-{seed}" for env, method, seed in planned
                   if (env, method, seed) not in started]
    if not_started:
        lines.append(f"- not started ({len(not_started)}): {', '.join(not_started)}")
    lines += [f"- excluded: {r.env}/{r.algo}/seed-{r.seed} has a budget of {r.budget:,} {r.unit}, not the "
              f"profile's {stored.budgets[r.env]:,}" for r in stored.off_budget.itertuples()]
    lines += ["", "## Files", ""] + [f"- `{p.relative_to(out)}`" for p in found.written]
    return "\n".join(lines) + "\n"
