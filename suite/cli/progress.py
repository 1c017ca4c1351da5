"""Progress display: rich bars with the rate and an ETA in a terminal; in a log file (nohup, CI), where
rich draws nothing until the end, one plain line per task every LOG_EVERY_S seconds instead."""

from __future__ import annotations

from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.text import Text

LOG_EVERY_S = 30.0


class RateColumn(ProgressColumn):
    """Units per second of a task (steps/s, episodes/s or runs/s)."""

    def render(self, task) -> Text:
        # a finished task's rate over what this process did of it (rich's finished_speed is the last window's
        # estimate; a resumed run's steps before its resume are not its rate)
        done = task.completed - task.fields.get("origin", 0)
        speed = done / task.elapsed if task.finished and task.elapsed else task.speed
        return Text(f"{speed:,.1f} {task.fields.get('unit', 'it')}/s" if speed else "-")


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "-:--:--"
    seconds = int(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class LoggedProgress(Progress):
    """Rich's bars in a terminal; off one, a line per task every LOG_EVERY_S seconds and one when it finishes.
    Rates are measured from where this process first saw a task (its `origin` field): a resumed run's steps
    before its resume are not its rate, and a run whose progress comes in chunks (one status per long
    episode) still has one between them."""

    def __init__(self, *columns, console: Console, **kwargs):
        super().__init__(*columns, console=console, **kwargs)
        self._origin: dict = {}        # task → (time, completed) when first updated: where its rate is measured from
        self._last_line: dict = {}     # task → when its last line was printed
        self._finished: set = set()

    def update(self, task_id, **kwargs) -> None:
        super().update(task_id, **kwargs)
        now = self.get_time()
        task = self._tasks[task_id]
        first = task_id not in self._origin or task.completed < self._origin[task_id][1]
        if first:          # first seen, or gone back (a resume from an older checkpoint): measured from here
            self._origin[task_id] = (now, task.completed)
            task.fields["origin"] = task.completed
            self._last_line.setdefault(task_id, now)          # the first line comes LOG_EVERY_S later
        if self.console.is_terminal or task_id in self._finished or (first and not task.finished):
            return
        if now - self._last_line[task_id] < LOG_EVERY_S and not task.finished:
            return
        if task.finished:
            self._finished.add(task_id)
        self._last_line[task_id] = now
        since, done = self._origin[task_id]
        speed = (task.completed - done) / (now - since) if now > since else None
        rate = f"{speed:,.1f} {task.fields.get('unit', 'it')}/s" if speed else "-"
        remaining = (task.total - task.completed) / speed if speed and task.total else None
        self.console.print(f"{task.description.strip()}: {task.completed:,.0f}/{task.total:,.0f} {rate}, "
                           f"elapsed {_clock(task.elapsed)}, ETA {_clock(remaining)}", highlight=False)


def progress_bar(console: Console) -> Progress:
    return LoggedProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), RateColumn(),
                          TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console)
