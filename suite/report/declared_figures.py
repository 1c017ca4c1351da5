"""The figures an agent declares (its FIGURE_COLUMNS; sections/agent_figures.py puts them in the report):
amtd's context switches over training and the selection pattern of one episode. The paper's own figures
are in figures.py, whose drawing conventions these follow."""

from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from suite.report.figures import LETTERS, SMOOTHING, plt, save
from suite.report.words import plural

LINESTYLES = ("-", "--", ":", "-.")
GRID_POINTS = 200


def seed_mean_on_grid(runs: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray, int]:
    """The mean over seeds of each seed's own rolling mean of `column` (over SMOOTHING episodes), each seed
    interpolated onto one grid of environment steps over the span that every seed covers: the seeds' episodes
    end at different steps, so a mean taken per step would average almost nothing (or interleave seeds)."""
    per_seed = []
    for _, run in runs.groupby("seed"):
        series = run.sort_values("step").set_index("step")[column].dropna()
        if len(series):
            per_seed.append(series.rolling(SMOOTHING, min_periods=1).mean())
    if not per_seed:
        return np.array([]), np.array([]), 0
    start, stop = max(s.index[0] for s in per_seed), min(s.index[-1] for s in per_seed)
    if stop <= start:
        grid = np.array([float(start)])
    else:
        grid = np.linspace(start, stop, GRID_POINTS)
    values = np.stack([np.interp(grid, s.index.to_numpy(dtype=float), s.to_numpy(dtype=float)) for s in per_seed])
    return grid, values.mean(axis=0), len(per_seed)


def context_figure(episodes: pd.DataFrame, method: str, path: Path, env_names: dict[str, str] | None = None,
                   pattern: str = r"context/b\d+_on") -> list[str]:
    """The fraction of each backup b_j switched on over training (the episodes.csv columns `pattern` matches,
    as the method's agent declares them), mean over seeds per environment, one panel per environment in the
    order of `env_names` (the experiment's); environments whose runs have not updated yet are named, not drawn
    empty. Returns the environments drawn (none: no figure written)."""
    env_names = env_names or {}
    columns = sorted(c for c in episodes.columns if re.fullmatch(pattern, c))
    if episodes.empty or not columns:
        return []
    present = set(episodes["env"])
    envs = [env for env in env_names if env in present] + sorted(present - set(env_names))   # the experiment's order
    drawn = [env for env in envs if episodes.loc[episodes.env == env, columns].notna().any().any()]
    if not drawn:
        return []
    ncols = min(4, len(drawn))
    nrows = math.ceil(len(drawn) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 4.0 * nrows), squeeze=False)
    for letter, ax, env in zip(LETTERS, axes.flat, drawn):
        runs = episodes[episodes.env == env]
        for style, column in zip(LINESTYLES * len(columns), columns):
            steps, mean, seeds = seed_mean_on_grid(runs, column)
            if not seeds:
                continue
            j = re.findall(r"\d+", column)[-1]
            ax.plot(steps, mean, ls=style, marker="o" if len(steps) < SMOOTHING else None,
                    label=f"b{j}: the {j}-step return kept in the target ({plural(seeds, 'seed')})")
            if len(steps) == 1:
                ax.set_xlim(steps[0] * 0.5, steps[0] * 1.5 + 1)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("fraction of sampled backups switched on")
        ax.set_title(f"({letter}) {env_names.get(env, env)}")
        ax.legend(fontsize=8, loc="lower left")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(drawn):]:
        ax.set_visible(False)
    waiting = [env_names.get(env, env) for env in envs if env not in drawn]
    title = textwrap.fill(f"{method}: how often the context classifier keeps each n-step return in the averaged "
                          "target (b_j = 1: kept; the 1-step return is always kept; mean over seeds)", 60 * ncols)
    fig.suptitle(title + (f"\n(no update yet, so nothing to show: {', '.join(waiting)})" if waiting else ""),
                 fontsize=10)
    fig.tight_layout()
    save(fig, path)
    return drawn


