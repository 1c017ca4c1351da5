"""A stopped run as one file that moves between machines (`suite pack`, `suite unpack`).

A run longer than the stretch a machine is held for must outlive that machine: stopped, it is packed
into one checksummed file (its tables, configuration, provenance and latest checkpoint, replay buffer
included), carried elsewhere, unpacked into a results directory and resumed there by the same command.

The file is a zip archive (stdlib `zipfile`, LZMA) of `manifest.json` and `run/<path>` for every file of
the run directory. Replay-buffer arrays (`.npy`) are stored byte-shuffled (every value's first bytes, then
every value's second bytes, ...): lossless, and it turns the zero high bytes of the small integer and flag
columns, and of a buffer's unfilled rows, into long runs that LZMA all but removes.

What arrives is untrusted input: nothing is written until every member is accounted for by the manifest,
has its recorded size and SHA-256, names a plain file under the run's own directory, and the checkpoint
loads as plain data (`weights_only=True`) and is vouched for by its own checksum manifest; a `.npy` must
hold plain numbers (no pickled objects). Then it is written into a staging folder inside the results
directory and renamed into place: a damaged or foreign file leaves nothing behind.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import stat
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from suite.core.errors import UsageError, shown
from suite.core.names import check_path_component
from suite.run import checkpoint, checksum, store
from suite.run.locks import RunLock
from suite.run.rundir import RunDir
from suite.run.state import FINISHED
from suite.run.store import RunKey

FORMAT = "amtd-suite stopped run"
VERSION = 1
SUFFIX = ".runpack"
MANIFEST = "manifest.json"
MEMBER_PREFIX = "run/"
SHUFFLED = "byteshuffle-chunks"
"""The encoding of a `.npy` file: its header as the member `run/<path>`, then its rows in chunks of CHUNK_ROWS,
each the member `run/<path>#<i>` with its values' bytes grouped by position (byte-shuffled)."""
CHUNK_ROWS = 16_384
"""Rows per chunk: shuffling and compressing one chunk at a time keeps a copy of one chunk in memory, not of the
whole buffer. (It does not make git store a carried file replaced by a later one as only its new chunks: measured,
git kept both whole; docs/reproducibility.md.)"""
MAX_CHUNKS = 100_000
MAX_PACK_BYTES = 16 * 2**30
MAX_FILE_BYTES = 16 * 2**30
MAX_UNPACKED_BYTES = 4 * 2**30
"""The most a packed run may unpack to, all its files together (they are checked in memory before anything is
written): a run of the paper's largest task at 10⁶ steps, Ant's full replay buffer, holds under 1 GiB, and a
file that claims more is refused before it is inflated."""
MAX_FILES = 100_000
MAX_DEPTH = 4
"""checkpoint/agent/replay/<file> is the deepest a run's file lies."""
LEFT_OUT = {".lock", f"checkpoint/{checkpoint.PREVIOUS}"}
"""Not carried: the lock is this machine's, the previous checkpoint is not needed after a clean stop."""


class CarryError(UsageError):
    """A file that is not a packed run of this suite, or is damaged, or cannot go where it would: one line."""


@dataclass(frozen=True)
class Packed:
    key: RunKey
    env_steps: int
    episodes: int
    files: int
    bytes_in: int
    bytes_out: int


def _shuffle(values: bytes, itemsize: int) -> bytes:
    """Values' bytes grouped by position within a value (all first bytes, then all second bytes, ...)."""
    return np.frombuffer(values, np.uint8).reshape(-1, itemsize).T.tobytes() if itemsize > 1 else values


def _unshuffle(data: bytes, itemsize: int) -> bytes:
    return np.frombuffer(data, np.uint8).reshape(itemsize, -1).T.tobytes() if itemsize > 1 else data


def chunks(data: bytes) -> tuple[bytes, list[bytes]]:
    """A `.npy` file as its header and its byte-shuffled chunks of CHUNK_ROWS rows."""
    header, values, itemsize, row_bytes = _split_npy(data)
    step = max(row_bytes, 1) * CHUNK_ROWS
    return header, [_shuffle(values[at:at + step], itemsize) for at in range(0, len(values), step)]


