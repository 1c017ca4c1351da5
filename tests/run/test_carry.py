"""A stopped run carried as one file: packed, unpacked into another results directory, resumed to exactly the
numbers of an uninterrupted run; a damaged, foreign or hostile file is one line, exit 2, nothing written."""

import hashlib
import io
import json
import os
import stat
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from conftest import suite_cli
from suite.run import carry
from suite.run.locks import RunLock
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.state import RunState

SMALL = {"actor_hidden": [16], "critic_hidden": [16]}


def stopped_run(results: Path, algo: str = "td3", steps: int = 1200, stop_after: int = 3):
    """A run stopped (checkpointed) at its `stop_after`-th episode end, and its spec."""
    overrides = {**SMALL, **({"selection": "random"} if algo == "amtd" else {})}
    spec = build_spec(algo, "InvertedPendulum-v5", 0, "smoke", RunRequest(steps=steps, checkpoint_every_s=1e9,
                      overrides=overrides))
    polls = {"n": 0}

    def stop() -> bool:
        polls["n"] += 1
        return polls["n"] >= stop_after
    assert execute(spec, results, stop_requested=stop) == RunState.STOPPED
    return spec


def tables(run_dir: Path) -> dict[str, pd.DataFrame]:
    return {name: pd.read_csv(run_dir / name) for name in ("eval.csv", "episodes.csv")}


def files_under(path: Path) -> list[Path]:
    return sorted(p for p in path.rglob("*")) if path.exists() else []


@pytest.mark.parametrize("algo", ["td3", "amtd"])
def test_a_run_packed_unpacked_elsewhere_and_resumed_computes_every_number_of_an_uninterrupted_one(algo, tmp_path):
    spec = stopped_run(tmp_path / "here", algo)
    packed = tmp_path / "run.runpack"
    info = carry.pack(spec.key.directory(tmp_path / "here"), packed)
    assert info.env_steps > 0 and packed.stat().st_size < info.bytes_in
    key, target, _ = carry.unpack(packed, tmp_path / "there")
    assert key == spec.key and target == spec.key.directory(tmp_path / "there")
    assert not (target / ".lock").exists() and not (target / "checkpoint" / "state.prev.pt").exists()
    assert execute(spec, tmp_path / "there") == RunState.DONE
    assert execute(spec, tmp_path / "straight") == RunState.DONE
    resumed, straight = tables(target), tables(spec.key.directory(tmp_path / "straight"))
    for name in resumed:
        pd.testing.assert_frame_equal(resumed[name], straight[name], check_exact=True)


def test_the_replay_buffer_travels_byte_for_byte(tmp_path):
    spec = stopped_run(tmp_path / "here")
    source = spec.key.directory(tmp_path / "here")
    carry.pack(source, tmp_path / "run.runpack")
    _, target, _ = carry.unpack(tmp_path / "run.runpack", tmp_path / "there")
    arrays = sorted((source / "checkpoint" / "agent").rglob("*.npy"))
    assert arrays
    for path in arrays:
        assert (target / path.relative_to(source)).read_bytes() == path.read_bytes()


def test_chunked_byte_shuffling_is_lossless_and_a_grown_array_keeps_its_earlier_chunks(monkeypatch):
    """An array split in chunks of rows, each byte-shuffled, joins back to its bytes; once it has more rows
    filled (a replay buffer between two carries), its earlier chunks are byte for byte the same, which is what
    lets git store a replaced carried file as its new chunks."""
    import numpy as np
    monkeypatch.setattr(carry, "CHUNK_ROWS", 4)
    array = np.zeros((10, 3), dtype=np.int64)
    array[:5] = np.arange(15).reshape(5, 3) * 1000 - 7
    saved = lambda a: (np.save(buffer := io.BytesIO(), a), buffer.getvalue())[1]
    header, parts = carry.chunks(saved(array))
    assert len(parts) == 3 and carry.joined(header, parts) == saved(array)
    assert parts[0] != array[:4].tobytes()                      # shuffled, not stored as is
    array[5:8] = 1
    _, grown = carry.chunks(saved(array))
    assert grown[0] == parts[0] and grown[1] != parts[1]


