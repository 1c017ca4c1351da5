"""What a stored number was produced with: commit, package versions, machine, command line."""

from __future__ import annotations

import hashlib
import platform
import re
import subprocess
import sys
from functools import cache
from importlib import metadata
from pathlib import Path

PACKAGES = ("torch", "numpy", "gymnasium", "mujoco", "box2d", "pandas", "scipy")

CPU_KERNELS = "torch CPU kernels"
"""The instruction set torch's CPU kernels dispatch to (AVX2, AVX512, ...): recorded beside the versions,
since the same code and packages compute other numbers on another one (a td3 critic loss departs by 1.5e-8
within 20 episodes between AVX2 and the default kernels: docs/reproducibility.md)."""

COMPUTING_PACKAGES = ("torch", "numpy", "gymnasium", "mujoco", "box2d", CPU_KERNELS)
"""What can change what a run computes besides its code (the simulator, the networks, the arrays and the
kernels that compute them): a stored run resumed under another version of one may not compute what an
uninterrupted run would."""


def version_changes(recorded: dict, current: dict) -> list[str]:
    """'mujoco 4.0.1 → 4.1.0' for each of COMPUTING_PACKAGES whose recorded version differs from `current`
    (a package the run did not record is not compared)."""
    return [f"{name} {recorded[name]} → {current.get(name)}" for name in COMPUTING_PACKAGES
            if isinstance(recorded.get(name), str) and recorded[name] != current.get(name)]


CODE_PATHS = ("suite", "algorithms", "baselines", "experiments", "pyproject.toml")
"""What decides a run's numbers: only local changes here make a commit '-dirty' (results and reports do not)."""


COMPUTE_PATHS = ("algorithms", "baselines", "suite/core", "suite/envs", "suite/methods", "suite/run", "suite/data")
"""The source that computes a run (agents, harness, environments, configuration and its defaults); not the
CLI, the matrix planner, the report, the tuner or the docs. Its digest tells whether two runs of a study
were computed by the same code, whatever commits they record."""


def code_digest(files: dict[str, bytes]) -> str:
    """SHA-256 over the (path, content) pairs of the compute source, in path order (the first 16 hex digits)."""
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.encode() + b"\0" + hashlib.sha256(files[path]).digest())
    return digest.hexdigest()[:16]


def compute_files(root: Path) -> dict[str, bytes]:
    """The compute source under `root` as it is on disk: every .py, .toml and .csv file of COMPUTE_PATHS."""
    return {path.relative_to(root).as_posix(): path.read_bytes()
            for top in COMPUTE_PATHS for path in sorted((root / top).rglob("*"))
            if path.suffix in (".py", ".toml", ".csv") and "__pycache__" not in path.parts}


COMMIT = re.compile(r"[0-9a-f]{40}")


@cache
def digest_at_commit(commit: str) -> str | None:
    """The code digest of a clean commit of this repository, from git (for runs recorded before the digest
    was): the same rule as `compute_files`, and where that commit predates the suite/run layout also every
    top-level suite/*.py (the harness lived there; a superset, so that two commits whose harness differed
    never share a digest). None for a '-dirty' commit (its changes were never committed), an unknown one, or
    anything that is not a 40-digit hex commit (a recorded commit is data: it never reaches git as an option)."""
    if not COMMIT.fullmatch(commit or ""):
        return None
    root = Path(__file__).resolve().parents[2]
    try:
        listing = subprocess.run(["git", "ls-tree", "-r", "--full-tree", commit, "--", "algorithms", "baselines", "suite"],
                                 cwd=root, capture_output=True, text=True, check=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    blobs = {}
    for line in listing.splitlines():
        meta, path = line.split("\t", 1)
        blobs[path] = meta.split()[2]
    old_layout = not any(path.startswith("suite/run/") for path in blobs)
    chosen = {path: blob for path, blob in blobs.items()
              if Path(path).suffix in (".py", ".toml", ".csv") and "__pycache__" not in path
              and (any(path == top or path.startswith(top + "/") for top in COMPUTE_PATHS)
                   or (old_layout and path.count("/") == 1 and path.startswith("suite/")))}
    try:
        contents = subprocess.run(["git", "cat-file", "--batch"], cwd=root, capture_output=True, check=True, timeout=60,
                                  input="".join(f"{blob}\n" for blob in chosen.values()).encode()).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    files, offset = {}, 0
    for path in chosen:
        header_end = contents.index(b"\n", offset)
        size = int(contents[offset:header_end].split()[2])
        files[path] = contents[header_end + 1:header_end + 1 + size]
        offset = header_end + 1 + size + 1
    return code_digest(files)


@cache
def running_code_digest() -> str:
    return code_digest(compute_files(Path(__file__).resolve().parents[2]))


@cache
def _git_state() -> tuple[str, tuple[str, ...]]:
    """The commit of the source tree the suite runs from, and the code files that differ from it."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, check=True, timeout=10).stdout.strip()
        changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", *CODE_PATHS],
                                 cwd=root, capture_output=True, text=True, check=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown", ()
    return commit, tuple(line[3:] for line in changed.splitlines() if line.strip())


def git_commit() -> str:
    """The commit, with '-dirty' when the code (not results or reports) has local changes."""
    commit, changed = _git_state()
    return commit + ("-dirty" if changed else "")


def changed_code() -> list[str]:
    """The code files that differ from the commit (recorded beside a '-dirty' commit)."""
    return list(_git_state()[1])


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    versions[CPU_KERNELS] = cpu_kernels()
    return versions


def cpu_kernels() -> str:
    import torch
    return torch.backends.cpu.get_cpu_capability()


def provenance() -> dict:
    """What computes a run from here: the commit and its local changes, the compute source's digest, the
    package versions, the machine and the command line (recorded at a run's first start and at every
    start or resume, as one of its segments)."""
    return {
        "commit": git_commit(),
        "changed_files": changed_code(),
        "code_digest": running_code_digest(),
        "packages": package_versions(),
        "host": platform.node(),
        "platform": platform.platform(),
        "command": " ".join(sys.argv),
    }
