"""Assemble a report directory from the results store: read only, never re-run anything."""

from __future__ import annotations

import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from suite import store
from suite.algos import ALGORITHMS
from suite.errors import UsageError
from suite.provenance import git_commit
from suite.registry import environments, profiles
from suite.report import aggregate, figures, tables

DISCRETE_PANELS = [("CartPole-v1", "Cartpole"), ("Acrobot-v1", "Acrobot"), ("MountainCar-v0", "MountainCar")]
MUJOCO1 = [("HalfCheetah-v5", "Halfcheetah"), ("Hopper-v5", "Hopper"), ("Walker2d-v5", "Walker2d")]
MUJOCO2 = [("Ant-v5", "Ant"), ("Reacher-v5", "Reacher"), ("BipedalWalker-v3", "BipedalWalker")]
DISCRETE_METHODS = ["active-ac", "ac", "reinforce", "dqn"]
CONTINUOUS_METHODS = ["amtd", "td3", "ddpg"]


def _select(frame: pd.DataFrame, env: str, algo: str) -> pd.DataFrame:
    if frame.empty:
        return frame
    return frame[(frame.env == env) & (frame.algo == algo)]


def build_report(results: Path, profile: str, out: Path) -> list[Path]:
    runs = store.load_runs(results)
    if runs.empty or (runs.profile == profile).sum() == 0:
        profiles = sorted(set(runs.profile)) if not runs.empty else []
        raise UsageError(f"no runs of profile {profile!r} under {results}; profiles there: "
                         f"{', '.join(profiles) or 'none'}")
    runs = runs[runs.profile == profile]
    done = runs[runs.state == "done"]
    evaluations = store.load_evaluations(results)
    episodes = store.load_episodes(results)
    keep = lambda frame: frame if frame.empty else frame.merge(done[["profile", "env", "algo", "seed"]])
    evaluations, episodes = keep(evaluations), keep(episodes)
    display = {name: entry.display for name, entry in ALGORITHMS.items()}
    env_names = {env_id: spec.display for env_id, spec in environments().items()}
    written: list[Path] = []
    out.mkdir(parents=True, exist_ok=True)

    cells = tables.table1(evaluations)
    for name, text in (("table1.md", tables.render(cells, display, env_names, "markdown")),
                       ("table1.tex", tables.render(cells, display, env_names, "latex")),
                       ("table1_published.md", tables.render_published("markdown")),
                       ("table1_published.tex", tables.render_published("latex"))):
        (out / name).write_text(text)
        written.append(out / name)
    tables.cells_frame(cells, display).to_csv(out / "table1.csv", index=False)
    tables.published().to_csv(out / "table1_published.csv", index=False)
    written += [out / "table1.csv", out / "table1_published.csv"]

    missing: dict[str, list[str]] = {}
    data = lambda frame, panels, methods: {env: {m: _select(frame, env, m) for m in methods} for env, _ in panels}
    missing.update(figures.curves_figure(DISCRETE_PANELS, data(episodes, DISCRETE_PANELS, DISCRETE_METHODS), display,
                                         "discrete", "Discrete tasks", out / "fig_discrete"))
    missing.update(figures.curves_figure(MUJOCO1, data(evaluations, MUJOCO1, CONTINUOUS_METHODS), display,
                                         "continuous", "MuJoCo (1)", out / "fig_mujoco1"))
    missing.update(figures.curves_figure(MUJOCO2, data(evaluations, MUJOCO2, CONTINUOUS_METHODS), display,
                                         "continuous", "MuJoCo (2)", out / "fig_mujoco2"))
    cliff = "CliffWalking-v1"
    to_max = done[done.env == cliff][["algo", "seed", "path"]].copy()
    to_max["episodes_to_max_return"] = [store.read_status(Path(p)).get("episodes_to_max_return") for p in to_max.path]
    to_max["episodes_to_max_return"] = pd.to_numeric(to_max["episodes_to_max_return"])
    missing[cliff] = figures.cliffwalking_figure({m: _select(episodes, cliff, m) for m in DISCRETE_METHODS}, to_max,
                                                 display, environments()[cliff].max_return, out / "fig_cliffwalking")
    written += [out / f"{name}.{ext}" for name in ("fig_discrete", "fig_mujoco1", "fig_mujoco2", "fig_cliffwalking")
                for ext in ("png", "pdf")]
    beyond = _beyond_the_paper(results, evaluations, episodes, done, display, out)
    written += beyond.pop("files")
    (out / "README.md").write_text(_index(runs, profile, cells, display, env_names, missing, written, out, beyond))
    written.append(out / "README.md")
    return written


