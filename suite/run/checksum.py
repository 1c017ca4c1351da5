"""SHA-256 digests of a run's recent checkpoints, kept in one manifest beside them (`checksums.json`), so
that a checkpoint changed or cut after it was written is recognised when it is read instead of trusted.

One manifest of the recent digests, written before the files are renamed, keeps every checkpoint on disk
verifiable at every instant of a save (a digest per file, moved along with its file, would leave a moment
where a file and its digest disagree). A checkpoint the manifest does not vouch for (no manifest, an
unreadable one, its digest absent) is never resumed silently."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from suite.run.store import write_atomic

MANIFEST = "checksums.json"
KEEP = 3
"""Digests kept: the checkpoint being written, the current one and the previous one."""


class UnreadableManifest(ValueError):
    """The manifest is missing or cannot be read: it vouches for nothing."""


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def known(directory: Path) -> list[str]:
    """The recorded digests of the checkpoints in `directory`; UnreadableManifest names what is wrong."""
    path = Path(directory) / MANIFEST
    try:
        digests = json.loads(path.read_text())["sha256"]
    except FileNotFoundError:
        raise UnreadableManifest(f"the manifest {path} is missing") from None
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise UnreadableManifest(f"the manifest {path} is unreadable ({type(error).__name__})") from None
    if not isinstance(digests, list) or not all(isinstance(d, str) for d in digests):
        raise UnreadableManifest(f"the manifest {path} is unreadable (sha256 is not a list of digests)")
    return digests


def record(directory: Path, digest: str) -> None:
    """Add `digest` to the manifest, keeping the most recent ones (an unreadable manifest starts afresh)."""
    try:
        digests = known(directory)
    except UnreadableManifest:
        digests = []
    digests = [d for d in digests if d != digest][-(KEEP - 1):] + [digest]
    write_atomic(Path(directory) / MANIFEST, (json.dumps({"sha256": digests}, indent=2) + "\n").encode())


def why_not_vouched(path: Path) -> str | None:
    """None where the manifest vouches for `path`; otherwise why not, naming the manifest or the file."""
    try:
        digests = known(Path(path).parent)
    except UnreadableManifest as error:
        return str(error)
    if sha256(path) not in digests:
        return (f"{path} fails its checksum (its SHA-256 is not in {Path(path).parent / MANIFEST}: the file was "
                "changed or cut after it was written)")
    return None
