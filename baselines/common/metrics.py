"""Metrics of many updates, averaged once per episode: tensors until then, so the loop never waits on the host."""

from __future__ import annotations

import torch


def mean_metrics(chunks: list[dict[str, torch.Tensor]]) -> dict[str, float]:
    """The mean of each metric over the updates (chunks) that report it, as floats, in the first one's order."""
    if not chunks:
        return {}
    names = chunks[0].keys()
    return {name: float(torch.stack([c[name] for c in chunks if name in c]).mean()) for name in names}
