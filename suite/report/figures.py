"""The paper's figures from stored runs (matplotlib). A method without runs is marked missing on its
panel, never silently left out."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from suite.report.metrics import SPREAD_DDOF, mean_and_std, of_method  # noqa: E402
from suite.report.words import plural  # noqa: E402

SMOOTHING = 10
LETTERS = "abcdefgh"
"""Curves drawn on one axes that may coincide (the context figure's b2 and b3) differ in style, not only colour."""


TAB10_ORDER = (0, 1, 2, 3, 4, 5, 8, 9, 7, 6)
"""tab10 with its olive and cyan before its pink and grey: the seventh registered algorithm (DQN) drawn pink
beside the fifth (actor-critic) in purple read as one colour."""


def palette(methods: list[str], fixed: list[str] = ()) -> dict[str, str]:
    """One colour per method for every figure of a report: the i-th of `fixed` (the registered algorithms, in
    the registry's order) always takes the i-th colour, so that TD3 is the same colour in every report; every
    other method takes, in order, the colours no method of this report holds. No colour stands for two methods."""
    colours = [plt.get_cmap("tab10")(i) for i in TAB10_ORDER] + [plt.get_cmap("tab20")(2 * i + 1) for i in range(10)]
    chosen = {m: colours[i] for i, m in enumerate(fixed) if m in methods and i < len(colours)}
    free = [c for i, c in enumerate(colours) if c not in chosen.values()]
    for method in methods:
        if method not in chosen:
            chosen[method] = free.pop(0) if free else colours[len(chosen) % len(colours)]
    return {method: matplotlib.colors.to_hex(chosen[method]) for method in methods}


@dataclass(frozen=True)
class Plotted:
    """What a curves panel plots: its x and y columns and their labels."""
    x: str
    y: str
    xlabel: str
    ylabel: str


EVALUATION = Plotted("step", "return_mean", "environment steps", "average evaluation return")


def training(ylabel: str) -> Plotted:
    """Smoothed per-episode values (`smoothed_training`) by episode."""
    return Plotted("episode", "smoothed", "episode", ylabel)


def draw_curves(ax, curves: dict[str, pd.DataFrame], display: dict[str, str], colours: dict[str, str],
                plotted: Plotted, title: str, legend_columns: int = 2, returns: bool = True) -> None:
    """Mean ± std over seeds per method; the legend below the axes (it never covers a curve). Curves that
    coincide show only the one drawn last: the legend names it beside each one it hides, or a note says that
    every curve coincides. `returns`: the y axis is a return, kept to a readable span (`_keep_a_readable_span`)."""
    missing = [display[m] for m, frame in curves.items() if frame.empty]
    stats = {m: mean_and_std(frame, plotted.x, plotted.y) for m, frame in curves.items() if not frame.empty}
    hidden_under = {m: group[-1] for group in coinciding({m: s["mean"] for m, s in stats.items()})
                    for m in group[:-1]}
    for method, curve in stats.items():
        label = f"{display[method]} ({plural(int(curve['seeds'].iloc[0]), 'seed')}"
        if method in hidden_under and len(hidden_under) < len(stats) - 1:
            label += f"; under {display[hidden_under[method]]}"
        ax.plot(curve.index, curve["mean"], color=colours[method], label=label + ")")
        ax.fill_between(curve.index, band_low(curve), band_high(curve), color=colours[method], alpha=0.2)
    if missing:
        note = textwrap.fill("no finished run yet: " + "; ".join(missing), width=48)   # inside the axes
        ax.text(0.98, 0.03, note, transform=ax.transAxes, ha="right", va="bottom", color="crimson", fontsize=7,
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "crimson"})
    if len(stats) > 1 and len(hidden_under) == len(stats) - 1:
        ax.text(0.5, 0.92, "all curves coincide (nothing learnt yet to tell them apart)", transform=ax.transAxes,
                ha="center", fontsize=8, color="dimgrey", zorder=5,
                bbox={"facecolor": "white", "alpha": 0.9, "edgecolor": "none"})     # never crossed by a curve
    if stats and returns:
        _keep_a_readable_span(ax, np.concatenate([s["mean"].to_numpy() for s in stats.values()]))
    ax.set_title(title)
    ax.set_xlabel(plotted.xlabel)
    ax.set_ylabel(plotted.ylabel)
    if plotted.x == "episode":
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if len(missing) < len(curves):
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=legend_columns, frameon=False)
    ax.grid(alpha=0.3)