def _beyond_the_paper(results: Path, evaluations, episodes, done, display, out: Path) -> dict:
    thresholds = np.linspace(0, 1, 51)
    groups, improvements, frames = {}, {}, []
    for name, methods, discrete, pair in (("continuous", CONTINUOUS_METHODS, False, ("amtd", "td3")),
                                          ("discrete", DISCRETE_METHODS, True, ("active-ac", "ac"))):
        chosen = evaluations[evaluations.algo.isin(methods)] if not evaluations.empty else evaluations
        scores = aggregate.run_scores(chosen, episodes, discrete) if not chosen.empty else pd.DataFrame()
        if scores.empty:
            groups[name] = (pd.DataFrame(columns=["algo", "iqm", "ci_low", "ci_high"]), {})
            continue
        normalised = aggregate.normalise(scores)
        summary = aggregate.summary(normalised)
        summary.insert(0, "group", name)
        frames.append(summary)
        groups[name] = (summary, aggregate.performance_profile(normalised, thresholds))
        improvements[f"P({display[pair[0]]} > {display[pair[1]]})"] = aggregate.probability_of_improvement(
            normalised, *pair)
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    table.to_csv(out / "aggregate.csv", index=False)
    figures.aggregate_figure(groups, display, thresholds, out / "fig_aggregate")
    files = [out / "aggregate.csv", out / "fig_aggregate.png", out / "fig_aggregate.pdf"]
    amtd_episodes = episodes[episodes.algo == "amtd"] if not episodes.empty else episodes
    if figures.context_figure(amtd_episodes, out / "fig_context"):
        files += [out / "fig_context.png", out / "fig_context.pdf"]
    selection = _selection_trace(results, done)
    if selection is not None:
        trace, row = selection
        figures.selection_figure(trace, f"Active Multi-step TD: selection in episode {row.episode} of "
                                 f"{row.env}, seed {row.seed}", out / "fig_selection")
        files += [out / "fig_selection.png", out / "fig_selection.pdf"]
    speed = done.groupby("algo")["steps_per_second"].median().rename("median env steps/s").reset_index()
    speed.to_csv(out / "steps_per_second.csv", index=False)
    files.append(out / "steps_per_second.csv")
    return {"files": files, "aggregate": table, "improvements": improvements, "speed": speed}


