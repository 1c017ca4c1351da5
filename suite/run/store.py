"""The results store: one directory per run, written atomically, read back as tidy DataFrames.

Layout: <results>/<profile>/<env>/<method>/seed-<n>/ holding (a method: a registered algorithm or a
named variant of one)
  config.json    the resolved configuration, the method (name, algorithm, display name, overrides) and
                 its provenance
  status.json    running / done / failed (with reason and traceback), wall time, steps per second
  segments.json  one record per start or resume: from which step, the commit, code digest, package
                 versions, host and command that computed it (runs stored before it have none)
  eval.csv       the evaluation curve, one row per evaluation
  episodes.csv   one row per training episode, with the agent's metrics
  checkpoint/    the state to resume from (never in git)
Every file is written to a temporary name beside it and renamed into place, so a process killed at
any instant leaves either the old file or the new one, never a torn one.
"""

from __future__ import annotations

import errno
import io
import json
import os
import stat
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np
import pandas as pd

from suite.core.errors import UsageError, described
from suite.core.names import one_line
from suite.run.state import RunState

class UnreadableFile(UsageError):
    """A stored file that cannot be read or does not agree with the run's recorded progress."""


class UnsafeRunDir(UsageError):
    """A run directory holds a link or a special file where the suite reads or writes: it is never run,
    resumed or written to (whatever a results directory holds must not make the suite write outside it)."""


MAX_BYTES = {".json": 16 * 2**20, ".csv": 1 * 2**30, "": 4096}
"""The most bytes the suite reads of a stored file, by suffix: config, status and segments JSON 16 MiB
(thousands of times what a run writes), tables 1 GiB (a 10⁶-episode episodes.csv is about 200 MB), the
lock's holder line 4 KiB. A larger file is corrupt: `/dev/zero` in a results directory must not be read."""

_KINDS = {stat.S_IFIFO: "a FIFO", stat.S_IFCHR: "a character device", stat.S_IFBLK: "a block device",
          stat.S_IFSOCK: "a socket", stat.S_IFDIR: "a directory"}


def read_bytes(path: Path, limit: int | None = None) -> bytes:
    """A stored file's bytes, or UnreadableFile naming it where it is a symbolic link, not a regular file
    (a FIFO would hang the reader, a device never end) or larger than its kind's MAX_BYTES."""
    path = Path(path)
    limit = MAX_BYTES.get(path.suffix, MAX_BYTES[".csv"]) if limit is None else limit
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise UnreadableFile(f"{path} is a symbolic link, not a file of the run: it is not followed") from None
        raise UnreadableFile(f"{path} cannot be read ({error.strerror or error})") from None
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise UnreadableFile(f"{path} is {_KINDS.get(stat.S_IFMT(info.st_mode), 'not a regular file')}, not a "
                                 "file of the run: it is not read")
        if info.st_size > limit:
            raise UnreadableFile(f"{path} is larger than {limit:,} bytes, the most a {path.suffix or 'lock'} file "
                                 "of a run may hold: it is not read")
        data = handle.read(info.st_size + 1)     # what the file holds (a buffer of the limit would cost its size)
        if len(data) > info.st_size:             # it grew while read: read on, still bounded
            data += handle.read(limit + 1 - len(data))
    if len(data) > limit:
        raise UnreadableFile(f"{path} is larger than {limit:,} bytes, the most a {path.suffix or 'lock'} file "
                             "of a run may hold: it is not read")
    return data


def check_run_tree(results: Path, run_dir: Path) -> None:
    """UnsafeRunDir, naming the path, where the run directory, a folder between it and `results`, or anything
    inside it is a symbolic link or a special file (FIFO, device, socket): the suite writes only into
    folders and files it made."""
    results, run_dir = Path(results), Path(run_dir)
    try:
        between = run_dir.relative_to(results).parts
    except ValueError:
        between = (run_dir.name,)
        results = run_dir.parent
    path = results
    for part in between:
        path = path / part
        if path.is_symlink():
            raise UnsafeRunDir(f"{path} is a symbolic link: the suite does not run, resume or write a run through "
                               "a link it did not make; replace it with the directory itself")
    if not run_dir.exists():
        return
    for folder, dirs, files in os.walk(run_dir, followlinks=False):
        for name in dirs + files:
            entry = Path(folder) / name
            mode = os.lstat(entry).st_mode
            if stat.S_ISLNK(mode):
                raise UnsafeRunDir(f"{entry} is a symbolic link: the suite does not write through a link it did "
                                   "not make; replace it with the file or directory itself, or remove the run")
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                raise UnsafeRunDir(f"{entry} is {_KINDS.get(stat.S_IFMT(mode), 'a special file')}, not a file "
                                   "the suite wrote; remove it or the run")


