"""scripts/run_study.py --time-limit carries the run in flight as one committed file, and the same command in a
fresh clone (nothing but git's files) unpacks it, resumes it to exactly the numbers of an uninterrupted run,
and removes the carried file in the commit that adds the finished run."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import IN_PROCESS_ONLY, suite_cli

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "run_study.py"
EXPERIMENT = """
profile = { name = "long", extends = "smoke", budgets = { "InvertedPendulum-v5" = 30000 } }
seeds = [0]

[methods.td3-small]
algo = "td3"
set = { actor_hidden = [16], critic_hidden = [16] }

[[matrix]]
envs = ["InvertedPendulum-v5"]
methods = ["td3-small"]
"""
RUN = Path("results/long/InvertedPendulum-v5/td3-small/seed-0")
CARRIED = Path("carried/long/InvertedPendulum-v5/td3-small/seed-0.runpack")


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, check=True).stdout


def study(repo: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "study.toml", *args], cwd=repo, capture_output=True,
                          text=True, timeout=600, env={**os.environ, "COLUMNS": "200"})


@pytest.mark.slow
@pytest.mark.skipif(IN_PROCESS_ONLY, reason="runs the study script in subprocesses")
def test_a_study_stopped_by_its_time_limit_is_carried_and_a_fresh_clone_finishes_it_exactly(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    git(repo, "init", "-q")
    git(repo, "config", "user.email", "test@example.com")
    git(repo, "config", "user.name", "test")
    (repo / ".gitignore").write_text("results/**/checkpoint/\nresults/**/.lock\n")
    (repo / "study.toml").write_text(EXPERIMENT)
    git(repo, "add", ".")
    git(repo, "commit", "-q", "-m", "the study")

    stopped = study(repo, "--time-limit", "24s", "--pack-reserve", "6")
    assert stopped.returncode == 75, stopped.stdout + stopped.stderr
    assert (repo / CARRIED).is_file()
    assert git(repo, "ls-files", "carried") == f"{CARRIED}\n"
    assert "carried at" in git(repo, "log", "-1", "--format=%s") and "MiB" in git(repo, "log", "-1", "--format=%s")
    assert not git(repo, "ls-files", "results")                     # an unfinished run is carried, not committed

    shutil.rmtree(repo / "results")                                 # a fresh clone: the machine is gone
    finished = study(repo)
    assert finished.returncode == 0, finished.stdout + finished.stderr
    assert git(repo, "ls-files", "carried") == "" and not (repo / CARRIED).exists()
    assert f"{RUN}/eval.csv" in git(repo, "ls-files", "results").splitlines()
    assert "its carried file" in git(repo, "log", "-1", "--format=%s")

    straight = tmp_path / "straight"
    suite_cli("run", "--all", "--experiment", str(repo / "study.toml"), "--results", str(straight), check=True)
    for table in ("eval.csv", "episodes.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(repo / RUN / table),
                                      pd.read_csv(straight / RUN.relative_to("results") / table), check_exact=True)
