"""Ray: a cluster of two nodes on this machine, every address on the loopback, and a worker node killed
mid-matrix. Ray replaces 127.0.0.1 by the machine's interface address wherever it is given; any other
loopback address it keeps, so the nodes are 127.0.0.2 (head) and 127.0.0.3 (worker)."""

import json
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import time

import pandas as pd
import pytest

from conftest import ROOT, suite_cli

ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")
pytestmark = [pytest.mark.slow,
              pytest.mark.xdist_group("ray")]   # `ray stop --force` stops every Ray on the machine: one worker runs them all

HEAD, WORKER = "127.0.0.2", "127.0.0.3"
MATRIX = ["run", "--all", "--profile", "smoke", "--algos", "td3", "--envs", "InvertedPendulum-v5", "--seeds", "0-1",
          "--checkpoint-every", "0", "--set", "actor_hidden=[32,32]", "critic_hidden=[32,32]"]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind((HEAD, 0))
        return probe.getsockname()[1]


def ray_start(env: dict, *args: str) -> str:
    result = subprocess.run(["ray", "start", "--disable-usage-stats", "--num-cpus=1", *args], env=env,
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout + result.stderr


def node_pids(address: str) -> list[int]:
    """The processes of one node: its raylet (--node_ip_address) and helpers (--node-ip-address). The task
    workers rename themselves (ray::run_planned) and die with their raylet."""
    listing = subprocess.run(["ps", "-eww", "-o", "pid,ppid,args"], capture_output=True, text=True).stdout
    rows = [line.split(maxsplit=2) for line in listing.splitlines()[1:]]
    marks = (f"--node-ip-address={address}", f"--node_ip_address={address}")
    pids = {int(pid) for pid, _, args in rows if any(m in args for m in marks)}
    while True:                                     # and every process these started (the task workers)
        children = {int(pid) for pid, ppid, _ in rows if int(ppid) in pids} - pids
        if not children:
            return sorted(pids)
        pids |= children


@pytest.fixture
def cluster(tmp_path):
    token = tmp_path / "auth_token"
    token.write_text(secrets.token_hex(32))
    env = {**os.environ, "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(token)}
    port = free_port()
    printed = ray_start(env, "--head", f"--node-ip-address={HEAD}", f"--port={port}", "--include-dashboard=false")
    try:
        assert re.search(r"Local node IP: (\S+)", re.sub(r"\x1b\[[0-9;]*m", "", printed)).group(1) == HEAD
        ray_start(env, f"--address={HEAD}:{port}", f"--node-ip-address={WORKER}")
        nodes = json.loads(subprocess.run(
            [sys.executable, "-c", "import json, ray; ray.init(address=%r, log_to_driver=False); "
             "print(json.dumps([n['NodeManagerAddress'] for n in ray.nodes() if n['Alive']]))" % f"{HEAD}:{port}"],
            env=env, capture_output=True, text=True, timeout=120).stdout.strip().splitlines()[-1])
        assert sorted(nodes) == [HEAD, WORKER]                   # no node on a non-loopback address
        yield env, f"{HEAD}:{port}"
    finally:
        subprocess.run(["ray", "stop", "--force"], env=env, capture_output=True, timeout=120)


def test_a_matrix_survives_a_worker_node_killed_mid_run(cluster, tmp_path):
    env, address = cluster
    local, remote = tmp_path / "local", tmp_path / "ray"
    suite_cli(*MATRIX, "--workers", "2", "--results", str(local), check=True)
    matrix = subprocess.Popen([sys.executable, "-m", "suite", *MATRIX, "--executor", "ray", "--ray-address", address,
                               "--results", str(remote)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    runs = [remote / "smoke" / "InvertedPendulum-v5" / "td3" / f"seed-{seed}" for seed in range(2)]
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:                # both nodes busy: one run on each, checkpointed
        running = [r for r in runs if (r / "checkpoint" / "state.pt").exists()
                   and json.loads((r / "status.json").read_text()).get("state") == "running"]
        if len(running) >= 2:
            break
        time.sleep(0.1)
    else:
        pytest.fail("the matrix never had two runs at once")
    killed = node_pids(WORKER)
    assert killed, "the worker node's processes were not found"
    for pid in killed:
        os.kill(pid, signal.SIGKILL)
    output, _ = matrix.communicate(timeout=600)
    assert matrix.returncode == 0, output
    for run, straight in zip(runs, [local / "smoke" / "InvertedPendulum-v5" / "td3" / f"seed-{s}" for s in range(2)]):
        status = json.loads((run / "status.json").read_text())
        assert status["state"] == "done"
        pd.testing.assert_frame_equal(pd.read_csv(run / "eval.csv"), pd.read_csv(straight / "eval.csv"))
    starts = [json.loads((r / "status.json").read_text())["starts"] for r in runs]
    assert max(starts) == 2, (starts, output[-2000:])        # the run on the killed node resumed elsewhere