ZOOM_INTERVALS = 12


def selection_figure(trace: pd.DataFrame, title: str, path: Path) -> None:
    """The selection pattern of one amtd episode (the paper's Figure "adaptive", from real data): (a) the score
    N(δ²) + β·N(policy term) of every step with the kept step of each interval marked, and how often the kept
    step is the argmax of each term alone; (b) the first intervals up close, the score split into its two
    shares, interval boundaries drawn."""
    trace = trace.sort_values("t")
    interval = int(trace["interval"].iloc[0])
    kept = trace[trace["selected"].astype(bool)]
    chunk = trace["t"] // interval
    agree = {}
    warm_intervals = int((trace.groupby(chunk)["policy_term"].max() <= 1e-12).sum())   # no policy term there
    for name, column in (("δ²", "td_term"), ("policy term", "policy_term")):
        informative = (trace.groupby(chunk)[column].max() > 1e-12).to_numpy()
        if informative.any():
            hits = trace.groupby(chunk)[column].idxmax().to_numpy() == kept.index.to_numpy()
            agree[name] = float(hits[informative].mean())
    normalised = "td_score" in trace          # traces stored before the normalised score hold the raw sum only
    td_share = trace["td_score"] if normalised else trace["td_term"]
    policy_share = trace["policy_score"] if normalised else trace["score"] - trace["td_term"]
    names = ("N(δ²)", "β·N(policy term)") if normalised else ("δ²", "β·policy term (raw sum)")
    fig, axes = plt.subplots(1, 2, figsize=(13.0, 4.4), gridspec_kw={"width_ratios": [3, 2]})
    ax = axes[0]
    ax.plot(trace["t"], trace["score"], lw=0.8, color="tab:blue", label="score of every step")
    ax.scatter(kept["t"], kept["score"], s=12, color="crimson", zorder=3,
               label=f"kept: argmax of each interval (K={interval})")
    ax.set_xlabel("time step t of the episode")
    ax.set_ylabel(f"score {names[0]} + {names[1]}")
    ax.set_title(f"(a) {len(kept)} of {len(trace)} steps kept; the kept step is the argmax of\n"
                 + ", ".join(f"{name} in {share:.0%}" for name, share in agree.items())
                 + f" of intervals (chance {1 / interval:.0%}; a step can be the argmax of both)"
                 + ("" if "policy term" in agree else "; no policy term (a warm-up episode)")
                 + (f"\n({warm_intervals} warm-up intervals left out for the policy term)"
                    if warm_intervals and "policy term" in agree else ""), fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=2, frameon=False)
    ax.grid(alpha=0.3)
    ax = axes[1]
    shown = min(ZOOM_INTERVALS, int(chunk.max()) + 1)
    near = trace["t"] < shown * interval
    shares = {name: share[near] for name, share in zip(names, (td_share, policy_share))}
    tallest = float((td_share[near] + policy_share[near]).max()) if near.any() else 0.0
    label = {name: name + (f" (too small to see: at most {float(s.max()):.2g})"
                           if tallest > 0 and float(s.max()) < 0.01 * tallest else "") for name, s in shares.items()}
    ax.bar(trace["t"][near], td_share[near], color="tab:blue", label=label[names[0]])
    ax.bar(trace["t"][near], policy_share[near], bottom=td_share[near], color="tab:orange", label=label[names[1]])
    near_kept = kept[kept["t"] < shown * interval]
    ax.scatter(near_kept["t"], near_kept["score"] * 1.05 + 1e-3, marker="v", color="crimson", zorder=3,
               label="kept")
    for boundary in range(0, shown * interval + 1, interval):
        ax.axvline(boundary - 0.5, color="grey", lw=0.6, ls="--")
    ax.set_xlabel("time step t (dashed: interval boundaries)")
    ax.set_ylabel("score")
    ax.set_title(f"(b) the first {shown} interval" + ("s" if shown != 1 else ""), fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=3, frameon=False)
    ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path)