def joined(header: bytes, parts: list[bytes]) -> bytes:
    """The `.npy` file that `chunks` split (CarryError where the parts do not make one)."""
    _, _, itemsize, _ = _split_npy(header, payload=False)
    if any(len(part) % itemsize for part in parts):
        raise CarryError("a chunk is not a whole number of values")
    data = header + b"".join(_unshuffle(part, itemsize) for part in parts)
    _split_npy(data)
    return data


def _split_npy(data: bytes, payload: bool = True) -> tuple[bytes, bytes, int, int]:
    """(header, payload, item size, bytes per row) of a `.npy` file holding plain numbers (with `payload`
    False, of its header alone); CarryError otherwise."""
    handle = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(handle)
        read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read_header(handle)
    except (ValueError, OSError) as error:
        raise CarryError(f"not a .npy array ({error})") from None
    if dtype.hasobject:
        raise CarryError(f"a .npy array of {dtype} (objects are never loaded)")
    start = handle.tell()
    count = int(np.prod(shape)) * dtype.itemsize
    if payload and len(data) - start != count:
        raise CarryError(f"a .npy array whose payload is {len(data) - start:,} bytes where its header says {count:,}")
    rows = shape[0] if shape else 1
    return data[:start], data[start:], dtype.itemsize, count // rows if rows else 0


def _run_files(run_dir: Path) -> list[str]:
    """The run directory's files to carry, as relative POSIX paths, sorted."""
    files = []
    for folder, dirs, names in os.walk(run_dir, followlinks=False):
        dirs.sort()
        for name in sorted(names):
            relative = (Path(folder) / name).relative_to(run_dir).as_posix()
            if relative in LEFT_OUT or name.startswith(".") or name.endswith((".rrd", ".mp4")):
                continue
            files.append(relative)
    return files


def pack(run_dir: Path, out: Path) -> Packed:
    """Write the stopped run in `run_dir` to `out` (atomically). CarryError where it is not a stopped run
    with a checkpoint that can be trusted, or another process holds it."""
    run_dir = Path(run_dir)
    if not (run_dir / "config.json").is_file():
        raise CarryError(f"{run_dir} is not a run directory (no config.json)")
    store.check_run_tree(run_dir.parent, run_dir)
    lock = RunLock(run_dir)
    if not lock.acquire():
        raise CarryError(f"{run_dir} is being run by another process ({lock.holder()}); stop it first (it "
                         "checkpoints), then pack it")
    try:
        directory = RunDir(run_dir)
        state = directory.state()
        if state in FINISHED:
            raise CarryError(f"{run_dir} is {state}: a finished run needs no carrying (commit its directory; git "
                             "ignores its checkpoint)")
        latest = checkpoint.latest(directory.checkpoint)
        if latest is None:
            raise CarryError(f"{run_dir} has no checkpoint to resume from: nothing to carry")
        try:
            progress = checkpoint.read(latest)["progress"]
        except checkpoint.CorruptCheckpoint as error:
            raise CarryError(str(error)) from None
        config = store.read_json(directory.config_path)
        key = RunKey(config["run"]["profile"], config["run"]["env"], run_dir.parent.name, int(config["run"]["seed"]))
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
        os.close(fd)
        entries, bytes_in = [], 0
        try:
            with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_LZMA) as archive:
                for relative in _run_files(run_dir):
                    data = store.read_bytes(run_dir / relative, MAX_FILE_BYTES)
                    entry = {"path": relative, "size": len(data), "sha256": hashlib.sha256(data).hexdigest(),
                             "encoding": "plain"}
                    if relative.endswith(".npy"):
                        header, parts = chunks(data)
                        entry.update(encoding=SHUFFLED, chunks=len(parts))
                        archive.writestr(_member(relative), header)
                        for index, part in enumerate(parts):
                            archive.writestr(_chunk(relative, index), part)
                    else:
                        archive.writestr(_member(relative), data)
                    entries.append(entry)
                    bytes_in += len(data)
                manifest = {"format": FORMAT, "version": VERSION,
                            "run": {"profile": key.profile, "env": key.env, "method": key.algo, "seed": key.seed},
                            "state": str(state), "env_steps": int(progress["env_steps"]),
                            "episodes": int(progress["episodes"]), "files": entries}
                archive.writestr(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True))
            os.chmod(tmp, store.FILE_MODE)
            os.replace(tmp, out)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return Packed(key, manifest["env_steps"], manifest["episodes"], len(entries), bytes_in, out.stat().st_size)
    finally:
        lock.release()


