"""Progress display: rich bars with the rate and an ETA in a terminal; in a log file (nohup, CI), where
rich draws nothing until the end, one plain line per task every LOG_EVERY_S seconds instead."""

from __future__ import annotations

import time

from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.text import Text

LOG_EVERY_S = 30.0


class RateColumn(ProgressColumn):
    """Units per second of a task (steps/s, episodes/s or runs/s)."""

    def render(self, task) -> Text:
        # a finished task's rate over its whole run (rich's finished_speed is the last window's estimate)
        speed = task.completed / task.elapsed if task.finished and task.elapsed else task.speed
        return Text(f"{speed:,.1f} {task.fields.get('unit', 'it')}/s" if speed else "-")


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "-:--:--"
    seconds = int(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class LoggedProgress(Progress):
    def __init__(self, *columns, console: Console, **kwargs):
        super().__init__(*columns, console=console, **kwargs)
        self._logged: dict = {}
        self._finished: set = set()

    def update(self, task_id, **kwargs) -> None:
        super().update(task_id, **kwargs)
        if self.console.is_terminal:
            return
        now = time.monotonic()
        task = self._tasks[task_id]
        if task_id not in self._logged:
            self._logged[task_id] = (now, task.completed)   # the first line comes LOG_EVERY_S later
            if not task.finished:
                return
        last_time, last_done = self._logged[task_id]
        if task.completed < last_done:                 # went back (a resume from an older checkpoint): a new window
            self._logged[task_id] = (now, task.completed)
            return
        if task_id in self._finished or (now - last_time < LOG_EVERY_S and not task.finished):
            return
        if task.finished:
            self._finished.add(task_id)
        self._logged[task_id] = (now, task.completed)
        # The rate since the last line (rich's own estimate needs several updates within its window);
        # the whole task's on its last line.
        if task.finished:
            speed = task.completed / task.elapsed if task.elapsed else None
        else:
            speed = (task.completed - last_done) / (now - last_time) if now > last_time else None
        rate = f"{speed:,.1f} {task.fields.get('unit', 'it')}/s" if speed else "-"
        remaining = (task.total - task.completed) / speed if speed and task.total else None
        self.console.print(f"{task.description.strip()}: {task.completed:,.0f}/{task.total:,.0f} {rate}, "
                           f"elapsed {_clock(task.elapsed)}, ETA {_clock(remaining)}", highlight=False)


def progress_bar(console: Console) -> Progress:
    return LoggedProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), RateColumn(),
                          TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console)