def mark_milestones(ax, milestones: tuple[int, ...]) -> None:
    """A dashed grey line at each milestone, named in the x label (set the label first)."""
    for milestone in milestones:
        ax.axvline(milestone, color="grey", ls="--", lw=0.8)
    if milestones:
        ax.set_xlabel(f"{ax.get_xlabel()} (dashed: {', '.join(f'{m:,}' for m in milestones)})")


def band_low(curve: pd.DataFrame) -> pd.Series:
    """The lower edge of a curve's band: mean − 1 sample std, never below the lowest seed (a return band that
    crossed what the task allows, CartPole below 0 or above 500, said nothing any run did)."""
    return np.maximum(curve["mean"] - curve["std"], curve["low"])


def band_high(curve: pd.DataFrame) -> pd.Series:
    return np.minimum(curve["mean"] + curve["std"], curve["high"])


def coinciding(curves: dict[str, pd.Series]) -> list[list[str]]:
    """Groups, in drawing order, of two or more curves equal at every point (the same x and, within float
    tolerance, the same y): on one axes only the last of a group shows."""
    groups: list[list[str]] = []
    for name, curve in curves.items():
        for group in groups:
            first = curves[group[0]]
            if first.index.equals(curve.index) and np.allclose(first.to_numpy(), curve.to_numpy()):
                group.append(name)
                break
        else:
            groups.append([name])
    return [group for group in groups if len(group) > 1]


MIN_SPAN = 0.05
"""A y-axis spans at least this fraction of the largest |return| shown (and at least 1): a 0.2-wide range
around −100 (BipedalWalker at the smoke budget) made float noise look like learning."""


def _keep_a_readable_span(ax, values: np.ndarray) -> None:
    low, high = ax.get_ylim()
    least = max(1.0, MIN_SPAN * float(np.nanmax(np.abs(values)))) if values.size else 1.0
    if high - low < least:
        middle = (high + low) / 2
        ax.set_ylim(middle - least / 2, middle + least / 2)


def smoothed_training(episodes: pd.DataFrame, column: str = "return") -> pd.DataFrame:
    """`column` of episodes.csv as `smoothed`: its running mean over SMOOTHING episodes, per seed."""
    frame = episodes.sort_values(["seed", "episode"]).copy()
    frame["smoothed"] = frame.groupby("seed")[column].transform(lambda r: r.rolling(SMOOTHING, min_periods=1).mean())
    return frame


def spread_note(seed_counts: set[int]) -> str:
    """The line under a curves figure's title that says what its bands are, from each curve's number of seeds
    (an experiment's title cannot know: the same figure is drawn from one seed or from five)."""
    if not seed_counts:
        return ""
    if seed_counts == {1}:
        return "\n(one seed each: no spread to show)"
    if min(seed_counts) > 1:
        return "\n(shaded: ± 1 sample std over seeds, cut to the seeds' own range)"
    return "\n(shaded: ± 1 sample std over seeds, cut to the seeds' own range, where a method has more than one)"


