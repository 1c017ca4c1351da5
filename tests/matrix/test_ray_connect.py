"""A matrix under Ray starts its own Ray where no --ray-address is given, never the cluster a stale
ray_current_cluster file names (a matrix killed with SIGKILL leaves one behind), and an address nobody answers
at is one line with what to do, within a time limit."""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from conftest import ROOT, SMALL_NETS, suite_cli

pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray")]   # beside test_ray's `ray stop --force`, never at once

MATRIX = ["run", "--all", "--profile", "smoke", "--algos", "td3", "--envs", "InvertedPendulum-v5", "--seeds", "0",
          "--executor", "ray", "--set", *SMALL_NETS]


@pytest.fixture
def ray_tmp():
    """A Ray temp folder of the test's own (short: Ray's socket paths must fit in 107 bytes)."""
    folder = Path(tempfile.mkdtemp(prefix="r", dir="/tmp"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def test_a_matrix_killed_with_sigkill_leaves_no_trap_for_the_next_one(tmp_path, ray_tmp):
    env = {**os.environ, "RAY_TMPDIR": str(ray_tmp), "COLUMNS": "200"}
    first = subprocess.Popen([sys.executable, "-m", "suite", *MATRIX, "--results", str(tmp_path / "a")], cwd=ROOT,
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (ray_tmp / "ray" / "ray_current_cluster").exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(first.pid, signal.SIGKILL)                    # the driver and every Ray process it started
    first.wait()
    (ray_tmp / "ray").mkdir(exist_ok=True)
    (ray_tmp / "ray" / "ray_current_cluster").write_text("127.0.0.2:9")   # stale: nobody listens there
    second = subprocess.run([sys.executable, "-m", "suite", *MATRIX, "--results", str(tmp_path / "b")], cwd=ROOT,
                            env=env, capture_output=True, text=True, timeout=240)
    assert second.returncode == 0, second.stdout + second.stderr
    status = json.loads((tmp_path / "b" / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "status.json").read_text())
    assert status["state"] == "done"


def test_an_address_where_no_ray_answers_is_one_line_within_the_time_limit(tmp_path):
    started = time.monotonic()
    result = suite_cli(*MATRIX, "--ray-address", "127.0.0.2:9", "--results", str(tmp_path))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "no Ray head answers there" in result.stderr and "ray start --head" in result.stderr
    assert time.monotonic() - started < 60
