"""A replay buffer in memory-mapped, preallocated arrays.

The arrays live in files in the run's checkpoint directory, so a checkpoint only records the cursor
(`size`, `position`) and flushes: nothing of the 10⁶ transitions is pickled. Rows written after the
last checkpoint past the stored size are simply written again, identically, by a resumed run. Once the
buffer is full, a write replaces a row that the last checkpoint still holds: the old row is first
appended to an undo log of the checkpoint's generation, and a resumed run puts those rows back, so
resume is exact at every fill level, after a wrap too.

The files are allocated on disk when they are made (`posix_fallocate`), so a full disk is an OSError
with a message at the start of the run, never a SIGBUS in the middle of it; a failed allocation leaves
no file behind. A buffer never has more rows than its run can fill (`replay_capacity`): a smoke run of
10³ steps takes 10³ rows, not the 10⁶ of `buffer_size`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

KEEP_GENERATIONS = 2
"""Undo logs kept: the current checkpoint's and the previous one's (the harness keeps both checkpoints)."""

MAX_CAPACITY = 10_000_000
"""The most rows any replay buffer gets, whatever buffer_size says."""


def replay_capacity(buffer_size: int, max_transitions: int | None) -> int:
    """Rows to allocate: buffer_size, but never more than the run can store (`EnvInfo.max_transitions`).
    Fewer rows than buffer_size change nothing a run computes while the buffer has not wrapped, and a
    buffer sized to the run's budget never wraps."""
    return min(buffer_size, MAX_CAPACITY, max_transitions if max_transitions is not None else MAX_CAPACITY)


def _allocate(path: Path, dtype, shape) -> np.memmap:
    size = int(np.prod(shape)) * np.dtype(dtype).itemsize
    try:
        array = np.lib.format.open_memmap(path, mode="w+", dtype=dtype, shape=shape)
        with open(path, "r+b") as handle:
            os.posix_fallocate(handle.fileno(), 0, os.path.getsize(path))
    except OSError as error:
        path.unlink(missing_ok=True)          # a sparse file left behind would be reused unallocated
        raise OSError(error.errno, f"cannot allocate the replay buffer {path} ({size:,} bytes): "
                                   f"{error.strerror}; free disk space or lower buffer_size") from None
    return array


def _grown(path: Path, existing: np.memmap, shape) -> np.memmap:
    """`existing` with more rows: its rows copied into a new file, which then replaces it."""
    staging = path.with_name(f".{path.name}.grow")
    array = _allocate(staging, existing.dtype, shape)
    array[: existing.shape[0]] = existing
    array.flush()
    os.replace(staging, path)
    return np.load(path, mmap_mode="r+")


class ReplayBuffer:
    def __init__(self, directory: Path, capacity: int, fields: dict[str, tuple[tuple[int, ...], np.dtype]]):
        self.capacity = capacity
        self.size = 0
        self.position = 0
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self._arrays: dict[str, np.memmap] = {}
        self.tensors: dict[str, torch.Tensor] = {}
        for name, (shape, dtype) in fields.items():
            path = self.directory / f"{name}.npy"
            full_shape = (capacity, *shape)
            array = None
            if path.exists():
                existing = np.load(path, mmap_mode="r+")
                if existing.shape[1:] == tuple(shape) and existing.dtype == np.dtype(dtype):
                    # a file made for a larger budget (or by a version that sized buffers to buffer_size)
                    # is used as it is, its rows past `capacity` unused; one made for a smaller budget
                    # grows, its rows kept
                    array = existing if existing.shape[0] >= capacity else _grown(path, existing, full_shape)
            if array is None:
                array = _allocate(path, dtype, full_shape)
            self._arrays[name] = array
            self.tensors[name] = torch.from_numpy(array)
        self._row_bytes = [array[0].nbytes for array in self._arrays.values()]
        self.generation = 0
        self._undo = None
        self._logged: set[int] = set()

    # -- the undo log of rows replaced since the last checkpoint -------------------------------
    def _undo_path(self, generation: int) -> Path:
        return self.directory / f"undo-{generation}.bin"

    def _log_replaced_row(self, index: int) -> None:
        if index in self._logged:
            return
        if self._undo is None:
            self._undo = open(self._undo_path(self.generation), "ab")
        record = np.int64(index).tobytes() + b"".join(array[index].tobytes() for array in self._arrays.values())
        self._undo.write(record)
        self._undo.flush()     # in the page cache before the row changes: a SIGKILL cannot lose it
        self._logged.add(index)

    def _restore_from(self, generation: int) -> None:
        """Put back every row replaced since checkpoint `generation` (newest log first, each read backwards)."""
        record = 8 + sum(self._row_bytes)
        later = sorted((int(p.stem.split("-")[1]) for p in self.directory.glob("undo-*.bin")), reverse=True)
        for g in [g for g in later if g >= generation]:
            data = self._undo_path(g).read_bytes()
            for start in range(len(data) - record, -1, -record):
                index = int(np.frombuffer(data, np.int64, 1, start)[0])
                offset = start + 8
                for array, size in zip(self._arrays.values(), self._row_bytes):
                    array[index] = np.frombuffer(data, array.dtype, count=array[index].size,
                                                 offset=offset).reshape(array.shape[1:])
                    offset += size

    def _start_generation(self, generation: int) -> None:
        if self._undo is not None:
            self._undo.close()
            self._undo = None
        self.generation = generation
        self._logged = set()
        for path in self.directory.glob("undo-*.bin"):
            if int(path.stem.split("-")[1]) < generation - KEEP_GENERATIONS or \
                    int(path.stem.split("-")[1]) >= generation:
                path.unlink()

    # -- the buffer ------------------------------------------------------------------------------
    def add(self, **values) -> None:
        if self.size == self.capacity:
            self._log_replaced_row(self.position)
        for name, array in self._arrays.items():
            array[self.position] = values[name]
        self.position = (self.position + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample_indices(self, batch_size: int) -> torch.Tensor:
        return torch.randint(0, self.size, (batch_size,))

    def gather(self, indices: torch.Tensor, device: str = "cpu") -> dict[str, torch.Tensor]:
        return {name: tensor[indices].to(device, non_blocking=True) for name, tensor in self.tensors.items()}

    def sample(self, batch_size: int, device: str = "cpu") -> dict[str, torch.Tensor]:
        return self.gather(self.sample_indices(batch_size), device)

    def state_dict(self) -> dict:
        """Flush, and open a new generation of the undo log: the state returned is the checkpoint's."""
        for array in self._arrays.values():
            array.flush()
        state = {"size": self.size, "position": self.position, "generation": self.generation + 1,
                 "capacity": self.capacity}
        self._start_generation(self.generation + 1)
        return state

    def load_state_dict(self, state: dict) -> None:
        generation = state.get("generation", 0)
        self._restore_from(generation)
        for array in self._arrays.values():
            array.flush()
        self.size, self.position = state["size"], state["position"]
        if self.size == state.get("capacity", self.capacity) < self.capacity and self.position == 0:
            self.position = self.size          # it had just filled, never wrapped, and has grown since
        self._start_generation(generation)