def check_not_shared(run_dir: Path) -> None:
    """UnsafeRunDir, naming the file, where a file of the run is a hard link shared with another file (a run
    copied with `cp -al`, a backup tool's snapshot): a run writes some files in place (its replay buffer, its
    undo log), and would write the other copy's, or a file outside the results directory, through it."""
    for folder, _, files in os.walk(run_dir, followlinks=False):
        for name in files:
            entry = Path(folder) / name
            links = os.lstat(entry).st_nlink
            if links > 1:
                raise UnsafeRunDir(f"{entry} is a hard link shared with another file ({links} links): the run would "
                                   "write through it; copy the run with `cp -a` (not `cp -al`), or remove that file")


def warn(message: str) -> None:
    """One line on stderr for a stored run that a reader skips (control characters of stored names and text
    made spaces: a folder name must not move the cursor or clear the terminal)."""
    print(f"warning: {one_line(message)}", file=sys.stderr, flush=True)


@dataclass(frozen=True, order=True)
class RunKey:
    profile: str
    env: str
    algo: str
    seed: int

    def directory(self, results: Path) -> Path:
        return Path(results) / self.profile / self.env / self.algo / f"seed-{self.seed}"

    def __str__(self) -> str:
        return f"{self.env}/{self.algo}/seed-{self.seed} ({self.profile})"


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


FILE_MODE = _file_mode()
"""The mode of every file the store writes: the usual one under the process's umask (mkstemp's own 0600
would make results unreadable to the others on a shared filesystem)."""