def curves_figure(panels: list[tuple[str, str]], data: dict[str, dict[str, pd.DataFrame]], display: dict[str, str],
                  colours: dict[str, str], kind: str, suptitle: str, path: Path,
                  metric: str | None = None, milestones: tuple[int, ...] = ()) -> None:
    """One row of panels (a), (b), (c): evaluation curves (continuous) or smoothed training returns (discrete);
    with `metric`, that per-episode column of episodes.csv instead of the return, smoothed, by episode, on
    either kind, a method whose runs do not record it named in the panel, not drawn as missing runs.
    `milestones` (the experiment's budget points) are dashed on every panel whose x axis is environment steps,
    so that a curve over the whole budget shows where a smaller budget would have stopped."""
    single = len(panels) == 1
    # one panel: wider, its legend in one column under it (two columns of long names squeezed the axes)
    fig, axes = plt.subplots(1, len(panels), figsize=(7.0, 6.0) if single else (5.2 * len(panels), 4.8))
    seeds = set()
    column = metric or "return"
    for letter, ax, (env, name) in zip(LETTERS, np.atleast_1d(axes), panels):
        title = name if len(panels) == 1 else f"({letter}) {name}"     # one panel needs no letter
        if kind == "continuous" and metric is None:
            drawn = data[env]
            draw_curves(ax, drawn, display, colours, EVALUATION, title, 1 if single else 2)
            mark_milestones(ax, milestones)
        else:
            drawn = {m: f for m, f in data[env].items() if f.empty or (column in f and f[column].notna().any())}
            smoothed = {m: smoothed_training(f, column) if not f.empty else f for m, f in drawn.items()}
            ylabel = f"{metric or 'training return'} (smoothed over {SMOOTHING})"
            draw_curves(ax, smoothed, display, colours, training(ylabel), title, 1 if single else 2,
                        returns=metric is None)
            unrecorded = [display[m] for m in data[env] if m not in drawn]
            if unrecorded:
                ax.text(0.98, 0.97, textwrap.fill(f"not recorded by: {'; '.join(unrecorded)}", width=48),
                        transform=ax.transAxes, ha="right", va="top", color="dimgrey", fontsize=7,
                        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "dimgrey"})
        seeds |= {int(f["seed"].nunique()) for f in drawn.values() if not f.empty}
    fig.suptitle(suptitle + spread_note(seeds))
    fig.tight_layout()
    save(fig, path)


def cliffwalking_figure(episodes: dict[str, pd.DataFrame], to_max: pd.DataFrame, display: dict[str, str],
                        colours: dict[str, str], max_return: float, name: str, path: Path) -> None:
    """(a) episodes to reach the maximum return, mean ± std over seeds; (b) per seed; (c) smoothed return.
    Where no run reached the maximum, (a) and (b) would be empty axes: the figure is the curves alone, and the
    report's table of episodes to the maximum says that none reached it."""
    smoothed = {m: smoothed_training(f) if not f.empty else f for m, f in episodes.items()}
    ylabel = f"training return (smoothed over {SMOOTHING}; exploring)"
    if to_max["episodes_to_max_return"].isna().all():
        fig, ax = plt.subplots(figsize=(7.0, 6.0))
        draw_curves(ax, smoothed, display, colours, training(ylabel),
                    f"{name}: smoothed training return\n"
                    f"(no run reached a training return of {max_return:g})", 1)
        _cut_first_episodes(ax, smoothed)
        fig.tight_layout()
        save(fig, path)
        return
    fig, axes = plt.subplots(1, 3, figsize=(15.6, 4.8))
    methods = list(episodes)
    labels = [textwrap.fill(display[m], 16) for m in methods]      # long variant names on several lines
    ax = axes[0]
    for i, method in enumerate(methods):
        reached = to_max[to_max.algo == method]["episodes_to_max_return"].dropna()
        total = int((to_max.algo == method).sum())
        if len(reached):
            ax.bar(i, reached.mean(), yerr=reached.std(ddof=SPREAD_DDOF), capsize=4, color=colours[method])
        ax.text(i, 0, f"{len(reached)}/{total} seeds\nreached", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(methods)), labels, fontsize=8)
    ax.set_xlim(-0.6, len(methods) - 0.4)
    ax.set_ylabel(f"episodes to a training return of {max_return:g}")
    ax.set_title("(a) episodes to reach the maximum return")
    ax = axes[1]
    for i, method in enumerate(methods):
        values = to_max[to_max.algo == method]["episodes_to_max_return"]
        ax.scatter(np.full(values.notna().sum(), i), values.dropna(), zorder=3, color=colours[method])
        never = int(values.isna().sum())
        if never:
            ax.text(i, 0.92, f"{never} never", ha="center", color="crimson", fontsize=8,
                    transform=ax.get_xaxis_transform())
    ax.set_xticks(range(len(methods)), labels, fontsize=8)
    ax.set_xlim(-0.6, len(methods) - 0.4)
    ax.set_ylabel("episodes, per seed")
    ax.set_title("(b) per seed")
    ax.grid(alpha=0.3)
    draw_curves(axes[2], smoothed, display, colours, training(ylabel), f"(c) {name}")
    _cut_first_episodes(axes[2], smoothed)
    fig.suptitle(name)
    fig.tight_layout()
    save(fig, path)


