"""A replay buffer in memory-mapped, preallocated arrays.

The arrays live in files in the run's checkpoint directory, so a checkpoint only records the cursor
(`size`, `position`) and flushes: nothing of the 10⁶ transitions is pickled. Rows written after the
last checkpoint are overwritten when a resumed run writes them again, which keeps resume exact as
long as the buffer has not wrapped since that checkpoint (budgets up to the capacity never wrap).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch


class ReplayBuffer:
    def __init__(self, directory: Path, capacity: int, fields: dict[str, tuple[tuple[int, ...], np.dtype]]):
        self.capacity = capacity
        self.size = 0
        self.position = 0
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self._arrays: dict[str, np.memmap] = {}
        self.tensors: dict[str, torch.Tensor] = {}
        for name, (shape, dtype) in fields.items():
            path = directory / f"{name}.npy"
            full_shape = (capacity, *shape)
            array = None
            if path.exists():
                existing = np.load(path, mmap_mode="r+")
                if existing.shape == full_shape and existing.dtype == np.dtype(dtype):
                    array = existing
            if array is None:
                array = np.lib.format.open_memmap(path, mode="w+", dtype=dtype, shape=full_shape)
            self._arrays[name] = array
            self.tensors[name] = torch.from_numpy(array)

    def add(self, **values) -> None:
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
        for array in self._arrays.values():
            array.flush()
        return {"size": self.size, "position": self.position}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.position = state["size"], state["position"]
