"""Is DQN's collapse on CartPole a divergence? Its stored episodes log the mean Q of each training phase
(`values/q`) and the TD loss (`losses/td`) per episode: this reads them back, beside the return, and sets Q
against the largest value any state of the task can have (a reward of 1 per step, discounted by the run's
gamma, over at most the episode time limit). A Q above that bound is no estimate of any policy's return.

    python scripts/dqn_collapse_probe.py results/claims/CartPole-v1/dqn [--out reports/probes/dqn-cartpole]

Writes OUT.csv (per run and window of episodes: return, Q mean and max, TD loss, the bound) and OUT.png.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

WINDOW = 50
"""Episodes per row of the table."""


def largest_value(gamma: float, horizon: int) -> float:
    """The discounted return of a reward of 1 at every step of the longest episode: no Q can exceed it."""
    return (1 - gamma ** horizon) / (1 - gamma)


def probe(method_dir: Path) -> pd.DataFrame:
    rows = []
    for run_dir in sorted(method_dir.glob("seed-*")):
        config = json.loads((run_dir / "config.json").read_text())["run"]
        bound = largest_value(config["algo_config"]["gamma"], config.get("max_episode_steps") or 500)
        episodes = pd.read_csv(run_dir / "episodes.csv")
        for start in range(0, len(episodes), WINDOW):
            window = episodes.iloc[start:start + WINDOW]
            rows.append({"run": run_dir.name, "episodes": f"{start}-{start + len(window) - 1}",
                         "first_episode": start, "return_mean": window["return"].mean(),
                         "q_mean": window["values/q"].mean(), "q_max": window["values/q"].max(),
                         "td_loss_mean": window["losses/td"].mean(), "q_bound": bound,
                         "q_above_bound": bool(window["values/q"].max() > bound)})
    return pd.DataFrame(rows)


def draw(table: pd.DataFrame, path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.2))
    for run, rows in table.groupby("run"):
        axes[0].plot(rows.first_episode, rows.return_mean, label=run)
        axes[1].plot(rows.first_episode, rows.q_mean, label=run)
        axes[2].plot(rows.first_episode, rows.td_loss_mean, label=run)
    axes[1].axhline(table.q_bound.iloc[0], color="crimson", ls="--",
                    label=f"largest possible value {table.q_bound.iloc[0]:.1f}")
    for ax, title in zip(axes, ("(a) training return", "(b) mean Q of the training batches", "(c) TD loss")):
        ax.set_title(f"{title}, mean per {WINDOW} episodes", fontsize=10)
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    axes[0].legend(fontsize=8)
    fig.suptitle("DQN on CartPole: Q grows past the largest value the task allows while the return collapses")
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=120, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("method_dir", type=Path, help="<results>/<profile>/CartPole-v1/dqn")
    parser.add_argument("--out", type=Path, default=Path("reports/probes/dqn-cartpole"))
    args = parser.parse_args()
    table = probe(args.method_dir)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out.with_suffix(".csv"), index=False)
    draw(table, args.out)
    above = table[table.q_above_bound].groupby("run").first_episode.min()
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print("first window with Q above the bound, per run:", above.to_dict())


if __name__ == "__main__":
    main()