def write_atomic(path: Path, data: bytes) -> None:
    """`data` as `path`, atomically, in a folder that exists: a writer never recreates a folder deleted under
    it (a run whose results directory is removed while it runs fails, FileNotFoundError, instead of
    leaving a run directory of a status and no configuration)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
"""The errors of a full disk (or quota, or file-size limit)."""
def disk_full(error: BaseException, where: object = None) -> str | None:
    """One line saying that the disk is full, naming the file (the error's, else `where`), where `error` is an
    OSError of a full disk, a quota or a file-size limit (NO_SPACE; a checkpoint's torch.save failure is raised
    as one); None else."""
    if not isinstance(error, OSError) or error.errno not in NO_SPACE:
        return None
    path = error.filename or where
    return f"the disk is full{f' writing {path}' if path else ''} ({error.strerror or error}; or a quota or " \
           "file-size limit)"


def write_small_file_on_full_disk(path: Path, data: bytes) -> None:
    """`data` written over `path`'s own blocks: where the disk is full, a new file cannot be made, but a
    small file that exists can still be rewritten (not atomically: for a status that must not stay wrong)."""
    with open(path, "r+b") as handle:
        handle.write(data)
        handle.truncate()
        handle.flush()
        os.fsync(handle.fileno())


def dumps(payload: Any) -> str:
    return json.dumps(payload, indent=2, sort_keys=True, default=str) + "\n"


def write_json(path: Path, payload: Any) -> None:
    write_atomic(path, dumps(payload).encode())


def read_json(path: Path) -> Any:
    """A stored JSON file; UnreadableFile, naming it, where it is empty, garbled or not UTF-8."""
    try:
        return json.loads(read_bytes(path).decode())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise UnreadableFile(f"{path} is not readable JSON ({type(error).__name__}: {error})") from None


def as_stored(payload: Any) -> Any:
    """`payload` as it reads back from JSON (tuples as lists, paths as strings)."""
    return json.loads(dumps(payload))


def differences(stored: dict, wanted: dict) -> list[str]:
    """The keys in which a stored record differs from `wanted`, compared as JSON stores them (tuples as lists,
    paths as strings): a stored run's configuration or a stored study's definition against the one asked for."""
    wanted = as_stored(wanted)
    return sorted(k for k in set(stored) | set(wanted) if stored.get(k) != wanted.get(k))


def write_table(path: Path, rows: list[dict]) -> None:
    buffer = io.StringIO()
    pd.DataFrame(rows).to_csv(buffer, index=False)
    write_atomic(path, buffer.getvalue().encode())


def read_status(run_dir: Path) -> dict | None:
    """status.json as a dict naming a state (None where there is none yet); UnreadableFile otherwise."""
    path = Path(run_dir) / "status.json"
    if not (path.exists() or path.is_symlink()):
        return None
    status = read_json(path)
    if not isinstance(status, dict):
        raise UnreadableFile(f"{path} holds {described(status)}, not a run's status (a JSON object)")
    if "state" not in status:
        raise UnreadableFile(f"{path} names no state")
    return status


def _check_directory(run_dir: Path, config: dict) -> None:
    """UnreadableFile where config.json describes another run than its directory's place says
    (<profile>/<env>/<method>/seed-<n>: a copied or renamed run): profile, environment, method and seed
    must agree."""
    run, method = config["run"], config.get("method") or {}
    stored = {"profile": run.get("profile"), "env": run.get("env"),
              "method": method.get("name"), "seed": run.get("seed")}
    placed = {"profile": run_dir.parents[2].name, "env": run_dir.parents[1].name, "method": run_dir.parent.name,
              "seed": run_dir.name.removeprefix("seed-")}
    stored["seed"] = None if stored["seed"] is None else str(stored["seed"])
    differ = [f"{name} {stored[name]!r} (its directory: {placed[name]!r})" for name in placed
              if stored[name] is not None and stored[name] != placed[name]]
    if differ:
        raise UnreadableFile(f"{run_dir / 'config.json'} describes another run than its directory: "
                             + ", ".join(differ))


def _key_of(run_dir: Path, config: dict) -> RunKey:
    run = config["run"]
    return RunKey(run["profile"], run["env"], run_dir.parent.name, int(run["seed"]))


def iter_run_dirs(results: Path, nested: bool = False) -> Iterator[tuple[RunKey, Path]]:
    """Every run directory under `results` (those with a config.json, or a status.json that lost its
    config.json: a corrupt run, named by its readers), in a stable order: at the store's own depth
    (<profile>/<env>/<method>/seed-<n>), or with `nested` at any depth (tuning trials, copies). With `nested`,
    a run whose config.json cannot be read is skipped with a warning naming it."""
    results = Path(results)
    pattern = "seed-*/{}" if nested else "*/*/*/seed-*/{}"
    glob = results.rglob if nested else results.glob
    found = {path.parent for name in ("config.json", "status.json") for path in glob(pattern.format(name))}
    for run_dir in sorted(found):
        config = run_dir / "config.json"
        if nested:
            try:
                yield _key_of(run_dir, read_json(config)), run_dir
                continue
            except (UnreadableFile, KeyError, ValueError, TypeError, AttributeError):
                pass                # named by its place, as at the store's depth; its reader says it is corrupt
        algo_dir = run_dir.parent
        env_dir = algo_dir.parent
        try:
            seed = int(run_dir.name.split("-", 1)[1])
        except ValueError:
            warn(f"skipping {run_dir}: not a seed-<n> directory")
            continue
        yield RunKey(env_dir.parent.name, env_dir.name, algo_dir.name, seed), run_dir


LOST_CONFIG = ("{run_dir} holds a status.json but no config.json (removed while the run ran, or cut from a copy): "
               "what it computed cannot be told; `suite run --all --retry-failed` runs it again from zero")


def _key_columns(key: RunKey) -> dict:
    return {"profile": key.profile, "env": key.env, "algo": key.algo, "seed": key.seed}


def alive_here(status: dict) -> bool:
    """Whether the process a `running` status names still lives (known only on its own host)."""
    import platform
    if status.get("host") != platform.node() or not status.get("pid"):
        return True
    try:
        os.kill(int(status["pid"]), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


RUN_COLUMNS = ["profile", "env", "algo", "seed", "algorithm", "display", "state", "reason", "budget", "unit",
               "env_steps", "episodes", "wall_time_s", "steps_per_second", "starts", "commit", "code_digest", "path",
               "episodes_to_max_return"]
"""The columns of `load_runs`, every one present whatever the store holds (a store of corrupt runs only too)."""


@dataclass(frozen=True)
class StoredRuns:
    runs: pd.DataFrame              # one row per run (`load_runs`)
    evaluations: pd.DataFrame       # the done runs' eval.csv, read once, as `load_evaluations` has them


def load_runs(results: Path, nested: bool = False) -> pd.DataFrame:
    """One row per run: its key (algo: the method, a registered algorithm or a named variant), the
    algorithm, its display name, state, budget and timings. A `running` run whose process is gone is
    `stale`; a run whose config.json or status.json cannot be read, whose config.json describes another run
    than its directory, or which is done but whose eval.csv cannot be trusted, is `corrupt`, with the reason
    (and a warning naming it): counted and named, never dropped."""
    return read_runs(results, nested).runs


def read_runs(results: Path, nested: bool = False) -> StoredRuns:
    """`load_runs`' table and, read in the same pass (a done run's eval.csv is read to trust it), the done
    runs' evaluations: what a report needs, each file read once."""
    rows, evaluations = [], []
    for key, run_dir in iter_run_dirs(results, nested):
        try:
            status = read_status(run_dir) or {"state": RunState.NEW}
            if not (run_dir / "config.json").exists():
                raise UnreadableFile(LOST_CONFIG.format(run_dir=run_dir))
            config = read_json(run_dir / "config.json")
            if not isinstance(config, dict) or not isinstance(config.get("run"), dict):
                raise UnreadableFile(f"{run_dir / 'config.json'} holds {described(config)}, not a run's configuration")
            run, method = config["run"], config.get("method", {})
            _check_directory(run_dir, config)
            state = status.get("state")
            if state not in set(RunState):
                raise UnreadableFile(f"{run_dir / 'status.json'} holds an unknown state {state!r}; valid states: "
                                     f"{', '.join(RunState)}")
            for field in ("env_steps", "episodes", "wall_time_s", "steps_per_second", "starts"):
                if not (status.get(field) is None or isinstance(status[field], (int, float))
                        and not isinstance(status[field], bool)):
                    raise UnreadableFile(f"{run_dir / 'status.json'}: {field} is {described(status[field])}, not a "
                                         "number")
            curve = read_table(run_dir, "eval.csv") if state == RunState.DONE else None
            if state == RunState.RUNNING and not alive_here(status):
                state = RunState.STALE
            rows.append({**_key_columns(key), "algorithm": run.get("algo", key.algo), "display": method.get("display"),
                         "state": state, "reason": status.get("reason"),
                         "budget": run["budget"], "unit": run["unit"],
                         "env_steps": status.get("env_steps"), "episodes": status.get("episodes"),
                         "wall_time_s": status.get("wall_time_s"),
                         "steps_per_second": status.get("steps_per_second"),
                         "starts": status.get("starts"),
                         "episodes_to_max_return": status.get("episodes_to_max_return"),
                         "commit": config["provenance"]["commit"],
                         "code_digest": config["provenance"].get("code_digest"), "path": str(run_dir)})
            if curve is not None:
                evaluations.append((key, curve))
        except (UnreadableFile, KeyError, TypeError, AttributeError) as error:
            reason = str(error) if isinstance(error, UnreadableFile) else f"{type(error).__name__}: {error}"
            warn(f"{run_dir} is corrupt: {reason}")
            rows.append({**_key_columns(key), "state": RunState.CORRUPT, "reason": reason, "path": str(run_dir)})
    return StoredRuns(pd.DataFrame(rows, columns=RUN_COLUMNS), _tidy(evaluations))


