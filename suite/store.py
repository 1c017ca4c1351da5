"""The results store: one directory per run, written atomically, read back as tidy DataFrames.

Layout: <results>/<profile>/<env>/<method>/seed-<n>/ holding (a method: a registered algorithm or a
named variant of one)
  config.json    the resolved configuration, the method (name, algorithm, display name, overrides) and
                 its provenance
  status.json    running / done / failed (with reason and traceback), wall time, steps per second
  eval.csv       the evaluation curve, one row per evaluation
  episodes.csv   one row per training episode, with the agent's metrics
  checkpoint/    the state to resume from (never in git)
Every file is written to a temporary name beside it and renamed into place, so a process killed at
any instant leaves either the old file or the new one, never a torn one.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pandas as pd

STATES = ("running", "done", "failed", "pruned")


@dataclass(frozen=True, order=True)
class RunKey:
    profile: str
    env: str
    algo: str
    seed: int

    def directory(self, results: Path) -> Path:
        return Path(results) / self.profile / self.env / self.algo / f"seed-{self.seed}"

    def __str__(self) -> str:
        return f"{self.env}/{self.algo}/seed-{self.seed} ({self.profile})"


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def dumps(payload: Any) -> str:
    return json.dumps(payload, indent=2, sort_keys=True, default=str) + "\n"


def write_json(path: Path, payload: Any) -> None:
    write_atomic(path, dumps(payload).encode())


def read_json(path: Path) -> Any:
    return json.loads(Path(path).read_text())


def read_json_text(text: str) -> Any:
    return json.loads(text)


def write_table(path: Path, rows: list[dict]) -> None:
    buffer = io.StringIO()
    pd.DataFrame(rows).to_csv(buffer, index=False)
    write_atomic(path, buffer.getvalue().encode())


def read_status(run_dir: Path) -> dict | None:
    path = Path(run_dir) / "status.json"
    return read_json(path) if path.exists() else None


def _key_of(run_dir: Path, config: dict) -> RunKey:
    run = config["run"]
    return RunKey(run["profile"], run["env"], run_dir.parent.name, int(run["seed"]))


def iter_run_dirs(results: Path, nested: bool = False) -> Iterator[tuple[RunKey, Path]]:
    """Every run directory under `results` (those with a config.json), in a stable order: at the store's
    own depth (<profile>/<env>/<method>/seed-<n>), or with `nested` at any depth (tuning trials, copies)."""
    results = Path(results)
    found = results.rglob("seed-*/config.json") if nested else results.glob("*/*/*/seed-*/config.json")
    for config in sorted(found):
        run_dir = config.parent
        if nested:
            yield _key_of(run_dir, read_json(config)), run_dir
            continue
        algo_dir = run_dir.parent
        env_dir = algo_dir.parent
        yield RunKey(env_dir.parent.name, env_dir.name, algo_dir.name, int(run_dir.name.split("-", 1)[1])), run_dir


def _key_columns(key: RunKey) -> dict:
    return {"profile": key.profile, "env": key.env, "algo": key.algo, "seed": key.seed}


def load_runs(results: Path, nested: bool = False) -> pd.DataFrame:
    """One row per run: its key (algo: the method, a registered algorithm or a named variant), the
    algorithm, its display name, state, budget and timings."""
    rows = []
    for key, run_dir in iter_run_dirs(results, nested):
        status = read_status(run_dir) or {"state": "new"}
        config = read_json(run_dir / "config.json")
        method = config.get("method", {})
        rows.append({**_key_columns(key), "algorithm": config["run"].get("algo", key.algo), "display": method.get("display"),
                     "state": status.get("state"), "reason": status.get("reason"),
                     "budget": config["run"]["budget"], "unit": config["run"]["unit"],
                     "env_steps": status.get("env_steps"), "episodes": status.get("episodes"),
                     "wall_time_s": status.get("wall_time_s"),
                     "steps_per_second": status.get("steps_per_second"),
                     "commit": config["provenance"]["commit"], "path": str(run_dir)})
    return pd.DataFrame(rows)


def _load_table(results: Path, name: str) -> pd.DataFrame:
    frames, keys = [], []
    for key, run_dir in iter_run_dirs(results):
        path = run_dir / name
        if path.exists() and path.stat().st_size > 0:
            frames.append(pd.read_csv(path))
            keys.append(key)
    if not frames:
        return pd.DataFrame()
    lengths = [len(f) for f in frames]
    table = pd.concat(frames, ignore_index=True)
    columns = {column: np.repeat([getattr(k, column) for k in keys], lengths)
               for column in ("profile", "env", "algo", "seed")}
    return pd.concat([pd.DataFrame(columns), table], axis=1)


def load_evaluations(results: Path) -> pd.DataFrame:
    """Every evaluation point of every run as one tidy DataFrame (profile, env, algo, seed, step, ...)."""
    return _load_table(results, "eval.csv")


def load_episodes(results: Path) -> pd.DataFrame:
    """Every training episode of every run as one tidy DataFrame."""
    return _load_table(results, "episodes.csv")


def list_traces(results: Path) -> pd.DataFrame:
    """One row per stored episode trace (traces/episode-<n>.csv): its run key, episode and path. Traces are
    read one at a time, on demand, since a long run holds hundreds of them."""
    rows = [{**_key_columns(key), "episode": int(path.stem.split("-", 1)[1]), "path": str(path)}
            for key, run_dir in iter_run_dirs(results) for path in run_dir.glob("traces/episode-*.csv")]
    return pd.DataFrame(rows, columns=["profile", "env", "algo", "seed", "episode", "path"])