def _member(relative: str) -> str:
    return MEMBER_PREFIX + relative


def _chunk(relative: str, index: int) -> str:
    return f"{MEMBER_PREFIX}{relative}#{index:05d}"


def _members(entry: dict) -> list[str]:
    """The archive's members that hold one manifest entry's file."""
    return [_member(entry["path"]), *(_chunk(entry["path"], i) for i in range(entry.get("chunks", 0)))]


def _fail(path: Path, why: str) -> CarryError:
    return CarryError(f"{path} is not a packed run that can be unpacked: {why}; nothing was written")


def read_manifest(path: Path) -> tuple[zipfile.ZipFile, dict]:
    """The open archive and its manifest, checked against the archive's members; CarryError otherwise."""
    path = Path(path)
    try:
        mode = os.stat(path, follow_symlinks=False).st_mode
    except OSError as error:
        raise CarryError(f"{path} cannot be read ({error.strerror or error})") from None
    if not stat.S_ISREG(mode):
        raise _fail(path, "not a regular file")
    if os.path.getsize(path) > MAX_PACK_BYTES:
        raise _fail(path, f"larger than {MAX_PACK_BYTES:,} bytes")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError) as error:
        raise _fail(path, f"not a zip archive ({error})") from None
    try:
        manifest = _checked_manifest(path, archive)
    except BaseException:
        archive.close()
        raise
    return archive, manifest