RECORDED_ROWS = {"eval.csv": "evaluations", "episodes.csv": "episodes"}
"""The status field that a finished run's table must have as many rows as."""
FINITE_COLUMNS = {"eval.csv": ("step", "return_mean"), "episodes.csv": ("step", "return")}
"""The columns of a table that every reader relies on: present, numeric and finite in every row."""


def read_table(run_dir: Path, name: str) -> pd.DataFrame | None:
    """One stored table of a run, checked against the run's recorded progress once it is done;
    UnreadableFile where it cannot be parsed or has lost rows. None where it does not exist or is empty."""
    path = Path(run_dir) / name
    if not path.is_symlink() and (not path.exists() or path.stat().st_size == 0):
        return None
    data = read_bytes(path)
    if not data:
        return None
    try:
        table = pd.read_csv(io.BytesIO(data))
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as error:
        raise UnreadableFile(f"{path} is not a readable table ({type(error).__name__}: {error})") from None
    for column in FINITE_COLUMNS.get(name, ()):
        if column not in table:
            raise UnreadableFile(f"{path} has no {column} column (its columns: {', '.join(map(str, table.columns))[:200]})")
        values = pd.to_numeric(table[column], errors="coerce")
        bad = ~np.isfinite(values.to_numpy(dtype=float))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise UnreadableFile(f"{path}: {column} in row {row + 1} is {str(table[column].iloc[row])[:40]!r}, "
                                 "not a finite number")
    status = read_status(run_dir) or {}
    recorded = status.get(RECORDED_ROWS.get(name, ""))
    if status.get("state") == RunState.DONE and recorded is not None and len(table) != recorded:
        raise UnreadableFile(f"{path} has {len(table)} rows, but the finished run recorded {recorded}: the file "
                             "was cut or changed after it was written")
    return table


