"""A results directory cannot make the suite write outside it through a link, nor exhaust or hang a reader
with a special file: links and special files where a run's file or folder belongs are refused, by name."""

import json
import os
from pathlib import Path

import pytest

from conftest import suite_cli
from test_untrusted_results import ARGS, ENV, stopped_run


def done_run(results: Path) -> Path:
    assert suite_cli("run", *ARGS, "--results", str(results)).returncode == 0
    return results / "smoke" / ENV / "td3" / "seed-0"


def test_a_lock_linked_to_a_file_outside_is_never_written_even_for_a_done_run(tmp_path):
    run_dir = done_run(tmp_path / "results")
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me\n")
    (run_dir / ".lock").unlink(missing_ok=True)
    (run_dir / ".lock").symlink_to(outside)
    result = suite_cli("run", *ARGS, "--results", str(tmp_path / "results"))
    assert outside.read_text() == "keep me\n"
    assert result.returncode == 1 and ".lock is a symbolic link" in result.stderr


@pytest.mark.parametrize("linked", ["checkpoint", "checkpoint/agent/replay", "run directory", "replay file"])
def test_a_resumed_run_never_writes_through_a_linked_folder_or_file(tmp_path, linked):
    results = tmp_path / "results"
    run_dir = stopped_run(results)
    outside = tmp_path / "outside"
    if linked == "run directory":
        run_dir.rename(outside)
        run_dir.symlink_to(outside, target_is_directory=True)
    elif linked == "replay file":
        replay = next((run_dir / "checkpoint" / "agent" / "replay").glob("*.npy"))
        outside.mkdir()
        os.replace(replay, outside / replay.name)
        replay.symlink_to(outside / replay.name)
    else:
        (run_dir / linked).rename(outside)
        (run_dir / linked).symlink_to(outside, target_is_directory=True)
    before = {p: p.stat().st_mtime_ns for p in outside.rglob("*")}
    result = suite_cli("run", *ARGS, "--results", str(results))
    assert result.returncode == 1 and "is a symbolic link" in result.stderr, result.stderr
    assert {p: p.stat().st_mtime_ns for p in outside.rglob("*")} == before


def test_a_status_linked_to_dev_zero_or_a_fifo_is_corrupt_not_read(tmp_path):
    results = tmp_path / "results"
    run_dir = done_run(results)
    (run_dir / "status.json").unlink()
    (run_dir / "status.json").symlink_to("/dev/zero")
    status = suite_cli("status", "--results", str(results))
    assert "symbolic link" in status.stderr
    (run_dir / "status.json").unlink()
    os.mkfifo(run_dir / "status.json")
    status = suite_cli("status", "--results", str(results))
    assert "is a FIFO" in status.stderr
    rerun = suite_cli("run", *ARGS, "--results", str(results))
    assert rerun.returncode == 1 and "is a FIFO" in rerun.stderr


def test_a_stored_file_over_its_size_cap_is_not_read(tmp_path):
    from suite.run import store
    big = tmp_path / "status.json"
    big.write_bytes(b" " * (store.MAX_BYTES[".json"] + 1))
    with pytest.raises(store.UnreadableFile, match="larger than"):
        store.read_json(big)
    big.write_text(json.dumps({"state": "done"}))
    assert store.read_json(big) == {"state": "done"}
