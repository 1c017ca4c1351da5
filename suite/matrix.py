"""The benchmark matrix: which runs a profile asks for, what the store already holds, and what is left.

The pairing is the paper's: every registered algorithm on every registry environment of its kind
(discrete: active-ac, ac, reinforce, dqn on the four classic tasks; continuous: amtd, td3, ddpg on the
seven MuJoCo/Box2D tasks), times the profile's seeds. A new algorithm joins by registration.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from suite import store
from suite.algos import ALGORITHMS, algorithm
from suite.config import describe
from suite.errors import UsageError, unknown
from suite.harness import RunSpec
from suite.registry import environments, profile
from suite.runner import build_spec, stored_state

DEFAULT_RATES = {"continuous": 60.0, "discrete": 4.0}
"""Budget units per second per core when no run of a pairing has been measured yet: env steps/s of td3
on Hopper-v5 and episodes/s of the discrete baselines on CartPole, on the project's 2-core machine."""
RATE_STAND_INS = ("paper", "quick")
"""Profiles whose measured rates stand in for another profile's. Never smoke: its runs are mostly random
steps and untrained (short) episodes, many times faster than training."""


@dataclass(frozen=True)
class PlannedRun:
    spec: RunSpec
    state: str

    @property
    def key(self):
        return self.spec.key


def plan(profile_name: str, results: Path, algos: list[str] | None = None, envs: list[str] | None = None,
         seeds: list[int] | None = None, overrides: dict | None = None, device: str = "cpu",
         checkpoint_every_s: float = 60.0, viewer=None) -> list[PlannedRun]:
    """Every run of the matrix with its stored state (new / partial / done / failed / stopped)."""
    prof = profile(profile_name)
    for name in algos or []:
        algorithm(name)
    for env_id in envs or []:
        if env_id not in environments():
            raise unknown("environment of the matrix", env_id, environments())
    chosen_algos = [a for a in ALGORITHMS.values() if not algos or a.name in algos]
    chosen_envs = [e for e in environments().values() if not envs or e.env_id in envs]
    overrides = overrides or {}
    _check_overrides_apply(overrides, chosen_algos)
    runs = []
    for env in chosen_envs:
        for entry in chosen_algos:
            if entry.kind != env.kind:
                continue
            fields = {f for f, *_ in _describe(entry)}
            own = {k: v for k, v in overrides.items() if k in fields}
            for seed in seeds if seeds is not None else prof.seeds:
                spec = build_spec(entry.name, env.env_id, seed, profile_name, overrides=own, device=device,
                                  checkpoint_every_s=checkpoint_every_s, viewer=viewer)
                runs.append(PlannedRun(spec, stored_state(spec, results)))
    if not runs:
        raise UsageError("the filters leave no run: algorithms and environments must share a kind "
                         "(discrete: active-ac, ac, reinforce, dqn; continuous: amtd, td3, ddpg)")
    return runs


def _describe(entry):
    return describe(entry.config_class())


def _check_overrides_apply(overrides: dict, algos) -> None:
    known = {f for entry in algos for f, *_ in _describe(entry)}
    for key in overrides:
        if key not in known:
            raise unknown("config key for the selected algorithms", key, known)


def measured_rates(results: Path) -> dict[tuple[str, str, str], float]:
    """Budget units per second of finished runs, per (profile, env, algo)."""
    runs = store.load_runs(results)
    if runs.empty:
        return {}
    done = runs[(runs.state == "done") & (runs.wall_time_s > 0)].copy()
    if done.empty:
        return {}
    done["units"] = done.apply(lambda r: r.episodes if r.unit == "episodes" else r.env_steps, axis=1)
    done["rate"] = done["units"] / done["wall_time_s"]
    return done.groupby(["profile", "env", "algo"])["rate"].median().to_dict()


def _rate(rates: dict, spec) -> tuple[float, str]:
    """The rate of the same profile's finished runs, else of a stand-in profile's, else the default."""
    key = spec.key
    if (key.profile, key.env, key.algo) in rates:
        return rates[(key.profile, key.env, key.algo)], "measured"
    for other in RATE_STAND_INS:
        if (other, key.env, key.algo) in rates:
            return rates[(other, key.env, key.algo)], f"measured on {other}"
    return DEFAULT_RATES[spec.plan.spec.kind], "default"


def estimate(runs: list[PlannedRun], results: Path) -> pd.DataFrame:
    """Remaining compute per run in core-seconds: measured rates where they exist, else DEFAULT_RATES."""
    rates = measured_rates(results)
    rows = []
    for run in runs:
        spec = run.spec
        rate, source = _rate(rates, spec)
        remaining = 0 if run.state == "done" else spec.plan.budget
        rows.append({"env": spec.key.env, "algo": spec.key.algo, "seed": spec.key.seed, "budget": spec.plan.budget,
                     "unit": spec.plan.unit, "state": run.state, "rate": rate, "rate_source": source,
                     "core_seconds": remaining / rate})
    return pd.DataFrame(rows)