def test_a_running_a_finished_and_a_checkpointless_run_are_not_packed(tmp_path):
    spec = stopped_run(tmp_path)
    run_dir = spec.key.directory(tmp_path)
    lock = RunLock(run_dir)
    assert lock.acquire()
    try:
        with pytest.raises(carry.CarryError, match="being run by another process"):
            carry.pack(run_dir, tmp_path / "p.runpack")
    finally:
        lock.release()
    assert execute(spec, tmp_path) == RunState.DONE
    with pytest.raises(carry.CarryError, match="is done: a finished run needs no carrying"):
        carry.pack(run_dir, tmp_path / "p.runpack")
    assert not (tmp_path / "p.runpack").exists()


@pytest.fixture
def packed(tmp_path) -> Path:
    spec = stopped_run(tmp_path / "here", steps=600, stop_after=2)
    path = tmp_path / "run.runpack"
    carry.pack(spec.key.directory(tmp_path / "here"), path)
    return path


def rewritten(packed: Path, out: Path, change) -> Path:
    """A copy of the packed file with its members passed through `change(name, data) -> {name: data}`; the
    manifest rewritten to match where `change` returns it with the key "manifest.json"."""
    with zipfile.ZipFile(packed) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            for name, data in change(info.filename, source.read(info)).items():
                target.writestr(name, data)
    return out


def assert_refused(path: Path, results: Path, words: str) -> None:
    before = files_under(results)
    outcome = suite_cli("unpack", str(path), "--results", str(results))
    assert outcome.returncode == 2, outcome.stdout + outcome.stderr
    assert "Traceback" not in outcome.stderr and len(outcome.stderr.strip().splitlines()) == 1
    assert words in outcome.stderr
    assert files_under(results) == before


