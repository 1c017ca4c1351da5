"""`suite run --all`: the plan, idempotence, a kill of the whole matrix, two matrices at once, failures, Ray."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import ROOT, smoke_pairings, suite_cli

SMALL = ["--set", "actor_hidden=[32,32]", "critic_hidden=[32,32]", "hidden=[16]"]  # keys apply where they exist
MATRIX = ["run", "--all", "--profile", "smoke", "--algos", "td3,ac", "--envs", "InvertedPendulum-v5,CartPole-v1",
          "--seeds", "0-1", "--workers", "2", "--checkpoint-every", "0", *SMALL]
KEYS = [("InvertedPendulum-v5", "td3", 0), ("InvertedPendulum-v5", "td3", 1), ("CartPole-v1", "ac", 0),
        ("CartPole-v1", "ac", 1)]


def run_dir(results: Path, env: str, algo: str, seed: int) -> Path:
    return results / "smoke" / env / algo / f"seed-{seed}"


def status(results: Path, key) -> dict:
    path = run_dir(results, *key) / "status.json"
    return json.loads(path.read_text()) if path.exists() else {}


def test_dry_run_lists_every_pairing_and_writes_nothing(results):
    result = suite_cli("run", "--all", "--profile", "smoke", "--dry-run", "--results", str(results), check=True)
    runs = smoke_pairings()
    assert f"{runs} runs" in result.stdout and "core-hours" in result.stdout
    assert result.stdout.count(" new ") == runs
    assert not results.exists()


def test_bad_matrix_filters_exit_2(results):
    for args, message in [(["--algos", "no-such-algorithm"], "unknown method"), (["--envs", "Pong-v5"], "unknown environment"),
                          (["--algos", "td3", "--envs", "CartPole-v1"], "leave no run"),
                          (["--set", "nonsense=1"], "unknown config key"),
                          (["--threads", "0"], "threads must be >= 1")]:
        result = suite_cli("run", "--all", "--profile", "smoke", "--dry-run", "--results", str(results), *args)
        assert result.returncode == 2 and message in result.stderr, args


def test_the_matrix_runs_with_the_threads_it_is_given_and_counts_the_finished_run_done_with_any(results):
    cell = ["run", "--all", "--profile", "smoke", "--algos", "ac", "--envs", "CartPole-v1", "--seeds", "0",
            "--results", str(results)]                   # the defaults: `suite status` takes no --set
    suite_cli(*cell, "--threads", "2", check=True)
    assert json.loads((run_dir(results, "CartPole-v1", "ac", 0) / "config.json").read_text())["run"]["threads"] == 2
    again = suite_cli(*cell, "--dry-run", check=True)
    assert " done " in again.stdout and "conflict" not in again.stdout + again.stderr
    assert "profile smoke: 1 run; estimated" in again.stdout      # one run, not '1 runs'
    shown = suite_cli("status", "--experiment", "paper", "--profile", "smoke", "--results", str(results),
                      "--format", "json")
    (row,) = [r for r in json.loads(shown.stdout) if r["run"] == "smoke/CartPole-v1/ac/seed-0"]
    assert row["state"] == "done"


def test_killed_matrix_resumes_without_redoing_finished_runs_and_matches_an_uninterrupted_one(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    suite_cli(*MATRIX, "--results", str(straight), check=True)
    process = subprocess.Popen([sys.executable, "-m", "suite", *MATRIX, "--results", str(killed)], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        states = [status(killed, key).get("state") for key in KEYS]
        if "done" in states and "running" in states:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"the matrix never had one run done and another running: {states}")
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = {key: status(killed, key)["updated"] for key in KEYS if status(killed, key).get("state") == "done"}
    suite_cli(*MATRIX, "--results", str(killed), check=True)
    for key in KEYS:
        assert status(killed, key)["state"] == "done"
        pd.testing.assert_frame_equal(pd.read_csv(run_dir(killed, *key) / "eval.csv"),
                                      pd.read_csv(run_dir(straight, *key) / "eval.csv"))
    for key, updated in finished.items():
        assert status(killed, key)["updated"] == updated, f"{key} was done before the kill and was redone"


def test_two_matrices_at_once_run_every_run_exactly_once(results):
    args = [sys.executable, "-m", "suite", *MATRIX, "--results", str(results), "--workers", "1"]
    first = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    second = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert first.wait(timeout=900) == 0 and second.wait(timeout=900) == 0
    suite_cli(*MATRIX, "--results", str(results), check=True)   # picks up anything the two left
    for key in KEYS:
        assert status(results, key)["state"] == "done"
        assert status(results, key)["starts"] == 1, f"{key} was started more than once"


def test_a_failing_run_is_marked_failed_and_the_others_complete(results):
    # critic_lr is a field of td3 only (dqn's is `lr`): td3 diverges to NaN, dqn is untouched
    failing = ["run", "--all", "--profile", "smoke", "--algos", "td3,dqn", "--envs", "InvertedPendulum-v5,CartPole-v1",
               "--seeds", "0", "--results", str(results), *SMALL, "critic_lr=1e30"]
    result = suite_cli(*failing)
    assert result.returncode == 1
    failed = status(results, ("InvertedPendulum-v5", "td3", 0))
    assert failed["state"] == "failed" and "NonFiniteLoss" in failed["reason"] and failed["traceback"]
    assert status(results, ("CartPole-v1", "dqn", 0))["state"] == "done"
    listing = suite_cli("status", "--results", str(results))
    assert "failed" in listing.stdout and listing.returncode == 1
    assert "failed" in suite_cli(*failing, "--dry-run").stdout
    rerun = suite_cli(*failing)                                   # failed runs are not retried by default
    assert rerun.returncode == 1 and status(results, ("InvertedPendulum-v5", "td3", 0))["starts"] == 1


@pytest.mark.xdist_group("ray")      # a local Ray joins a cluster started on this machine: never beside test_ray
def test_the_ray_executor_runs_a_small_matrix(results):
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")
    suite_cli("run", "--all", "--profile", "smoke", "--algos", "ac", "--envs", "CartPole-v1,CliffWalking-v1",
              "--seeds", "0", "--executor", "ray", "--results", str(results), "--set", "hidden=[16]", check=True)
    for env in ("CartPole-v1", "CliffWalking-v1"):
        assert status(results, (env, "ac", 0))["state"] == "done"


def test_the_estimate_takes_rates_from_the_same_profile_then_a_stand_in_never_from_smoke(tmp_path):
    from suite.matrix import experiment
    from suite.run import store
    from suite.matrix.plan import DEFAULT_RATES, estimate, plan

    def finished(profile: str, steps: int, seconds: float, method: str = "td3", algo: str = "td3",
                 env: str = "Hopper-v5") -> None:
        directory = tmp_path / profile / env / method / "seed-0"
        directory.mkdir(parents=True, exist_ok=True)
        store.write_json(directory / "config.json", {"run": {"budget": steps, "unit": "steps", "algo": algo},
                                                     "provenance": {"commit": "abc"}})
        store.write_json(directory / "status.json", {"state": "done", "env_steps": steps, "episodes": 1,
                                                     "wall_time_s": seconds})

    def rate(profile: str, chosen=None, method: str = "td3", env: str = "Hopper-v5") -> tuple[float, str]:
        chosen = chosen or experiment.load("paper").with_profile(profile)
        row = estimate(plan(chosen, tmp_path, [method], [env], [0]), tmp_path).iloc[0]
        return row.rate, row.rate_source

    finished("smoke", 1000, 1.0)                        # 1000 steps/s: mostly random steps
    assert rate("quick") == (DEFAULT_RATES["continuous"], "default")
    finished("quick", 20000, 400.0)                     # 50 steps/s
    assert rate("quick") == (50.0, "measured") and rate("paper") == (50.0, "measured on quick")
    assert rate("smoke") == (1000.0, "measured")
    finished("claims", 30000, 300.0)                    # an experiment's own profile stands in: 100 steps/s
    assert rate("paper") == (75.0, "measured on claims, quick")            # the median of the two

    # A named variant without runs of its own takes its algorithm's rate (amtd-random is amtd): the median
    # over the runs of every method of it, on its profile and on those that stand in.
    def variant() -> tuple[float, str]:
        return rate("claims", experiment.load("why-halfcheetah"), "amtd-random", "HalfCheetah-v5")

    def amtd_run(profile: str, seconds: float, method: str = "amtd") -> None:
        finished(profile, 10000, seconds, method, "amtd", "HalfCheetah-v5")

    assert variant() == (DEFAULT_RATES["continuous"], "default")
    amtd_run("quick", 500.0)                                                # 20 steps/s
    assert variant() == (20.0, "measured on quick (amtd)")
    amtd_run("claims", 250.0, "amtd-every-step")                            # 40 steps/s
    assert variant() == (30.0, "measured on claims, quick (amtd, amtd-every-step)")
    amtd_run("claims", 1000.0, "amtd-random")                               # its own: 10 steps/s
    assert variant() == (10.0, "measured")


def test_every_method_takes_gradient_updates_within_the_smoke_budget(tmp_path):
    """Ant's episodes outlast the smoke budget uncapped (the per-episode schedule would never update) and
    MountainCar's 5 episodes are 1,000 steps, DQN's default learning start: under the smoke profile every
    method's runs count updates > 0 (the report names any run that took none)."""
    from suite.matrix import experiment
    results = tmp_path / "results"
    suite_cli("run", "--all", "--profile", "smoke", "--envs", "Ant-v5,MountainCar-v0", "--results", str(results),
              "--workers", "2", check=True)
    counted = {}
    for episodes in results.glob("smoke/*/*/seed-0/episodes.csv"):
        counted[episodes.parent.parent.name] = pd.read_csv(episodes)["updates"].max()
    paper = set(experiment.load("paper").method_names())
    assert set(counted) == paper and all(count > 0 for count in counted.values()), counted


def test_the_estimate_counts_only_what_a_partial_run_has_left(tmp_path):
    from suite.matrix.plan import DEFAULT_RATES, PlannedRun, estimate
    from suite.run import store
    from suite.run.runner import build_spec
    from suite.run.spec import RunRequest
    from suite.run.state import RunState
    spec = build_spec("td3", "Hopper-v5", 0, "smoke", RunRequest(steps=10_000))
    directory = spec.key.directory(tmp_path)
    directory.mkdir(parents=True)
    store.write_json(directory / "status.json", {"state": "running", "env_steps": 4_000, "episodes": 30})
    rows = estimate([PlannedRun(spec, RunState.PARTIAL), PlannedRun(spec, RunState.NEW)], tmp_path)
    rate = DEFAULT_RATES["continuous"]
    assert rows.core_seconds.tolist() == [pytest.approx(6_000 / rate), pytest.approx(10_000 / rate)]
    store.write_json(directory / "status.json", {"state": "running", "env_steps": "garbage"})
    assert estimate([PlannedRun(spec, RunState.PARTIAL)], tmp_path).core_seconds.item() == pytest.approx(10_000 / rate)
