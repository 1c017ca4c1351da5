"""A report is written whole or not at all: into a staging folder beside its place, then moved in.

An interrupted report (Ctrl-C, a crash in a figure) leaves the previous report as it was, never a folder
of new figures beside an old README or a report without one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
from pathlib import Path
from typing import Iterator

from suite.core.errors import UsageError

INDEX = "README.md"
"""Moved in last: a report whose index is in place is complete."""


def check_out(out: Path) -> None:
    """UsageError where `out` (or a folder above it) is a file: a report is a folder of files."""
    for path in (out, *out.parents):
        if path.exists():
            if not path.is_dir():
                raise UsageError(f"--out {out}: {path} is a file, not a folder; give a folder for the report "
                                 "(it is created where it does not exist)")
            return


@contextlib.contextmanager
def staged(out: Path) -> Iterator[Path]:
    """A fresh folder to write the report into; on a clean exit its files replace those of the same names
    in `out` (the folder is created where missing; files of `out` that this report does not write are left
    alone). Signals are held while the files move, so the move is not cut halfway."""
    out = Path(out)
    check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    try:
        yield staging
        held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            _move_in(staging, out)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _move_in(staging: Path, out: Path) -> None:
    files = sorted((p for p in staging.rglob("*") if p.is_file()), key=lambda p: (p.name == INDEX, str(p)))
    out.mkdir(exist_ok=True)
    for path in files:
        target = out / path.relative_to(staging)
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.is_dir() and not target.is_symlink():
            raise UsageError(f"{target} is a folder where the report writes a file: move it away and report again")
        os.replace(path, target)