EARLY_EPISODES = 50
"""Episodes a training-return axis may leave below its lower edge (said on the axes)."""


def _cut_first_episodes(ax, smoothed: dict[str, pd.DataFrame]) -> None:
    """The y-axis from the smoothed returns after the first EARLY_EPISODES (a few raw, exploring episodes:
    CliffWalking's first ones fall to −2,800 where the learnt ones end near −20), saying where it was cut."""
    later = [f.loc[f["episode"] >= EARLY_EPISODES, "smoothed"] for f in smoothed.values() if not f.empty]
    later = pd.concat(later) if later else pd.Series(dtype=float)
    if later.empty:
        return
    low, high = ax.get_ylim()
    floor = float(later.min())
    if floor > low:
        margin = 0.05 * (high - floor)
        ax.set_ylim(floor - margin, high)
        ax.text(0.98, 0.5, f"axis cut at {floor - margin:.0f}:\nthe first {EARLY_EPISODES} episodes go lower",
                transform=ax.transAxes, fontsize=7, color="dimgrey", ha="right")


def save(fig, path: Path) -> None:
    """PNG and PDF; the PDF without its creation date, so that a report regenerated from the same runs is the
    same bytes and git shows only the figures that changed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # "tight": the saved canvas grows to hold a long title or legend (a one-panel figure clipped both)
    fig.savefig(path.with_suffix(".png"), dpi=150, bbox_inches="tight")      # 8-pt legends stay legible
    fig.savefig(path.with_suffix(".pdf"), bbox_inches="tight", metadata={"CreationDate": None})
    plt.close(fig)


def aggregate_figure(groups: dict[str, tuple[pd.DataFrame, dict[str, np.ndarray]]], display: dict[str, str],
                     colours: dict[str, str], thresholds: np.ndarray, path: Path, order: list[str] = ()) -> None:
    """Per group of tasks, one row: IQM of normalised scores with 95% CIs, and the performance profiles, the
    methods in `order` (the experiment's) top to bottom and in the legend. A method run on fewer of the
    group's tasks than the others is drawn hollow and dashed and its task count named, so that it is not read
    against the others on equal terms; profiles that coincide say which one hides which."""
    rank = {m: i for i, m in enumerate(order)}
    fig, axes = plt.subplots(len(groups), 2, figsize=(12.0, 4.6 * len(groups)), squeeze=False)
    for column, (name, (summary, profiles)) in enumerate(groups.items()):
        summary = summary.assign(rank=summary["algo"].map(rank).fillna(len(rank))).sort_values(
            ["rank", "algo"], ascending=False) if not summary.empty else summary    # the first method on top
        profiles = dict(sorted(profiles.items(), key=lambda item: (rank.get(item[0], len(rank)), item[0])))
        ax = axes[column, 0]
        all_tasks = int(summary["tasks"].max()) if not summary.empty else 0
        partial = {r.algo for r in summary.itertuples() if r.tasks < all_tasks}
        if summary.empty:
            ax.text(0.5, 0.5, "missing: no finished runs", transform=ax.transAxes, ha="center", color="crimson")
        for i, row in enumerate(summary.itertuples()):
            ax.errorbar(row.iqm, i, xerr=[[row.iqm - row.ci_low], [row.ci_high - row.iqm]], fmt="o", capsize=4,
                        color=colours[row.algo], mfc="white" if row.algo in partial else colours[row.algo])
        # the counts say which IQMs are comparable: an ablation run on one task is not set against three tasks
        ax.set_yticks(range(len(summary)), [f"{display[r.algo]}\n({plural(r.tasks, 'task')}, {plural(r.runs, 'run')})"
                                            + ("; the mean" if r.runs < 4 else "") for r in summary.itertuples()],
                      fontsize=9)
        low = min([0.0, *summary["ci_low"]]) if not summary.empty else 0.0
        high = max([1.0, *summary["ci_high"]]) if not summary.empty else 1.0
        ax.set_xlim(low - 0.05, high + 0.05)
        ax.set_xlabel("IQM of normalised score (95% stratified bootstrap CI)")
        single = not summary.empty and (summary["runs"] == summary["tasks"]).all()
        ax.set_title(f"({LETTERS[2 * column]}) {name} tasks: interquartile mean"
                     + ("\n(one seed per task: the interval has no width)" if single else "")
                     + (f"\n(hollow: on fewer than the group's {all_tasks} tasks)" if partial else ""), fontsize=10)
        ax.grid(alpha=0.3)
        ax = axes[column, 1]
        tasks = dict(zip(summary["algo"], summary["tasks"])) if not summary.empty else {}
        hidden_under = {m: group[-1] for group in coinciding({m: pd.Series(f, index=thresholds)
                                                              for m, f in profiles.items()}) for m in group[:-1]}
        for algo, fractions in profiles.items():
            label = display[algo] + (f" ({plural(tasks[algo], 'task')} only)" if algo in partial else "")
            if algo in hidden_under:
                label += f" (under {display[hidden_under[algo]]}: the same profile)"
            ax.plot(thresholds, fractions, color=colours[algo], ls="--" if algo in partial else "-", label=label)
        if not profiles:
            ax.text(0.5, 0.5, "missing: no finished runs", transform=ax.transAxes, ha="center", color="crimson")
        ax.set_xlabel("normalised score τ (lines meet at 0 where no run of them scores above τ)")
        ax.set_ylabel("fraction of runs with score > τ")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"({LETTERS[2 * column + 1]}) {name} tasks: performance profile", fontsize=10)
        if profiles:      # below the axes: inside, it covered the curves
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=1, frameon=False)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, path)


def final_scores_figure(panels: list[tuple[str, str]], scores: pd.DataFrame, methods: list[str],
                        display: dict[str, str], colours: dict[str, str], suptitle: str, budget: dict[str, str],
                        path: Path) -> None:
    """Per task, every run's final score as a point per seed, with each method's mean ± sample std: many
    variants on one task read apart here, where their overlapping curve bands could not."""
    fig, axes = plt.subplots(1, len(panels), figsize=(max(6.0, 1.3 * len(methods) + 2.0) * len(panels), 4.8),
                             squeeze=False)
    labels = [textwrap.fill(display[m], 16) for m in methods]
    for letter, ax, (env, name) in zip(LETTERS, axes[0], panels):
        for i, method in enumerate(methods):
            values = of_method(scores, env, method)["score"].to_numpy(dtype=float)
            if not len(values):
                ax.text(i, 0.03, "no run", transform=ax.get_xaxis_transform(), ha="center", color="crimson",
                        fontsize=8)
                continue
            jitter = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
            ax.scatter(i + jitter, values, color=colours[method], zorder=3, s=22)
            spread = values.std(ddof=SPREAD_DDOF) if len(values) > 1 else 0.0
            ax.errorbar(i + 0.3, values.mean(), yerr=spread, fmt="_", color=colours[method], capsize=5, ms=14)
            ax.text(i, 1.0, f"{len(values)} seeds", transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    fontsize=8)
        ax.set_xticks(range(len(methods)), labels, fontsize=8)
        ax.set_xlim(-0.6, len(methods) - 0.3)
        ax.set_ylabel("final score (mean of the last three evaluations)")
        ax.set_title((name if len(panels) == 1 else f"({letter}) {name}") + f", {budget[env]}\n", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(suptitle + "\n(points: one per seed; bars: mean ± sample std)", fontsize=11)
    fig.tight_layout()
    save(fig, path)
