"""`--time-limit`: a run stops, checkpointed, before the limit, the command exits 75, and the same command
resumes it to exactly the numbers of an uninterrupted run."""

import json
from pathlib import Path

import pandas as pd
import pytest

from conftest import suite_cli
from suite.run import deadline as deadline_module
from suite.run.deadline import EXIT_TIME_LIMIT, Deadline, parse_duration

SMALL = ["actor_hidden=[16]", "critic_hidden=[16]"]


@pytest.mark.parametrize("text, seconds", [("2h30m", 9000), ("90m", 5400), ("45s", 45), ("1d", 86400),
                                           ("1h30m15s", 5415), ("5400", 5400), ("0.5h", 1800), (" 2H ", 7200)])
def test_a_duration_reads_as_its_seconds(text, seconds):
    assert parse_duration(text) == seconds


@pytest.mark.parametrize("text", ["", "2x", "h", "0", "0s", "30m2h", "1h1h", "-5m", "2h 30m"])
def test_a_bad_duration_is_refused(text):
    with pytest.raises(ValueError, match="duration"):
        parse_duration(text)


def test_the_deadline_stops_at_the_last_episode_end_from_which_another_episode_and_a_save_would_not_fit(monkeypatch):
    """Episodes of 10 s against a 100 s limit: the reserve is a tenth of the limit (10 s) and 1.5 episodes,
    so the poll at 70 s goes on (70 + 15 + 10 = 95) and the one at 80 s stops (105 > 100)."""
    clock = {"now": 1000.0}
    monkeypatch.setattr(deadline_module.time, "time", lambda: clock["now"])
    limit = Deadline.after(100)
    answers = {}
    for t in range(10, 100, 10):
        clock["now"] = 1000.0 + t
        answers[t] = limit.stop_requested()
    assert [t for t, stop in answers.items() if stop] == [80, 90]
    assert limit.leaves_time_to_start() is False             # 10 s left, a tenth of the limit


def test_a_long_limit_keeps_two_minutes_to_start_a_run(monkeypatch):
    clock = {"now": 0.0}
    monkeypatch.setattr(deadline_module.time, "time", lambda: clock["now"])
    limit = Deadline.after(3600)
    clock["now"] = 3600 - 121
    assert limit.leaves_time_to_start()
    clock["now"] = 3600 - 119
    assert not limit.leaves_time_to_start()


def run_args(results: Path, steps: int) -> list[str]:
    return ["run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", str(steps),
            "--results", str(results), "--set", *SMALL]


def run_dir(results: Path) -> Path:
    return results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0"


def test_a_run_stopped_by_its_time_limit_exits_75_and_resumes_to_the_uninterrupted_tables(tmp_path):
    limited = suite_cli(*run_args(tmp_path / "limited", 30000), "--time-limit", "10s")
    assert limited.returncode == EXIT_TIME_LIMIT, limited.stdout + limited.stderr
    assert "time limit:" in limited.stdout and "run the same command to resume" in limited.stdout
    status = json.loads((run_dir(tmp_path / "limited") / "status.json").read_text())
    assert status["state"] == "stopped" and 0 < status["env_steps"] < 30000
    resumed = suite_cli(*run_args(tmp_path / "limited", 30000), check=True)
    assert "resuming" in resumed.stdout
    suite_cli(*run_args(tmp_path / "straight", 30000), check=True)
    for table in ("eval.csv", "episodes.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(run_dir(tmp_path / "limited") / table),
                                      pd.read_csv(run_dir(tmp_path / "straight") / table), check_exact=True)


def test_the_matrix_under_a_time_limit_stops_every_run_and_the_same_command_finishes_them(tmp_path):
    experiment = tmp_path / "long.toml"
    experiment.write_text('profile = { name = "long", extends = "smoke", budgets = { "InvertedPendulum-v5" = 30000 } }\n'
                          '[[matrix]]\nenvs = ["InvertedPendulum-v5"]\nmethods = ["td3"]\nseeds = [0, 1]\n')
    command = ["run", "--all", "--experiment", str(experiment), "--results", str(tmp_path / "r"), "--workers", "2",
               "--set", *SMALL]
    limited = suite_cli(*command, "--time-limit", "12s")
    assert limited.returncode == EXIT_TIME_LIMIT, limited.stdout + limited.stderr
    assert "time limit (12 s): 2 runs stopped or not started" in limited.stdout
    states = [json.loads((tmp_path / "r" / "long" / "InvertedPendulum-v5" / "td3" / f"seed-{s}" / "status.json")
                         .read_text())["state"] for s in (0, 1)]
    assert states == ["stopped", "stopped"]
    finished = suite_cli(*command)
    assert finished.returncode == 0 and "2 done" in finished.stdout, finished.stdout + finished.stderr


def test_a_bad_time_limit_is_one_line_and_exit_2(tmp_path):
    outcome = suite_cli(*run_args(tmp_path, 1000), "--time-limit", "soon")
    assert outcome.returncode == 2 and "invalid duration 'soon'" in outcome.stderr
    assert not tmp_path.joinpath("smoke").exists()
