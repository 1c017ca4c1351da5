"""SHA-256 digests of a run's recent checkpoints, kept in one manifest beside them (`checksums.json`), so
that a checkpoint changed or cut after it was written is recognised when it is read instead of trusted.

One manifest of the recent digests, written before the files are renamed, keeps every checkpoint on disk
verifiable at every instant of a save (a digest per file, moved along with its file, would leave a moment
where a file and its digest disagree)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from suite.run.store import write_atomic

MANIFEST = "checksums.json"
KEEP = 3
"""Digests kept: the checkpoint being written, the current one and the previous one."""


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def known(directory: Path) -> list[str] | None:
    """The recorded digests of the checkpoints in `directory`; None where none were recorded (a checkpoint
    written before checksums existed)."""
    path = Path(directory) / MANIFEST
    if not path.exists():
        return None
    try:
        return list(json.loads(path.read_text())["sha256"])
    except (ValueError, KeyError, TypeError):
        return []                                 # an unreadable manifest vouches for nothing


def record(directory: Path, digest: str, existing: list[Path] = ()) -> None:
    """Add `digest` to the manifest, keeping the most recent ones; a first manifest also vouches for the
    checkpoints already there (they were loaded and used)."""
    digests = known(directory)
    if digests is None:
        digests = [sha256(p) for p in existing if p.exists()]
    digests = [d for d in digests if d != digest][-(KEEP - 1):] + [digest]
    write_atomic(Path(directory) / MANIFEST, (json.dumps({"sha256": digests}, indent=2) + "\n").encode())


def verified(path: Path) -> bool | None:
    """True where `path`'s digest is recorded, False where it is not, None where nothing was recorded."""
    digests = known(Path(path).parent)
    return None if digests is None else sha256(path) in digests
