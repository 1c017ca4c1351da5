"""The power model's calibration from a committed report's final scores (its final_scores.csv), where the
runs themselves are not in git (a study at the quick profile): `suite power --calibrate N` on the report's
own scores. Prints the table that docs/results.md quotes.

    python scripts/power_calibration.py discrete-equal-updates reports/discrete-equal-updates-quick/final_scores.csv 5
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from suite.envs.registry import env_spec
from suite.matrix import experiment
from suite.methods.registry import algorithms
from suite.report import power


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment")
    parser.add_argument("scores", type=Path, help="a report's final_scores.csv (env, algo, seed, score)")
    parser.add_argument("n", type=int, help="seeds a method in each subset")
    parser.add_argument("--subsets", type=int, default=200)
    args = parser.parse_args()
    chosen = experiment.load(args.experiment)
    scores = pd.read_csv(args.scores)
    table = power.calibration(scores, power.questions(chosen, scores), args.n, args.subsets)
    names = {**{name: entry.display for name, entry in algorithms().items()},
             **{name: method.display for name, method in chosen.methods.items()}}
    print(power.render_calibration(table, names, {env: env_spec(env).display for env in set(table.env)}))


if __name__ == "__main__":
    main()
