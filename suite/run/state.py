"""The states of a run, spelled once: those status.json stores and those read off the store."""

from __future__ import annotations

from enum import StrEnum


class RunState(StrEnum):
    """A StrEnum: stored and compared as its plain string ("done"), so every status.json stays readable."""

    NEW = "new"
    """Nothing stored yet, or nothing to resume from (derived)."""
    PARTIAL = "partial"
    """Stopped or interrupted with a checkpoint to resume from (derived)."""
    RUNNING = "running"
    STOPPED = "stopped"
    """Asked to stop (SIGINT/SIGTERM, the tuner), checkpointed first."""
    DONE = "done"
    PRUNED = "pruned"
    """Ended early by a tuner's pruner."""
    FAILED = "failed"
    """The run raised, or its process died; `reason` says which."""
    CORRUPT = "corrupt"
    """A stored file cannot be trusted: a checkpoint failed its checksum or does not load as plain data, a
    status, configuration or finished table is unreadable or disagrees with the run, or the run directory holds
    a link or a special file. Never used; `--retry-failed` sets a bad checkpoint aside, or starts from zero."""
    CONFLICT = "conflict"
    """The store holds this run with another configuration (derived; never touched)."""
    STALE = "stale"
    """status.json says running, but the process it names is gone (derived)."""
    LOCKED = "locked"
    """Another live process holds the run's lock (derived)."""


FINISHED = frozenset({RunState.DONE, RunState.PRUNED})
"""States a run never leaves: executing it again changes nothing."""
RETRIED = frozenset({RunState.FAILED, RunState.CORRUPT})
"""States that `--retry-failed` runs again: a failed run from its last checkpoint, a corrupt one from its
last good checkpoint, else from zero."""
ENDED = frozenset({RunState.DONE, RunState.PRUNED, RunState.FAILED, RunState.STOPPED, RunState.CORRUPT})
"""States a worker records as its outcome: a process that exits without one died."""
TO_RUN = frozenset({RunState.NEW, RunState.PARTIAL})
"""States the matrix starts or resumes."""