def test_a_damaged_packed_file_is_one_line_and_nothing_is_written(packed, tmp_path):
    data = bytearray(packed.read_bytes())
    data[len(data) // 2] ^= 0xFF
    damaged = tmp_path / "damaged.runpack"
    damaged.write_bytes(bytes(data))
    assert_refused(damaged, tmp_path / "results", "nothing was written")
    cut = tmp_path / "cut.runpack"
    cut.write_bytes(packed.read_bytes()[: packed.stat().st_size // 2])
    assert_refused(cut, tmp_path / "results", "not a zip archive")


def test_a_foreign_file_is_refused(tmp_path):
    text = tmp_path / "notes.runpack"
    text.write_text("hello\n")
    assert_refused(text, tmp_path / "results", "not a zip archive")
    other = tmp_path / "other.zip"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("readme.txt", "a zip of something else")
    assert_refused(other, tmp_path / "results", "no manifest.json")


class RunsCode:
    """Unpickled, it would create the file it names."""

    def __init__(self, path: str):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def manifest_of(packed: Path) -> dict:
    with zipfile.ZipFile(packed) as archive:
        return json.loads(archive.read("manifest.json"))


def with_member(packed: Path, out: Path, path: str, data: bytes, info_attr: int | None = None) -> Path:
    """The packed file with one more member, listed in its manifest with a matching digest (so only the rule
    about what a member may be can refuse it)."""
    manifest = manifest_of(packed)
    manifest["files"].append({"path": path, "size": len(data), "sha256": hashlib.sha256(data).hexdigest(),
                              "encoding": "plain"})
    with zipfile.ZipFile(packed) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            if info.filename != "manifest.json":
                target.writestr(info, source.read(info))
        member = zipfile.ZipInfo("run/" + path)
        if info_attr is not None:
            member.external_attr = info_attr << 16
        target.writestr(member, data)
        target.writestr("manifest.json", json.dumps(manifest))
    return out


@pytest.mark.parametrize("path, attr, words", [
    ("../../outside.txt", None, "must be one path component"),
    ("/etc/evil", None, "must be one path component"),
    ("link", stat.S_IFLNK | 0o777, "is not a plain file"),
    ("a/b/c/d/e.txt", None, "deeper than a run's files"),
    ("checkpoint/state.prev.pt", None, "never carried"),
    (".lock", None, "not starting with"),
])
def test_a_member_outside_the_run_a_link_or_too_deep_is_refused(packed, tmp_path, path, attr, words):
    hostile = with_member(packed, tmp_path / "hostile.runpack", path, b"x", attr)
    assert_refused(hostile, tmp_path / "results", words)
    assert not (tmp_path / "outside.txt").exists()


def test_a_member_the_manifest_does_not_list_is_refused(packed, tmp_path):
    extra = rewritten(packed, tmp_path / "extra.runpack",
                      lambda name, data: {name: data, **({"run/extra.csv": b"a\n1\n"} if name == "manifest.json" else {})})
    assert_refused(extra, tmp_path / "results", "not listed: run/extra.csv")


def test_a_checkpoint_that_is_not_plain_data_is_refused_even_with_matching_digests(packed, tmp_path):
    """A pickle that would run code, its digest put into both manifests: torch's weights_only load refuses it."""
    import torch
    payload = io.BytesIO()
    torch.save({"progress": {"env_steps": 1}, "x": RunsCode(str(tmp_path / "pwned"))}, payload)
    evil = payload.getvalue()
    digest = hashlib.sha256(evil).hexdigest()
    manifest = manifest_of(packed)
    for entry in manifest["files"]:
        if entry["path"] == "checkpoint/state.pt":
            entry.update(size=len(evil), sha256=digest)
    sums = json.dumps({"sha256": [digest]}).encode()
    for entry in manifest["files"]:
        if entry["path"] == "checkpoint/checksums.json":
            entry.update(size=len(sums), sha256=hashlib.sha256(sums).hexdigest())

    def change(name, data):
        return {name: {"run/checkpoint/state.pt": evil, "run/checkpoint/checksums.json": sums,
                       "manifest.json": json.dumps(manifest).encode()}.get(name, data)}
    assert_refused(rewritten(packed, tmp_path / "evil.runpack", change), tmp_path / "results",
                   "does not load with weights_only=True")
    assert not (tmp_path / "pwned").exists()


def test_an_existing_run_is_kept_unless_replaced(packed, tmp_path):
    results = tmp_path / "results"
    carry.unpack(packed, results)
    assert_refused(packed, results, "already holds a run; give --replace")
    outcome = suite_cli("unpack", str(packed), "--results", str(results), "--replace")
    assert outcome.returncode == 0, outcome.stderr
    assert not [p for p in results.iterdir() if p.name.startswith(".")]     # no staging left behind


def test_the_cli_packs_and_says_what_it_holds(tmp_path):
    spec = stopped_run(tmp_path / "here", steps=600, stop_after=2)
    out = tmp_path / "carried" / "run.runpack"
    packed = suite_cli("pack", str(spec.key.directory(tmp_path / "here")), "--out", str(out))
    assert packed.returncode == 0 and "packed InvertedPendulum-v5/td3/seed-0" in packed.stdout
    shown = suite_cli("unpack", str(out), "--results", str(tmp_path / "there"), "--dry-run")
    assert shown.returncode == 0 and "nothing was written" in shown.stdout
    assert not (tmp_path / "there").exists()


def test_a_file_that_claims_to_unpack_to_more_than_any_run_is_refused_before_it_is_inflated(packed, tmp_path, monkeypatch):
    monkeypatch.setattr(carry, "MAX_UNPACKED_BYTES", 1000)
    with pytest.raises(carry.CarryError, match="unpacks to more than 1,000 bytes"):
        carry.unpack(packed, tmp_path / "results")
    assert not (tmp_path / "results").exists()