def _checked_manifest(path: Path, archive: zipfile.ZipFile) -> dict:
    infos = archive.infolist()
    names = [info.filename for info in infos]
    if len(names) != len(set(names)):
        raise _fail(path, "a member name appears twice")
    if MANIFEST not in names:
        raise _fail(path, f"no {MANIFEST} (not made by `suite pack`)")
    info = archive.getinfo(MANIFEST)
    if info.file_size > store.MAX_BYTES[".json"]:
        raise _fail(path, f"its {MANIFEST} is larger than {store.MAX_BYTES['.json']:,} bytes")
    try:
        manifest = json.loads(_read_member(archive, info, info.file_size))
    except (ValueError, UnicodeDecodeError) as error:
        raise _fail(path, f"its {MANIFEST} is not JSON ({type(error).__name__})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        named = shown(manifest.get("format")) if isinstance(manifest, dict) else "?"
        raise _fail(path, f"its {MANIFEST} is not one of `suite pack` (format {named})")
    if manifest.get("version") != VERSION:
        raise _fail(path, f"format version {shown(manifest.get('version'))}; this suite reads version {VERSION}")
    run = manifest.get("run")
    try:
        for field in ("profile", "env", "method"):
            check_path_component(run[field], f"its run's {field}")
        if not isinstance(run["seed"], int) or isinstance(run["seed"], bool) or run["seed"] < 0:
            raise UsageError(f"its seed {shown(run['seed'])} is not an integer >= 0")
        if not all(isinstance(manifest.get(k), int) for k in ("env_steps", "episodes")):
            raise UsageError("its env_steps and episodes are not integers")
        files = manifest["files"]
        if not isinstance(files, list) or len(files) > MAX_FILES:
            raise UsageError(f"its file list is not a list of at most {MAX_FILES:,} entries")
        for entry in files:
            _check_entry(entry)
    except (UsageError, KeyError, TypeError) as error:
        raise _fail(path, f"its {MANIFEST} is malformed ({error})") from None
    listed = {member for entry in files for member in _members(entry)}
    if len({entry["path"] for entry in files}) != len(files):
        raise _fail(path, "its manifest lists a file twice")
    members = set(names) - {MANIFEST}
    if members != listed:
        extra, missing = sorted(members - listed), sorted(listed - members)
        raise _fail(path, "its members and its manifest disagree (" + "; ".join(
            part for part in (f"not listed: {', '.join(extra[:3])}" if extra else "",
                              f"missing: {', '.join(missing[:3])}" if missing else "") if part) + ")")
    for name in listed:
        member = archive.getinfo(name)
        kind = stat.S_IFMT(member.external_attr >> 16)
        if member.is_dir() or kind not in (0, stat.S_IFREG):
            raise _fail(path, f"{member.filename} is not a plain file (a link or a folder)")
        if member.file_size > MAX_FILE_BYTES:
            raise _fail(path, f"{member.filename} is larger than {MAX_FILE_BYTES:,} bytes")
    inflated = sum(archive.getinfo(name).file_size for name in listed)
    if inflated > MAX_UNPACKED_BYTES or sum(entry["size"] for entry in files) > MAX_UNPACKED_BYTES:
        raise _fail(path, f"it unpacks to more than {MAX_UNPACKED_BYTES:,} bytes, more than any run this suite "
                          "writes")
    if "config.json" not in {entry["path"] for entry in files}:
        raise _fail(path, "it holds no config.json")
    return manifest


def _check_entry(entry) -> None:
    if not isinstance(entry, dict) or not isinstance(entry.get("path"), str):
        raise UsageError("a file entry without a path")
    parts = entry["path"].split("/")
    if len(parts) > MAX_DEPTH:
        raise UsageError(f"the path {shown(entry['path'])} lies deeper than a run's files")
    for part in parts:
        check_path_component(part, "a path's part")
    if entry["path"] in LEFT_OUT:
        raise UsageError(f"the path {shown(entry['path'])} is never carried")
    if not isinstance(entry.get("size"), int) or entry["size"] < 0 or entry["size"] > MAX_FILE_BYTES:
        raise UsageError(f"the size of {shown(entry['path'])} is not a byte count")
    digest = entry.get("sha256")
    if not isinstance(digest, str) or len(digest) != 64 or set(digest) - set("0123456789abcdef"):
        raise UsageError(f"the sha256 of {shown(entry['path'])} is not a digest")
    if entry.get("encoding") not in ("plain", SHUFFLED):
        raise UsageError(f"the encoding of {shown(entry['path'])} is {shown(entry.get('encoding'))}")
    if entry["encoding"] == SHUFFLED and not entry["path"].endswith(".npy"):
        raise UsageError(f"{shown(entry['path'])} is byte-shuffled but not a .npy array")
    count = entry.get("chunks", 0)
    if (not isinstance(count, int) or isinstance(count, bool) or not 0 <= count <= MAX_CHUNKS
            or (count and entry["encoding"] != SHUFFLED)):
        raise UsageError(f"the chunks of {shown(entry['path'])} are {shown(count)}")


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, size: int) -> bytes:
    """A member's bytes, never more than `size` of them (a member that inflates past its size is refused)."""
    with archive.open(info) as handle:
        data = handle.read(size + 1)
    if len(data) != size:
        raise CarryError(f"{info.filename} holds {'more' if len(data) > size else 'fewer'} bytes than recorded")
    return data


def _decoded(path: Path, archive: zipfile.ZipFile, entry: dict) -> bytes:
    """A member as the run's file (checked against its size and SHA-256); CarryError otherwise."""
    name = _member(entry["path"])
    try:
        read = lambda member: _read_member(archive, archive.getinfo(member), archive.getinfo(member).file_size)
        if entry["encoding"] == SHUFFLED:
            data = joined(read(name), [read(member) for member in _members(entry)[1:]])
        else:
            data = read(name)
            if entry["path"].endswith(".npy"):
                _split_npy(data)
    except CarryError as error:
        raise _fail(path, f"{name}: {error}") from None
    except Exception as error:  # noqa: BLE001 - a damaged member: BadZipFile (its CRC), lzma.LZMAError, EOFError
        raise _fail(path, f"{name} is damaged ({type(error).__name__})") from None
    if len(data) != entry["size"] or hashlib.sha256(data).hexdigest() != entry["sha256"]:
        raise _fail(path, f"{name} fails its checksum (changed or damaged after it was packed)")
    return data


