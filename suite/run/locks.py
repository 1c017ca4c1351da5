"""One lock per run, so that two matrices on one results directory never run the same run twice.

An `fcntl.flock` on `<run>/.lock`: the kernel releases it when the holding process dies, however it
dies (SIGKILL included), so a dead process never holds a run. The file records the holder's host and
pid for `suite status`. flock works across processes of one machine and on shared filesystems that
support it (NFSv4, most cluster filesystems); see the README's note on Ray.
"""

from __future__ import annotations

import fcntl
import os
import platform
from pathlib import Path


class RunLock:
    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / ".lock"
        self.handle = None

    def acquire(self) -> bool:
        """Take the lock without waiting; False if another live process holds it."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        handle = open(self.path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            return False
        handle.seek(0)
        handle.truncate()
        handle.write(f"{platform.node()} {os.getpid()}\n")
        handle.flush()
        self.handle = handle
        return True

    def holder(self) -> str:
        """Who holds the lock, as its file records it (host and pid)."""
        try:
            host, pid = self.path.read_text().split()
        except (OSError, ValueError):
            return "an unknown process"
        return f"pid {pid} on {host}"

    def release(self) -> None:
        if self.handle is not None:
            fcntl.flock(self.handle, fcntl.LOCK_UN)
            self.handle.close()
            self.handle = None

    def __enter__(self) -> bool:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
