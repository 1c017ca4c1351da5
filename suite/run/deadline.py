"""A wall-clock time limit (`--time-limit`): every run stops, checkpointed, before it runs out.

A batch queue's wall time (SLURM), a preemptible machine or a working stretch ends at a known time; a
run that is still going then must be resumable, not killed mid-save. A run can stop only at an episode
end (where its RNGs are checkpointed), so the deadline stops it at the last episode end from which the
next episode, as long as the longest one so far, and a checkpoint would not both fit.

The deadline is a point in wall-clock time (seconds since the epoch), so that it means the same in a
worker process or on a Ray node as where it was set.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import Callable

EXIT_TIME_LIMIT = 75
"""The exit status of a command ended by its time limit: sysexits' EX_TEMPFAIL ("try again later"). A
stopped run is neither success (0) nor failure (1): the same command resumes it."""
SAVE_RESERVE_S = 30.0
"""Seconds kept free before the deadline for the last checkpoint and the stop (at most a tenth of a short limit)."""
START_RESERVE_S = 120.0
"""A run is not started with less than this left: it would spend the time building, not training (at most a
tenth of a short limit)."""

_UNITS = {"d": 86400, "h": 3600, "m": 60, "s": 1}
_DURATION = re.compile(r"(\d+(?:\.\d+)?)([dhms])")


def parse_duration(text: str) -> float:
    """'2h30m', '90m', '45s', '1d', '1h30m15s' or plain seconds ('5400') → seconds; ValueError otherwise."""
    text = text.strip().lower()
    if re.fullmatch(r"\d+(\.\d+)?", text):
        seconds = float(text)
    elif text and _DURATION.sub("", text) == "":
        parts = _DURATION.findall(text)
        units = [unit for _, unit in parts]
        if len(set(units)) != len(units) or units != sorted(units, key=lambda u: -_UNITS[u]):
            raise ValueError(f"invalid duration {text!r}: each unit once, largest first (e.g. 2h30m)")
        seconds = sum(float(number) * _UNITS[unit] for number, unit in parts)
    else:
        raise ValueError(f"invalid duration {text!r}: use e.g. 2h30m, 90m, 45s, 1d or a number of seconds")
    if seconds <= 0:
        raise ValueError(f"invalid duration {text!r}: it must be longer than zero")
    return seconds


@dataclass
class Deadline:
    """Ends at `at` (epoch seconds). `stop_requested` is polled once per episode end by one run."""

    at: float
    limit_s: float
    longest_episode_s: float = 0.0
    reached: bool = False
    _last_poll: float | None = field(default=None, repr=False)

    @classmethod
    def after(cls, seconds: float) -> "Deadline":
        return cls(time.time() + seconds, seconds)

    def remaining(self) -> float:
        return self.at - time.time()

    def leaves_time_to_start(self) -> bool:
        return self.remaining() > min(START_RESERVE_S, self.limit_s / 10)

    def or_asked(self, asked: Callable[[], bool] | None) -> Callable[[], bool]:
        """A run's stop poll: the deadline (polled every time: it times the episodes), or `asked` (a signal)."""
        return lambda: self.stop_requested() or (asked is not None and asked())

    def stop_requested(self) -> bool:
        """True from the first episode end where another episode as long as the longest so far (the time
        between polls, evaluations and checkpoints included), with a margin, and the final checkpoint would
        end past the deadline."""
        now = time.time()
        if self._last_poll is not None:
            self.longest_episode_s = max(self.longest_episode_s, now - self._last_poll)
        self._last_poll = now
        reserve = min(SAVE_RESERVE_S, self.limit_s / 10)
        self.reached = self.reached or now + 1.5 * self.longest_episode_s + reserve >= self.at
        return self.reached