def _check_contents(path: Path, manifest: dict, contents: dict[str, bytes]) -> None:
    """The unpacked files describe the run the manifest names, and its checkpoint can be resumed."""
    run = manifest["run"]
    try:
        config = json.loads(contents["config.json"])
        stored = config["run"]
        same = (stored["profile"], stored["env"], (config.get("method") or {}).get("name", run["method"]),
                stored["seed"]) == (run["profile"], run["env"], run["method"], run["seed"])
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise _fail(path, "its config.json is not a run's configuration") from None
    if not same:
        raise _fail(path, "its config.json describes another run than its manifest")
    for name in ("status.json", "segments.json"):
        if name in contents:
            try:
                json.loads(contents[name])
            except (ValueError, UnicodeDecodeError):
                raise _fail(path, f"its {name} is not JSON") from None
    names = [n for n in (f"checkpoint/{checkpoint.LATEST}", f"checkpoint/{checkpoint.PREVIOUS}") if n in contents]
    if not names:
        raise _fail(path, "it holds no checkpoint")
    try:
        digests = json.loads(contents[f"checkpoint/{checksum.MANIFEST}"])["sha256"]
    except (KeyError, ValueError, TypeError, UnicodeDecodeError):
        raise _fail(path, f"its checkpoint/{checksum.MANIFEST} is missing or unreadable") from None
    data = contents[names[0]]
    if not isinstance(digests, list) or hashlib.sha256(data).hexdigest() not in digests:
        raise _fail(path, f"its {names[0]} is not vouched for by its checkpoint/{checksum.MANIFEST}")
    try:
        state = torch.load(io.BytesIO(data), weights_only=True)
    except Exception as error:  # noqa: BLE001 - anything that is not plain data is refused
        raise _fail(path, f"its {names[0]} does not load with weights_only=True ({type(error).__name__})") from None
    if not isinstance(state, dict) or state.get("progress", {}).get("env_steps") != manifest["env_steps"]:
        raise _fail(path, f"its {names[0]} is not the checkpoint its manifest describes")


def unpack(path: Path, results: Path, replace: bool = False) -> tuple[RunKey, Path, dict]:
    """Put the packed run in `path` into `results`; returns its key, directory and manifest. CarryError (one
    line, nothing written) where the file is damaged or foreign, or the run is already there (unless
    `replace`: then it replaces a run that is not running and not finished)."""
    path, results = Path(path), Path(results)
    archive, manifest = read_manifest(path)
    with archive:
        contents = {entry["path"]: _decoded(path, archive, entry) for entry in manifest["files"]}
    _check_contents(path, manifest, contents)
    run = manifest["run"]
    key = RunKey(run["profile"], run["env"], run["method"], run["seed"])
    target = key.directory(results)
    store.check_run_tree(results, target)
    lock = None
    if target.exists() and any(target.iterdir()):
        if not replace:
            raise CarryError(f"{target} already holds a run; give --replace to replace it by the packed one "
                             f"({manifest['env_steps']:,} steps), or another --results")
        lock = RunLock(target)
        if not lock.acquire():
            raise CarryError(f"{target} is being run by another process ({lock.holder()}); nothing was written")
        if RunDir(target).state() in FINISHED:
            lock.release()
            raise CarryError(f"{target} holds a finished run; a packed stopped run does not replace it")
    try:
        results.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=results, prefix=".unpack-"))
        try:
            for relative, data in contents.items():
                destination = staging / relative
                destination.parent.mkdir(parents=True, exist_ok=True)
                store.write_atomic(destination, data)
            target.parent.mkdir(parents=True, exist_ok=True)
            if target.exists():
                old = Path(tempfile.mkdtemp(dir=results, prefix=".replaced-"))
                os.replace(target, old / "run")
                os.replace(staging, target)
                shutil.rmtree(old)
            else:
                os.replace(staging, target)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    finally:
        if lock is not None:
            lock.release()
    return key, target, manifest


def describe(path: Path) -> dict:
    """The manifest of a packed run, checked (what `suite unpack --dry-run` shows)."""
    archive, manifest = read_manifest(path)
    archive.close()
    return manifest

