"""Checkpoints: everything a run needs to continue exactly (its loop state, the agent, every RNG),
written so that a kill at any instant leaves a verified checkpoint to resume from."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from suite.run import checksum
from suite.run.rundir import RunDir

LATEST, PREVIOUS = "state.pt", "state.prev.pt"


class CorruptCheckpoint(RuntimeError):
    """A stored checkpoint fails its checksum or does not load: it is never used, the run is marked corrupt."""


def save(checkpoint_dir: Path, loop_state: dict, agent_state: dict, rng: np.random.Generator) -> None:
    """state.pt, with the previous one kept (state.prev.pt) until the new one is complete; their SHA-256
    digests are recorded (checksums.json) before any rename and checked when a checkpoint is read."""
    state = {"progress": loop_state, "rng": rng.bit_generator.state, "agent": agent_state,
             "torch_rng": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda_rng"] = torch.cuda.get_rng_state_all()
    path = checkpoint_dir / LATEST
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{LATEST}.tmp")
    torch.save(state, tmp)
    previous = checkpoint_dir / PREVIOUS
    checksum.record(checkpoint_dir, checksum.sha256(tmp), existing=[path, previous])
    if path.exists():
        os.replace(path, previous)
    os.replace(tmp, path)


def latest(checkpoint_dir: Path) -> Path | None:
    """The checkpoint to resume from: the latest, or the previous one where a save was cut between its renames."""
    for name in (LATEST, PREVIOUS):
        if (checkpoint_dir / name).exists():
            return checkpoint_dir / name
    return None


def read(path: Path) -> dict:
    """A checkpoint, verified against the recorded SHA-256 digests (those written before checksums have none)."""
    if checksum.verified(path) is False:
        raise CorruptCheckpoint(f"{path} fails its checksum (the file was changed or cut after it was written)")
    try:
        return torch.load(path, weights_only=False)
    except Exception as error:  # noqa: BLE001 - any unreadable checkpoint is corrupt, whatever torch raises
        raise CorruptCheckpoint(f"{path} cannot be read ({type(error).__name__}: {error})") from None


def restore(state: dict, agent, rng: np.random.Generator) -> dict:
    """Put the agent and every RNG back as they were saved; returns the loop's state."""
    agent.load_state_dict(state["agent"])
    rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    if "cuda_rng" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda_rng"])
    return state["progress"]


def recover_corrupt(run_dir: RunDir) -> str:
    """Set aside every checkpoint that fails verification (as `*.corrupt`); where none is left, start the
    run from zero. Returns where the run will resume from, for the user."""
    for name in (LATEST, PREVIOUS):
        path = run_dir.checkpoint / name
        if not path.exists():
            continue
        try:
            state = read(path)
        except CorruptCheckpoint:
            os.replace(path, path.with_name(name + ".corrupt"))
            continue
        return f"the last good checkpoint ({name}, step {state['progress']['env_steps']})"
    run_dir.forget_progress()
    return "zero (no good checkpoint is left)"
