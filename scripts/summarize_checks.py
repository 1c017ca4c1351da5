"""Print what the learning checks measured, from the results store (scripts/learning_checks.sh)."""

import sys
from pathlib import Path


from suite.run.store import load_episodes, load_evaluations, load_runs


def main(root: Path) -> None:
    for results in sorted(p for p in root.iterdir() if p.is_dir()):
        runs, evals, episodes = load_runs(results), load_evaluations(results), load_episodes(results)
        if runs.empty:
            continue
        for (env, algo), group in evals.groupby(["env", "algo"]):
            commits = sorted(set(runs[(runs.env == env) & (runs.algo == algo)]["commit"]))
            print(f"\n{env} / {algo}  ({results.name}; commit {', '.join(c[:12] for c in commits)})")
            for seed, curve in group.groupby("seed"):
                run = runs[(runs.env == env) & (runs.algo == algo) & (runs.seed == seed)].iloc[0]
                first_1000 = curve.loc[curve.return_mean >= 1000, "step"]
                line = (f"  seed {seed}: {run.state}, budget {run.budget} {run.unit}, final eval "
                        f"{curve.return_mean.iloc[-1]:.1f}, best eval {curve.return_mean.max():.1f}")
                if env == "InvertedPendulum-v5":
                    line += f", first 1000 at step {first_1000.iloc[0] if len(first_1000) else 'never'}"
                if env == "CliffWalking-v1" and not episodes.empty:
                    train = episodes[(episodes.env == env) & (episodes.algo == algo) & (episodes.seed == seed)]
                    reached = train.loc[train["return"] >= -13, "episode"]
                    line += f", episodes to reach -13: {int(reached.iloc[0]) + 1 if len(reached) else 'never'}"
                print(line)
            unit = runs[(runs.env == env) & (runs.algo == algo)]["unit"].iloc[0]
            axis = "episode" if unit == "episodes" else "step"
            done = set(runs[(runs.env == env) & (runs.algo == algo) & (runs.state == "done")]["seed"])
            finished = group[group.seed.isin(done)]
            if finished.empty:
                continue
            table = finished.pivot_table(index=axis, columns="seed", values="return_mean").dropna()
            mean = table.mean(axis=1).iloc[1:]
            if len(mean):
                best = mean.idxmax()
                print(f"  Max Average Return {mean.max():.1f} ± {table.loc[best].std(ddof=1):.1f} at {axis} {best}"
                      f" over the {table.shape[1]} finished seeds")
            if unit == "episodes" and not episodes.empty:
                train = episodes[(episodes.env == env) & (episodes.algo == algo) & episodes.seed.isin(done)]
                smoothed = train.groupby("seed")["return"].apply(lambda r: r.rolling(10).mean().max())
                print("  best training return, smoothed over 10 episodes, per seed: "
                      + ", ".join(f"{v:.1f}" for v in smoothed))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "checks"))
