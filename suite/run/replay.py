"""Replaying the start of a stored run: the run rebuilt from its config.json (algorithm, configuration,
seed, protocol and environment as it ran), with only the budget replaced, computes what the stored run
computed, row for row, under the same code and package versions. Nothing is written to the stored run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from suite.core.errors import UsageError
from suite.envs.registry import DEFAULT_PROFILE
from suite.run.policy import stored_run
from suite.run.runner import build_spec
from suite.run.spec import RunRequest, RunSpec


def replay_spec(run_dir: Path, budget: int, unit: str) -> RunSpec:
    """The stored run's specification with its budget replaced by `budget` `unit` (writes nothing)."""
    stored, env = stored_run(run_dir)
    if stored["unit"] != unit:
        flag = "--steps" if stored["unit"] == "steps" else "--episodes"
        raise UsageError(f"{run_dir} budgets in {stored['unit']}: give its budget with {flag}")
    # any registry profile: its budget, evaluation and environment are replaced by the stored run's below
    spec = build_spec(stored["algo"], stored["env"], stored["seed"], DEFAULT_PROFILE,
                      RunRequest(overrides=stored["algo_config"], checkpoint_every_s=1e9, **{unit: budget}))
    plan = dataclasses.replace(spec.plan, spec=env, eval_every=stored["eval_every"],
                               eval_episodes=stored["eval_episodes"], random_steps=stored["random_steps"])
    return dataclasses.replace(spec, plan=plan)


def first_difference(replayed: pd.DataFrame, stored: pd.DataFrame) -> str | None:
    """Where the replayed episodes first differ from the stored run's first as many (every column both have,
    compared exactly: a departure of 1e-8 is a departure), as 'episode E, column C: stored X, replayed Y';
    None where they are identical."""
    stored = stored.head(len(replayed)).reset_index(drop=True)
    replayed = replayed.reset_index(drop=True)
    if len(stored) < len(replayed):
        return f"the stored run has only {len(stored)} episodes, the replay {len(replayed)}"
    for row in range(len(replayed)):
        for column in [c for c in stored.columns if c in replayed.columns]:
            a, b = stored.at[row, column], replayed.at[row, column]
            if not (a == b or (pd.isna(a) and pd.isna(b))):
                gap = f" (difference {abs(float(a) - float(b)):.3g})" if np.issubdtype(type(a), np.number) \
                    and np.issubdtype(type(b), np.number) else ""
                return f"episode {stored.at[row, 'episode']}, column {column}: stored {a!r}, replayed {b!r}{gap}"
    return None
