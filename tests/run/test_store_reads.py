"""Reading a store costs what its files hold, and a status it cannot understand is named and counted."""

import json
import resource
import subprocess
import sys

from conftest import ROOT, write_finished_run
from suite.run import store


def status_of(results, *args: str, limit_bytes: int | None = None) -> subprocess.CompletedProcess:
    def limited():
        if limit_bytes is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
    return subprocess.run([sys.executable, "-m", "suite", "status", "--results", str(results), *args], cwd=ROOT,
                          capture_output=True, text=True, preexec_fn=limited, timeout=300)


def test_status_of_three_runs_works_under_a_two_gigabyte_address_space(tmp_path):
    """A batch cluster's `ulimit -v 2000000`: every eval.csv read reserved a buffer of the 1 GiB table limit."""
    for seed in range(3):
        write_finished_run(tmp_path, "Hopper-v5", "td3", seed, [0, 1, 2, 3])
    result = status_of(tmp_path, limit_bytes=2_000_000 * 1024)
    assert result.returncode == 0 and "MemoryError" not in result.stderr, result.stderr


def test_a_file_over_its_limit_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "big.json"
    path.write_bytes(b" " * 2048)
    try:
        store.read_bytes(path, limit=1024)
    except store.UnreadableFile as error:
        assert "larger than 1,024 bytes" in str(error)
    else:
        raise AssertionError("a file over its limit was read")
    assert store.read_bytes(path, limit=4096) == b" " * 2048


def test_an_unknown_state_or_a_progress_that_is_no_number_makes_the_run_corrupt_and_counted(tmp_path):
    runs = [write_finished_run(tmp_path, "Hopper-v5", "td3", seed, [0, 1, 2, 3]) for seed in range(3)]
    for run_dir, change in ((runs[0], {"state": "exploded"}), (runs[1], {"env_steps": "many"})):
        status = json.loads((run_dir / "status.json").read_text())
        (run_dir / "status.json").write_text(json.dumps({**status, **change}))
    frame = store.load_runs(tmp_path)
    assert sorted(frame.state) == ["corrupt", "corrupt", "done"]
    reasons = " ".join(frame.reason.dropna())
    assert "unknown state 'exploded'" in reasons and "env_steps is" in reasons
    shown = status_of(tmp_path, "--format", "json")
    assert shown.returncode == 0
    assert all(row.get("env_steps") != "many" for row in json.loads(shown.stdout))
