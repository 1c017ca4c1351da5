"""The progress a matrix shows: a resumed run's rate and ETA come from its own steps, never from the status a
killed process left behind."""

from __future__ import annotations

import io
import re
import time

from rich.console import Console

from suite.cli import progress
from suite.cli.matrix import live_progress


def test_a_killed_runs_last_status_is_not_the_progress_of_its_resume():
    left_behind = {"state": "running", "updated": 100.0, "env_steps": 46_351, "episodes": 481}
    assert live_progress(left_behind, "steps", since=200.0) is None
    assert live_progress({**left_behind, "updated": 300.0}, "steps", since=200.0) == 46_351
    assert live_progress({**left_behind, "updated": 300.0}, "episodes", since=200.0) == 481
    assert live_progress({**left_behind, "updated": 300.0, "state": "done"}, "steps", since=200.0) is None
    assert live_progress({}, "steps", since=0.0) is None


def test_a_logged_rate_is_never_negative_when_progress_goes_back(monkeypatch):
    monkeypatch.setattr(progress, "LOG_EVERY_S", 0.0)
    out = io.StringIO()
    bar = progress.progress_bar(Console(file=out, force_terminal=False, width=200))
    with bar:
        task = bar.add_task("HalfCheetah-v5/amtd/seed-0", total=1_000_000, unit="steps")
        for done in (366_000, 364_000, 365_000, 366_000):     # the resume rewinds to its checkpoint, then goes on
            time.sleep(0.01)
            bar.update(task, completed=done)
    rates = [float(r.replace(",", "")) for r in re.findall(r"(-?[\d,]+\.\d) steps/s", out.getvalue())]
    assert rates and all(rate > 0 for rate in rates), out.getvalue()
    assert "ETA -" not in out.getvalue()


def test_a_logged_rate_counts_only_this_process_steps_and_survives_chunky_progress():
    """A run resumed at 900,000 steps whose status comes once per long episode: every line's rate is over
    the steps since the resume (never the 900,000 before it, never '-' for a window without a new status)."""
    clock = [0.0]
    out = io.StringIO()
    bar = progress.progress_bar(Console(file=out, force_terminal=False, width=200))
    bar.get_time = lambda: clock[0]
    with bar:
        task = bar.add_task("Ant-v5/amtd/seed-0", total=1_000_000, unit="steps")
        for now, done in ((0.0, 900_000), (30.0, 903_000), (60.0, 903_000), (90.0, 1_000_000)):
            clock[0] = now
            bar.update(task, completed=done)
    lines = [line for line in out.getvalue().splitlines() if line.startswith("Ant-v5")]
    assert lines == ["Ant-v5/amtd/seed-0: 903,000/1,000,000 100.0 steps/s, elapsed 0:00:30, ETA 0:16:10",
                     "Ant-v5/amtd/seed-0: 903,000/1,000,000 50.0 steps/s, elapsed 0:01:00, ETA 0:32:20",
                     "Ant-v5/amtd/seed-0: 1,000,000/1,000,000 1,111.1 steps/s, elapsed 0:01:30, ETA 0:00:00",
                     "Ant-v5/amtd/seed-0 " + "━" * 40 + " 1000000/1000000 1,111.1 steps/s 0:01:30 ETA 0:00:00"]
