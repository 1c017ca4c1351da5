"""Checkpoints: everything a run needs to continue exactly (its loop state, the agent, every RNG),
written so that a kill at any instant leaves a verified checkpoint to resume from.

A checkpoint is plain data (tensors, numbers, strings and containers of them), read only with
`torch.load(..., weights_only=True)`: a results directory is data, and a crafted `state.pt` in one that
somebody else wrote cannot run code when it is resumed or evaluated."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import torch

from suite.run import checksum
from suite.run.rundir import RunDir

LATEST, PREVIOUS = "state.pt", "state.prev.pt"


PLAIN = (torch.Tensor, int, float, str, bool, bytes, type(None))
"""What a checkpoint may hold, in dicts, lists and tuples: what `weights_only=True` loads."""


class CorruptCheckpoint(RuntimeError):
    """A stored checkpoint is not vouched for by its manifest or does not load as plain data: it is never
    used, the run is marked corrupt."""


def check_plain(value, where: str = "state") -> None:
    """Refuse, at save time, anything that `weights_only=True` would refuse at resume (a pickled object)."""
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, (str, int)):
                raise TypeError(f"checkpoint key {where}[{key!r}] is a {type(key).__name__}, not a str or int")
            check_plain(item, f"{where}[{key!r}]")
    elif isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            check_plain(item, f"{where}[{index}]")
    elif not isinstance(value, PLAIN):
        raise TypeError(f"checkpoint value {where} is a {type(value).__name__}: a checkpoint holds only tensors, "
                        "numbers, strings and containers of them (it must load with weights_only=True)")


def save(checkpoint_dir: Path, loop_state: dict, agent_state: dict, rng: np.random.Generator) -> None:
    """state.pt, with the previous one kept (state.prev.pt) until the new one is complete; their SHA-256
    digests are recorded (checksums.json) before any rename and checked when a checkpoint is read."""
    state = {"progress": loop_state, "rng": rng.bit_generator.state, "agent": agent_state,
             "torch_rng": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda_rng"] = torch.cuda.get_rng_state_all()
    check_plain(state)
    path = checkpoint_dir / LATEST
    checkpoint_dir.mkdir(exist_ok=True)              # inside the run directory, never recreating it
    tmp = path.with_name(f".{LATEST}.tmp")
    try:
        torch.save(state, tmp)
    except RuntimeError as error:              # torch's C++ writer: 'iostream error', 'inline_container.cc'
        tmp.unlink(missing_ok=True)            # a partial file on a full disk would hold its space
        raise OSError(errno.ENOSPC, f"torch.save could not write it: {str(error).splitlines()[0]}", str(path)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    previous = checkpoint_dir / PREVIOUS
    checksum.record(checkpoint_dir, checksum.sha256(tmp))
    if path.exists():
        os.replace(path, previous)
    os.replace(tmp, path)


def drop_previous(checkpoint_dir: Path) -> None:
    """Once the run is done: the previous checkpoint guarded a save that could be cut; the final one is written
    and vouched for, and nothing resumes a finished run, so it is disk spent on nothing."""
    (checkpoint_dir / PREVIOUS).unlink(missing_ok=True)


def latest(checkpoint_dir: Path) -> Path | None:
    """The checkpoint to resume from: the latest, or the previous one where a save was cut between its renames."""
    for name in (LATEST, PREVIOUS):
        if (checkpoint_dir / name).exists():
            return checkpoint_dir / name
    return None


def load_plain(path: Path) -> dict:
    """A checkpoint file as plain data (`weights_only=True`: torch's archive checks, no code run), or
    CorruptCheckpoint naming the file."""
    try:
        state = torch.load(path, weights_only=True)
    except Exception as error:  # noqa: BLE001 - any file that does not load as plain data is corrupt
        raise CorruptCheckpoint(f"{path} does not load as a checkpoint with weights_only=True "
                                f"({type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''})") from None
    if not isinstance(state, dict) or not {"progress", "rng", "agent", "torch_rng"} <= state.keys():
        raise CorruptCheckpoint(f"{path} loads, but is not a checkpoint of this suite (no progress, rng, agent)")
    return state


def read(path: Path) -> dict:
    """A checkpoint that its manifest vouches for and that loads as plain data; else CorruptCheckpoint."""
    problem = checksum.why_not_vouched(path)
    if problem is not None:
        raise CorruptCheckpoint(f"{path} is not resumed: {problem}")
    return load_plain(path)


def restore(state: dict, agent, rng: np.random.Generator) -> dict:
    """Put the agent and every RNG back as they were saved; returns the loop's state."""
    agent.load_state_dict(state["agent"])
    rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    if "cuda_rng" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda_rng"])
    return state["progress"]


def recover_corrupt(run_dir: RunDir) -> str:
    """`--retry-failed`: resume from the newest checkpoint that can be trusted, set aside (as `*.corrupt`)
    every one that cannot, and start from zero where none is left. Returns where the run resumes from.

    A readable manifest is the evidence: a checkpoint whose digest it lacks was changed after it was
    written, and is set aside. Where the manifest itself is missing or unreadable it vouches for nothing,
    and the newest checkpoint that loads with `weights_only=True` (and so passes torch's archive checks,
    and cannot run code) is used and recorded in a new manifest."""
    directory = run_dir.checkpoint
    try:
        checksum.known(directory)
        manifest_problem = None
    except checksum.UnreadableManifest as error:
        manifest_problem = str(error)
    for name in (LATEST, PREVIOUS):
        path = directory / name
        if not path.exists():
            continue
        try:
            state = read(path) if manifest_problem is None else load_plain(path)
        except CorruptCheckpoint:
            os.replace(path, path.with_name(name + ".corrupt"))
            continue
        step = state["progress"]["env_steps"]
        if manifest_problem is None:
            return f"the last good checkpoint ({name}, step {step})"
        checksum.record(directory, checksum.sha256(path))
        return (f"the newest checkpoint that loads with weights_only=True ({name}, step {step}): {manifest_problem}, "
                "so it was checked by torch's own archive checks instead, and a new manifest records it")
    run_dir.restart_from_zero()
    return "zero (no good checkpoint is left)"
