"""One run's directory: where its configuration, status, segments, tables, traces and policy are written
(layout in suite/run/store.py; the checkpoint's files are suite/run/checkpoint.py's, the lock
suite/run/locks.py's, the agent's own buffer the agent's)."""

from __future__ import annotations

import os
import platform
import resource
import shutil
import time
from pathlib import Path
from typing import Any

import torch

from suite.run import store
from suite.run.state import RunState

POLICY_FILE = "policy.pt"


def peak_memory_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class RunDir:
    """<results>/<profile>/<env>/<method>/seed-<n>/: config, status, tables, traces, policy, checkpoint."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.checkpoint = self.path / "checkpoint"

    @property
    def agent_workdir(self) -> Path:
        """The agent's own large state (a memory-mapped replay buffer): part of the checkpoint while the run
        can resume, removed when it finishes (`drop_agent_workdir`)."""
        return self.checkpoint / "agent"

    @property
    def config_path(self) -> Path:
        return self.path / "config.json"

    @property
    def status_path(self) -> Path:
        return self.path / "status.json"

    def status(self) -> dict | None:
        return store.read_status(self.path)

    def state(self) -> RunState:
        """The stored state (new where nothing is stored); UnreadableFile where status.json names no state."""
        value = (self.status() or {}).get("state", RunState.NEW)
        try:
            return RunState(value)
        except ValueError:
            raise store.UnreadableFile(f"{self.path / 'status.json'} holds an unknown state {value!r}; valid "
                                       f"states: {', '.join(RunState)}") from None

    @property
    def segments_path(self) -> Path:
        return self.path / "segments.json"

    def segments(self) -> list[dict]:
        """The run's segments, one per start or resume, oldest first (empty for a run stored before they were
        recorded: its config.json's provenance is its first start's)."""
        if not self.segments_path.exists():
            return []
        segments = store.read_json(self.segments_path)
        if not isinstance(segments, list) or not all(isinstance(s, dict) for s in segments):
            raise store.UnreadableFile(f"{self.segments_path} is not a list of segments")
        return segments

    def append_segment(self, record: dict) -> None:
        """segments.json gains this start's or resume's record (atomically rewritten)."""
        store.write_json(self.segments_path, [*self.segments(), record])

    def recorded_packages(self) -> dict:
        """The package versions the run last computed with: its last segment's, else its first start's."""
        for record in reversed(self.segments()):
            if isinstance(record.get("packages"), dict):
                return record["packages"]
        if not self.config_path.exists():
            return {}
        packages = (store.read_json(self.config_path).get("provenance") or {}).get("packages")
        return packages if isinstance(packages, dict) else {}

    def write_config(self, payload: dict) -> None:
        """config.json, written once, when the run starts (the runner never rewrites a stored run's
        configuration); the one write that creates the run directory."""
        self.path.mkdir(parents=True, exist_ok=True)
        store.write_json(self.config_path, payload)

    def gone(self) -> bool:
        """The run directory, or its config.json, disappeared (removed while the run ran)."""
        return not self.config_path.is_file()

    def _write_status_file(self, payload: dict) -> None:
        """status.json, atomically; on a full disk, over the old file's own blocks, so that a run that fails
        for lack of space is still recorded as failed, not left `running`."""
        path = self.path / "status.json"
        try:
            store.write_json(path, payload)
        except OSError as error:
            if error.errno not in store.NO_SPACE or not path.exists():
                raise
            store.write_small_file_on_full_disk(path, store.dumps(payload).encode())

    def write_status(self, state: RunState, **fields: Any) -> None:
        """The whole status of a live run (its progress in `fields`), stamped with this process and time."""
        self._write_status_file({
            "state": state, "peak_memory_mb": peak_memory_mb(), "pid": os.getpid(), "host": platform.node(),
            "updated": time.time(), **fields})

    def mark(self, state: RunState, reason: str, traceback: str | None = None) -> None:
        """Change only the state (and say why), keeping the recorded progress: for a run whose own process
        cannot write its status (it died, or its checkpoint is corrupt)."""
        self._write_status_file({**(self.status() or {}), "state": state, "reason": reason, "traceback": traceback})

    def write_tables(self, evaluations: list[dict], episodes: list[dict]) -> None:
        self.write_evaluations(evaluations)
        store.write_table(self.path / "episodes.csv", episodes)

    def write_evaluations(self, evaluations: list[dict]) -> None:
        store.write_table(self.path / "eval.csv", evaluations)

    def write_trace(self, episode: int, rows: list[dict]) -> None:
        (self.path / "traces").mkdir(exist_ok=True)
        store.write_table(self.path / "traces" / f"episode-{episode}.csv", rows)

    def write_policy(self, state: dict[str, torch.Tensor]) -> None:
        """policy.pt: what acting needs, as a plain state_dict (`suite.run.policy.load_policy` reads it)."""
        path = self.path / POLICY_FILE
        tmp = path.with_name(f".{POLICY_FILE}.tmp")
        torch.save(state, tmp)
        os.chmod(tmp, store.FILE_MODE)
        os.replace(tmp, path)

    def drop_agent_workdir(self) -> None:
        """Once the run is done: nothing resumes a finished run (another budget is another run) and acting
        needs only the networks (state.pt, policy.pt), so its replay buffer (about 160 MB for HalfCheetah at
        10⁶ steps) would be disk spent on nothing."""
        shutil.rmtree(self.agent_workdir, ignore_errors=True)

    def restart_from_zero(self) -> None:
        """Remove what the previous attempt left (checkpoints, tables, status, segments, traces and config.json,
        whose provenance is that attempt's), for a run that starts again from zero as a new run."""
        shutil.rmtree(self.checkpoint, ignore_errors=True)
        for name in ("eval.csv", "episodes.csv", "status.json", "segments.json", "config.json"):
            (self.path / name).unlink(missing_ok=True)
        shutil.rmtree(self.path / "traces", ignore_errors=True)
