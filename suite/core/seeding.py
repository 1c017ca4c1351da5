"""Seeds derived from a run's seed, so that every episode can restart from a seed of its own.

Resetting each training episode and each evaluation from a derived seed is what lets a run resume
at an episode boundary without pickling environment state.
"""

import numpy as np

STREAMS = {"train-episode": 1, "eval": 2, "harness": 3, "agent": 4, "torch": 5, "sampler": 6}


def derive_seed(seed: int, stream: str, index: int = 0) -> int:
    """A 31-bit seed for `stream` number `index` of run `seed` (independent across streams)."""
    sequence = np.random.SeedSequence([seed, STREAMS[stream], index])
    return int(sequence.generate_state(1, dtype=np.uint32)[0] >> 1)
