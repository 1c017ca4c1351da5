"""A report is written whole or not at all: into a staging folder beside its place, then moved in.

An interrupted report (Ctrl-C, a crash in a figure) leaves the previous report as it was, never a folder
of new figures beside an old README or a report without one. A report lists its files in MANIFEST; the next
one into the same folder removes those of them it no longer writes (a figure of a task since dropped), and
nothing else: a folder holding other files keeps them, and a manifest naming anything but a plain file of
the folder itself (a path outside it, a link) removes nothing.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
from pathlib import Path
from typing import Iterator

from suite.core.errors import UsageError

INDEX = "README.md"
"""Moved in last: a report whose index is in place is complete."""
MANIFEST = ".report-files.json"
"""The report's files, relative to its folder: what the next report there may remove."""
MANIFEST_BYTES = 1_000_000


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
    in `out` (the folder is created where missing), and the files that the previous report there listed and
    this one does not write are removed (`out`'s other files are left alone). Signals are held while the
    files move, so the move is not cut halfway."""
    out = Path(out)
    check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    terminated = signal.signal(signal.SIGTERM, _interrupt)   # SIGTERM unwinds like Ctrl-C: the finally below runs
    try:
        yield staging
        held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            _move_in(staging, out)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
    finally:
        signal.signal(signal.SIGTERM, terminated)
        shutil.rmtree(staging, ignore_errors=True)


def _interrupt(signum, frame) -> None:
    """SIGTERM (a batch queue's stop, `kill`) while a report is written: stop as Ctrl-C does, so that its
    staging folder is removed; by default the process would die with the folder left beside the report."""
    raise KeyboardInterrupt


def _move_in(staging: Path, out: Path) -> None:
    files = sorted((p for p in staging.rglob("*") if p.is_file()), key=lambda p: (p.name == INDEX, str(p)))
    out.mkdir(exist_ok=True)
    written = [path.relative_to(staging).as_posix() for path in files]
    for path in files:
        target = out / path.relative_to(staging)
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.is_dir() and not target.is_symlink():
            raise UsageError(f"{target} is a folder where the report writes a file: move it away and report again")
        os.replace(path, target)
    for stale in _previous_files(out) - set(written) - {MANIFEST}:
        (out / stale).unlink()
    (out / MANIFEST).unlink(missing_ok=True)                 # never written through a link left in its place
    (out / MANIFEST).write_text(json.dumps(written, indent=1) + "\n")


def _previous_files(out: Path) -> set[str]:
    """The files the previous report in `out` listed that are still plain files of `out` (not links, not
    outside it); nothing where its manifest is missing, a link, too large or not a list of names."""
    manifest = out / MANIFEST
    if manifest.is_symlink() or not manifest.is_file() or manifest.stat().st_size > MANIFEST_BYTES:
        return set()
    try:
        listed = json.loads(manifest.read_text())
    except (ValueError, UnicodeDecodeError):
        return set()
    if not isinstance(listed, list):
        return set()
    kept = set()
    for name in listed:
        if not isinstance(name, str) or not name or name.startswith("/") or "\\" in name \
                or any(part in ("", ".", "..") for part in name.split("/")):
            continue
        path = out
        for part in name.split("/"):
            path = path / part
            if path.is_symlink():          # a link, or a path through one: it may lead outside `out`
                break
        else:
            if path.is_file():
                kept.add(name)
    return kept