SELECTION_ENVS = ["Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "InvertedPendulum-v5"]


def _selection_trace(results: Path, done: pd.DataFrame) -> tuple[pd.DataFrame, object] | None:
    """The last stored trace (the most trained agent) of the first finished amtd run, Hopper preferred."""
    traces = store.list_traces(results).merge(done[["profile", "env", "algo", "seed"]])
    traces = traces[traces.algo == "amtd"]
    if traces.empty:
        return None
    rank = {env: i for i, env in enumerate(SELECTION_ENVS)}
    traces = traces.assign(rank=traces.env.map(rank).fillna(len(rank)))
    row = traces.sort_values(["rank", "env", "seed", "episode"], ascending=[True, True, True, False]).iloc[0]
    return pd.read_csv(row.path), row


def _index(runs, profile, cells, display, env_names, missing, written, out, beyond) -> str:
    commits = sorted(set(runs["commit"]))
    budgets = runs.groupby(["env", "unit"])["budget"].max().reset_index()
    described = profiles().get(profile)
    lines = [f"# Report: profile `{profile}`", "",
             f"Profile `{profile}`: {described.description}." if described else f"Profile `{profile}`.", "",
             f"Generated {datetime.date.today().isoformat()} by `suite report` at commit {git_commit()}, from "
             f"{len(runs)} stored runs (commits of the runs: {', '.join(c[:12] for c in commits)}).",
             "", f"Seeds per run group: {', '.join(map(str, sorted(set(runs.seed))))}. Budgets: "
             + "; ".join(f"{r.env} {r.budget:,} {r.unit}" for r in budgets.itertuples()) + ".", "",
             "Every number in `table1.*` and every curve is **measured** by this suite. The block "
             "`table1_published.*` is the paper's Table 1 **as published** (its DDPG and TD3 rows are the TD3 "
             "paper's numbers, over 10⁶ steps, 5 trials), shown for comparison and never mixed with the measured "
             "numbers. A measured cell names its number of seeds and its budget where they differ from the paper's.",
             "", "## Max Average Return (measured)", "", tables.render(cells, display, env_names, "markdown"),
             "## Max Average Return (published, the paper's Table 1)", "", tables.render_published("markdown"),
             "## Figures", ""]
    for name, caption in (("fig_cliffwalking", "CliffWalking: episodes to reach the maximum return, smoothed return"),
                          ("fig_discrete", "CartPole, Acrobot, MountainCar: training return smoothed over 10 episodes"),
                          ("fig_mujoco1", "HalfCheetah, Hopper, Walker2d: mean evaluation return ± 1 std over seeds"),
                          ("fig_mujoco2", "Ant, Reacher, BipedalWalker: mean evaluation return ± 1 std over seeds")):
        lines += [f"### {caption}", "", f"![{name}]({name}.png) ([PDF]({name}.pdf))", ""]
    lines += ["## Beyond the paper: aggregate scores", "", aggregate.__doc__.strip().replace("\n", " "), "",
              "![aggregate](fig_aggregate.png) ([PDF](fig_aggregate.pdf))", ""]
    if not beyond["aggregate"].empty:
        lines += ["| group | method | runs | tasks | IQM | 95% CI |", "|---|---|---|---|---|---|"]
        lines += [f"| {r.group} | {display[r.algo]} | {r.runs} | {r.tasks} | {r.iqm:.3f} | "
                  f"[{r.ci_low:.3f}, {r.ci_high:.3f}] |" for r in beyond["aggregate"].itertuples()]
        lines.append("")
    lines += [f"- {name}: {'n/a (missing runs)' if p is None else f'{p:.3f}'}"
              for name, p in beyond["improvements"].items()]
    if out / "fig_context.png" in written:
        lines += ["", "### The context switches of Active Multi-step TD", "",
                  "![context](fig_context.png) ([PDF](fig_context.pdf))"]
    if out / "fig_selection.png" in written:
        lines += ["", "### The selection pattern of one Active Multi-step TD episode", "",
                  "![selection](fig_selection.png) ([PDF](fig_selection.pdf))"]
    lines += ["", "### Speed", "", "| method | median env steps/s |", "|---|---|"]
    lines += [f"| {display[r.algo]} | {r[2]:.1f} |" for r in beyond["speed"].itertuples()]
    lines.append("")
    not_done = runs[runs.state != "done"]
    lines += ["## Missing and failed runs", ""]
    absent = [f"{env_names.get(env, env)}: {', '.join(methods)}" for env, methods in missing.items() if methods]
    lines += [f"- no finished run: {entry}" for entry in absent] or ["- every panel has all its methods"]
    lines += [f"- {r.env}/{r.algo}/seed-{r.seed}: {r.state}" + (f" ({r.reason})" if r.reason else "")
              for r in not_done.itertuples()]
    lines += ["", "## Files", ""] + [f"- `{p.relative_to(out)}`" for p in written]
    return "\n".join(lines) + "\n"