def run_dirs_of(runs: pd.DataFrame) -> list[tuple[RunKey, Path]]:
    """The key and directory of each of `load_runs`' rows."""
    return [(RunKey(r.profile, r.env, r.algo, int(r.seed)), Path(r.path)) for r in runs.itertuples()]


def load_table(run_dirs: Iterable[tuple[RunKey, Path]], name: str) -> pd.DataFrame:
    """Table `name` of each (key, run directory) as one tidy DataFrame (profile, env, algo, seed, then its
    columns); a run whose table cannot be read is skipped with a warning naming it."""
    tables = []
    for key, run_dir in run_dirs:
        try:
            table = read_table(run_dir, name)
        except UnreadableFile as error:
            warn(f"skipping {run_dir}: {error}")
            continue
        if table is not None:
            tables.append((key, table))
    return _tidy(tables)


def _tidy(tables: list[tuple[RunKey, pd.DataFrame]]) -> pd.DataFrame:
    if not tables:
        return pd.DataFrame()
    keys, frames = zip(*tables)
    lengths = [len(f) for f in frames]
    table = pd.concat(frames, ignore_index=True)
    columns = {column: np.repeat([getattr(k, column) for k in keys], lengths)
               for column in ("profile", "env", "algo", "seed")}
    return pd.concat([pd.DataFrame(columns), table], axis=1)


def load_evaluations(results: Path) -> pd.DataFrame:
    """Every evaluation point of every run as one tidy DataFrame (profile, env, algo, seed, step, ...)."""
    return load_table(iter_run_dirs(results), "eval.csv")


def load_episodes(results: Path) -> pd.DataFrame:
    """Every training episode of every run as one tidy DataFrame."""
    return load_table(iter_run_dirs(results), "episodes.csv")


def list_traces(run_dirs: Iterable[tuple[RunKey, Path]]) -> pd.DataFrame:
    """One row per stored episode trace (traces/episode-<n>.csv) of each (key, run directory): its run key,
    episode and path. Traces are read one at a time, on demand, since a long run holds hundreds of them."""
    rows = [{**_key_columns(key), "episode": int(path.stem.split("-", 1)[1]), "path": str(path)}
            for key, run_dir in run_dirs for path in run_dir.glob("traces/episode-*.csv")]
    return pd.DataFrame(rows, columns=["profile", "env", "algo", "seed", "episode", "path"])
