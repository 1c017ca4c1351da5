"""Faults injected and bad input, as a demanding user meets them: nothing corrupt is ever trusted, every
stop is clean, every failure says what and where."""

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import ROOT, SMALL_NETS, read_curve, suite_cli
from conftest import assert_kill_and_resume_is_exact, kill_midway, run_args, run_dir

WRAPPING = {"td3": "buffer_size=400", "amtd": "buffer_size=300", "dqn": "buffer_size=500"}
"""Buffers that fill and wrap several times inside the resume tests' budgets."""


def state(directory: Path) -> dict:
    return json.loads((directory / "status.json").read_text())


@pytest.mark.parametrize("algo", sorted(WRAPPING))
def test_exact_resume_after_the_replay_buffer_has_wrapped(algo, tmp_path):
    assert_kill_and_resume_is_exact(algo, tmp_path, extra=(WRAPPING[algo],), min_episodes=40)


def test_a_checkpoint_changed_on_disk_is_never_used_and_retry_resumes_from_the_last_good_one(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    suite_cli(*run_args("td3", straight), check=True)
    directory = run_dir(killed, "td3")
    for _ in range(3):          # a kill between a save's two renames leaves only state.prev.pt: run it again
        kill_midway(run_args("td3", killed), directory, min_episodes=30)
        if all((directory / "checkpoint" / name).exists() for name in ("state.pt", "state.prev.pt")):
            break
        shutil.rmtree(killed)
    else:
        pytest.fail("three kills in a row fell between a save's renames")
    checkpoint = directory / "checkpoint" / "state.pt"
    data = bytearray(checkpoint.read_bytes())
    data[len(data) // 2: len(data) // 2 + 64] = bytes(64)          # bytes overwritten in the middle
    checkpoint.write_bytes(bytes(data))
    progress = state(directory)["env_steps"]
    curve = (directory / "eval.csv").read_bytes()
    result = suite_cli(*run_args("td3", killed))
    assert result.returncode == 1 and "corrupt" in result.stderr and "state.pt" in result.stderr
    assert "--retry-failed" in result.stderr and "Traceback" not in result.stderr
    assert state(directory)["state"] == "corrupt" and state(directory)["env_steps"] == progress
    assert (directory / "eval.csv").read_bytes() == curve                    # nothing else overwritten
    status = suite_cli("status", "--results", str(killed))
    assert "corrupt" in status.stdout
    retried = suite_cli(*run_args("td3", killed), "--retry-failed", check=True)
    assert "last good checkpoint" in retried.stdout
    pd.testing.assert_frame_equal(read_curve(directory), read_curve(run_dir(straight, "td3")))


def test_a_truncated_checkpoint_is_corrupt_and_the_recorded_progress_stays(tmp_path):
    directory = run_dir(tmp_path, "td3")
    kill_midway(run_args("td3", tmp_path), directory, min_episodes=20)
    for name in ("state.pt", "state.prev.pt"):
        path = directory / "checkpoint" / name
        if path.exists():
            path.write_bytes(path.read_bytes()[:100])
    progress = state(directory)["env_steps"]
    result = suite_cli(*run_args("td3", tmp_path))
    assert result.returncode == 1 and "corrupt" in result.stderr
    assert state(directory)["env_steps"] == progress > 0
    retried = suite_cli(*run_args("td3", tmp_path), "--retry-failed", check=True)
    assert "from zero" in retried.stdout and state(directory)["state"] == "done"


def smoke_run(results: Path, seed: int = 0) -> list[str]:
    """td3 at the smoke profile's own budget, so that the report counts it."""
    return ["run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--seed", str(seed),
            "--results", str(results), "--set", *SMALL_NETS]


def test_a_finished_table_cut_in_half_is_skipped_by_every_reader_with_its_name(tmp_path):
    for seed in (0, 1):
        suite_cli(*smoke_run(tmp_path, seed), check=True)
    cut = run_dir(tmp_path, "td3", seed=1) / "eval.csv"
    lines = cut.read_text().splitlines()
    cut.write_text("\n".join(lines[: len(lines) // 2]) + "\n")
    (run_dir(tmp_path, "td3", seed=0).parent / "seed-7").mkdir()
    (run_dir(tmp_path, "td3", seed=0).parent / "seed-7" / "config.json").write_text("{ not json")
    report = suite_cli("report", "--results", str(tmp_path), "--profile", "smoke", "--out", str(tmp_path / "r"))
    assert report.returncode == 0, report.stderr
    assert f"{cut.parent} is corrupt: {cut} has" in report.stderr and "rows" in report.stderr    # named once
    assert sum(str(cut.parent) in line for line in report.stderr.splitlines()) == 1
    assert "seed-7" in report.stderr and "not readable JSON" in report.stderr
    table = pd.read_csv(tmp_path / "r" / "table1.csv")
    assert table.loc[table.env == "InvertedPendulum-v5"].query("algo == 'td3'")["seeds"].item() == 1
    status = suite_cli("status", "--results", str(tmp_path), "--full")
    assert status.returncode == 0 and "seed-7" in status.stderr and "seed-0" in status.stdout
    (run_dir(tmp_path, "td3", seed=0) / "status.json").write_text("")
    refused = suite_cli(*smoke_run(tmp_path, 0))
    assert refused.returncode == 2 and "status.json" in refused.stderr and "Traceback" not in refused.stderr


def test_a_run_with_no_finished_episode_is_reported_without_a_crash(tmp_path):
    suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", "10",
              "--results", str(tmp_path), "--set", *SMALL_NETS, "batch_size=5", check=True)  # a batch the budget holds
    report = suite_cli("report", "--results", str(tmp_path), "--profile", "smoke", "--out", str(tmp_path / "r"))
    assert report.returncode == 0, report.stderr


def test_a_second_start_of_the_same_run_is_refused_with_the_holder_named(tmp_path):
    directory = run_dir(tmp_path, "td3")
    first = subprocess.Popen([sys.executable, "-m", "suite", *run_args("td3", tmp_path)], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (directory / "status.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        second = suite_cli(*run_args("td3", tmp_path))
        assert second.returncode == 2 and f"pid {first.pid}" in second.stderr
    finally:
        first.kill()
        first.wait()


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_single_run_stops_cleanly_on_a_signal_and_resumes_exactly(sig, code, tmp_path):
    straight, stopped = tmp_path / "straight", tmp_path / "stopped"
    suite_cli(*run_args("td3", straight), check=True)
    directory = run_dir(stopped, "td3")
    process = subprocess.Popen([sys.executable, "-m", "suite", *run_args("td3", stopped)], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (directory / "status.json").exists() and state(directory).get("episodes", 0) >= 10:
            break
        time.sleep(0.05)
    process.send_signal(sig)
    out, err = process.communicate(timeout=120)
    assert process.returncode == code and "Traceback" not in err and "stopped" in out
    assert state(directory)["state"] == "stopped"
    resumed = suite_cli(*run_args("td3", stopped), check=True)
    assert "resuming" in resumed.stdout
    pd.testing.assert_frame_equal(read_curve(directory), read_curve(run_dir(straight, "td3")))


def test_status_tells_a_dead_run_from_a_running_one(tmp_path):
    directory = run_dir(tmp_path, "td3")
    kill_midway(run_args("td3", tmp_path), directory, min_episodes=10)
    assert state(directory)["state"] == "running"
    status = suite_cli("status", "--results", str(tmp_path))
    assert "stale" in status.stdout


def test_a_full_disk_fails_the_run_with_a_message_and_the_matrix_goes_on(tmp_path):
    """The file-size limit stands in for a full disk: allocating the replay buffer fails with EFBIG."""
    def small_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        # Hopper's obs.npy for the smoke budget's 1,000 rows is 44 kB; ac's checkpoint with 16 units, 22 kB
        resource.setrlimit(resource.RLIMIT_FSIZE, (32_000, 32_000))
    result = subprocess.run([sys.executable, "-m", "suite", "run", "--all", "--profile", "smoke", "--algos", "td3,ac",
                             "--envs", "Hopper-v5,CartPole-v1", "--seeds", "0", "--workers", "1",
                             "--results", str(tmp_path), "--set", *SMALL_NETS, "hidden=[16]"],
                            cwd=ROOT, capture_output=True, text=True, preexec_fn=small_files, timeout=600)
    assert result.returncode == 1
    td3 = state(tmp_path / "smoke" / "Hopper-v5" / "td3" / "seed-0")
    assert td3["state"] == "failed" and "cannot allocate the replay buffer" in td3["reason"]
    assert state(tmp_path / "smoke" / "CartPole-v1" / "ac" / "seed-0")["state"] == "done"


@pytest.mark.parametrize("args, words", [
    (["--set", "intervals=[]"], "must not be empty"), (["--set", "actor_hidden=[]"], "must not be empty"),
    (["--set", "actor_lr=inf"], "finite"), (["--set", "beta=nan"], "finite"),
    (["--checkpoint-every", "-1"], "--checkpoint-every"), (["--checkpoint-every", "nan"], "--checkpoint-every")])
def test_values_that_cannot_work_are_refused_up_front(args, words, tmp_path):
    result = suite_cli("run", "--algo", "amtd", "--env", "Hopper-v5", "--results", str(tmp_path / "r"), *args)
    assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "r").exists()


def test_bad_paths_are_refused_with_a_line_not_a_traceback(tmp_path):
    plain_file = tmp_path / "file"
    plain_file.write_text("x")
    for command in (["run", "--algo", "td3", "--env", "Hopper-v5"], ["report"], ["status"]):
        result = suite_cli(*command, "--results", str(plain_file))
        assert result.returncode == 2 and "is a file" in result.stderr and "Traceback" not in result.stderr
    for storage in ("foo://bar", f"sqlite:///{plain_file}/sub/optuna.db"):
        result = suite_cli("tune", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke",
                           "--params", "", "--space", "tau=uniform(0.001,0.01)", "--storage", storage,
                           "--results", str(tmp_path / "r"))
        assert result.returncode == 2 and "--storage" in result.stderr and "Traceback" not in result.stderr


def test_a_study_whose_every_trial_fails_stops_with_a_message(tmp_path):
    result = suite_cli("tune", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--trials", "8",
                       "--params", "", "--space", "critic_lr=loguniform(1e25,1e30)", "--max-failures", "2",
                       "--set", *SMALL_NETS, "--results", str(tmp_path), "--out", str(tmp_path / "out"))
    assert result.returncode == 1 and "2 trials in a row failed" in result.stdout
    assert len(list((tmp_path / "tune").glob("*/trial-*"))) <= 2


def test_run_files_have_the_usual_permissions(tmp_path):
    suite_cli(*smoke_run(tmp_path), check=True)
    umask = os.umask(0)
    os.umask(umask)
    directory = tmp_path / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0"
    for name in ("config.json", "status.json", "eval.csv", "episodes.csv", "policy.pt"):
        assert (directory / name).stat().st_mode & 0o777 == 0o666 & ~umask, name


def test_a_run_whose_results_directory_is_deleted_under_it_fails_and_recreates_nothing(tmp_path):
    from suite.core import config as cfg
    from suite.run.runner import build_spec, execute
    from suite.run.spec import RunRequest
    from conftest import ENV, STEPS
    results = tmp_path / "results"
    spec = build_spec("td3", ENV, 0, "smoke", RunRequest(steps=STEPS, overrides=cfg.parse_assignments(SMALL_NETS),
                      checkpoint_every_s=0.0))
    deleted = []

    def delete_after_some_episodes(done, total):
        if done >= 500 and not deleted:
            shutil.rmtree(results)
            deleted.append(done)
    assert execute(spec, results, on_progress=delete_after_some_episodes) == "failed"
    assert deleted and not results.exists()


def test_a_status_without_its_config_is_a_corrupt_run_never_done_and_restarts_from_zero(tmp_path):
    from conftest import ARGS
    results = tmp_path / "results"
    suite_cli("run", *ARGS, "--results", str(results), check=True)
    run_dir = next(results.glob("smoke/*/td3/seed-0"))
    (run_dir / "config.json").unlink()
    status = suite_cli("status", "--results", str(results), "--format", "json")
    rows = json.loads(status.stdout)
    assert [row["state"] for row in rows] == ["corrupt"] and "no config.json" in rows[0]["reason"]
    again = suite_cli("run", *ARGS, "--results", str(results))
    assert again.returncode == 1 and "corrupt" in again.stderr
    retried = suite_cli("run", *ARGS, "--results", str(results), "--retry-failed")
    assert retried.returncode == 0 and "restarting from zero" in retried.stdout
    assert state(run_dir)["state"] == "done" and (run_dir / "config.json").exists()


def test_the_matrix_says_which_runs_disappeared_under_it_and_exits_nonzero(tmp_path, capsys):
    """What the matrix concludes after its runs' directories were removed while it ran: each named, exit 1."""
    import argparse
    from rich.console import Console
    from suite.cli.matrix import _summary
    from suite.matrix import experiment
    from suite.matrix.plan import plan
    chosen = experiment.load("paper").with_profile("smoke")
    runs = plan(chosen, tmp_path, ["dqn"], ["CartPole-v1"], [0, 1])
    (tmp_path / "smoke" / "CartPole-v1" / "dqn" / "seed-1").mkdir(parents=True)
    (tmp_path / "smoke" / "CartPole-v1" / "dqn" / "seed-1" / "status.json").write_text('{"state": "done"}')
    console = Console(file=__import__("io").StringIO(), width=300)
    code = _summary(runs, chosen, argparse.Namespace(results=tmp_path), console, console, completed=True)
    text = console.file.getvalue()
    assert code == 1 and "2 gone" in text and "done" not in text.split("states:")[1].split("\n")[0]
    assert "CartPole-v1/dqn/seed-0 (smoke): its run directory" in text and "disappeared" in text
