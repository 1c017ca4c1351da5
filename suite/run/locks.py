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
        """Take the lock without waiting; False if another live process holds it. `store.UnsafeRunDir` where
        the run directory holds a link or a special file (the lock itself included: it is never followed)."""
        from suite.run.store import check_run_tree
        check_run_tree(self.path.parent.parents[3], self.path.parent)    # <results>/<profile>/<env>/<method>/seed-<n>
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW | os.O_NONBLOCK, 0o666)
        except OSError as error:
            from suite.run.store import UnsafeRunDir
            raise UnsafeRunDir(f"{self.path} cannot be opened as the run's lock ({error.strerror or error})") from None
        links = os.fstat(fd).st_nlink
        if links > 1:                               # O_NOFOLLOW stops symbolic links only
            os.close(fd)
            from suite.run.store import UnsafeRunDir
            raise UnsafeRunDir(f"{self.path} is a hard link shared with another file ({links} links): writing the "
                               "lock would write that file too; remove the lock (it is remade) or copy the run with "
                               "`cp -a`, not `cp -al`")
        handle = os.fdopen(fd, "a+")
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
        from suite.run.store import UnreadableFile, read_bytes
        try:
            host, pid = read_bytes(self.path).decode().split()
        except (UnreadableFile, UnicodeDecodeError, ValueError):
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
