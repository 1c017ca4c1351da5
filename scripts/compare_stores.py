"""Compare two results stores run by run: eval.csv byte for byte, episodes.csv and traces value for value.

The check that a change is bitwise neutral (no number a run computes may change): run the same matrix
before and after it into two stores, then

    python scripts/compare_stores.py /tmp/smoke-before /tmp/smoke-after

Exit status 0 when every eval.csv is identical and every other table holds the same values (a column
order may differ: that is named), 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd


def same_values(a: Path, b: Path) -> bool:
    left, right = pd.read_csv(a), pd.read_csv(b)
    return set(left.columns) == set(right.columns) and left.equals(right[left.columns])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args()
    evals = sorted(p.relative_to(args.before) for p in args.before.rglob("eval.csv"))
    others = sorted(p.relative_to(args.before) for pattern in ("episodes.csv", "traces/episode-*.csv")
                    for p in args.before.rglob(pattern))
    if not evals:
        print(f"no eval.csv under {args.before}", file=sys.stderr)
        return 1
    missing = [p for p in evals + others if not (args.after / p).exists()]
    differing = [p for p in evals if (args.before / p).read_bytes() != (args.after / p).read_bytes()]
    reordered, changed = [], []
    for p in others:
        if p in missing or (args.before / p).read_bytes() == (args.after / p).read_bytes():
            continue
        (reordered if same_values(args.before / p, args.after / p) else changed).append(p)
    print(f"eval.csv: {len(evals)} compared, {len(differing)} differ; other tables: {len(others)} compared, "
          f"{len(changed)} differ in value, {len(reordered)} only in column order; {len(missing)} missing")
    for label, paths in (("differs", differing + changed), ("column order only", reordered), ("missing", missing)):
        for p in paths:
            print(f"  {label}: {p}")
    return 1 if differing or changed or missing else 0


if __name__ == "__main__":
    sys.exit(main())
