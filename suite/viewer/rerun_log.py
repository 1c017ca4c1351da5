"""Live and recorded views of a run with rerun: what the harness logs, where it goes, and the layout.

One `RecordingStream` per run (never the global one), so parallel matrix workers never interleave runs.
Logging happens at episode ends and evaluations only, never per environment step. A resumed run first
replays what its store already holds (episodes.csv, eval.csv), so that `run.rrd` always shows the whole run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MODES = ("save", "spawn", "connect")
FRAME_EVERY = 4
"""Every FRAME_EVERY-th frame of the first episode of each evaluation is logged with --rerun-frames."""
FLUSH_EVERY_S = 1.0
TRACE_EVERY_S = 2.0
"""The selection trace (one point per step) is logged at most this often: live enough to watch, and a
recording of a million steps stays tens of MB."""


@dataclass(frozen=True)
class ViewerOptions:
    mode: str = "save"
    address: str | None = None
    frames: bool = False


def blueprint():
    """Curves on top (training and evaluation return, speed), the method's diagnostics below."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(rrb.Vertical(
        rrb.Horizontal(rrb.TimeSeriesView(origin="/curves/eval", name="evaluation return"),
                       rrb.TimeSeriesView(origin="/curves/train", name="training episodes"),
                       rrb.TimeSeriesView(origin="/curves/speed", name="env steps per second")),
        rrb.Horizontal(rrb.TimeSeriesView(origin="/agent/losses", name="losses"),
                       rrb.TimeSeriesView(origin="/agent/selection", name="selection: TD term, policy term, gaps"),
                       rrb.TimeSeriesView(origin="/agent/context", name="context: b_j on, classifier accuracy"),
                       rrb.Spatial2DView(origin="/trace", name="selection in the last episode (kept: red)")),
        rrb.Spatial2DView(origin="/frames", name="evaluation frames"),
        row_shares=[2, 2, 1]))


def _finite(value) -> bool:
    return (isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
            and math.isfinite(value))


class RunViewer:
    """The rerun side of one run."""

    def __init__(self, options: ViewerOptions, run_name: str, run_dir: Path):
        import rerun as rr

        self.rr = rr
        self.options = options
        self.stream = rr.RecordingStream(application_id="amtd-suite", recording_id=run_name)
        self.stream.send_recording_name(run_name)
        if options.mode == "save":
            self.stream.save(run_dir / "run.rrd", default_blueprint=blueprint())
        elif options.mode == "spawn":
            self.stream.spawn(default_blueprint=blueprint())
        else:
            self.stream.connect_grpc(options.address, default_blueprint=blueprint())
        self.last_trace = -TRACE_EVERY_S
        self.pending: list[dict] = []
        self.last_flush = time.monotonic()

    def _at(self, step: int, episode: int) -> None:
        self.stream.set_time("step", sequence=int(step))
        self.stream.set_time("episode", sequence=int(episode))

    def _scalar(self, path: str, value) -> None:
        if _finite(value):
            self.stream.log(path, self.rr.Scalars(float(value)))

    def episode(self, row: dict, steps_per_second: float | None) -> None:
        """One training episode: its return and length, and every metric the agent reported. Episodes are
        sent in columns, at most every FLUSH_EVERY_S (one call per series instead of one per value)."""
        self.pending.append({**row, "steps_per_second": steps_per_second})
        if time.monotonic() - self.last_flush >= FLUSH_EVERY_S:
            self.flush()

    def flush(self) -> None:
        self.last_flush = time.monotonic()
        rows, self.pending = self.pending, []
        if not rows:
            return
        series = {"return": "curves/train/return", "length": "curves/train/length",
                  "steps_per_second": "curves/speed/steps_per_second"}
        series.update({key: f"agent/{key}" for row in rows for key in row if "/" in key})
        for key, path in series.items():
            kept = [(row["step"], row["episode"], float(row[key])) for row in rows
                    if _finite(row.get(key))]
            if not kept:
                continue
            steps, episodes, values = zip(*kept)
            self.stream.send_columns(path, indexes=[self.rr.TimeColumn("step", sequence=steps),
                                                    self.rr.TimeColumn("episode", sequence=episodes)],
                                     columns=self.rr.Scalars.columns(scalars=values))

    def evaluation(self, row: dict) -> None:
        self._at(row["step"], row["episode"])
        self._scalar("curves/eval/return", row["return_mean"])
        self._scalar("curves/eval/return_min", row["return_min"])
        self._scalar("curves/eval/return_max", row["return_max"])

    def trace(self, trace, step: int, episode: int) -> None:
        """The score of every step of the episode just ended (`trace.score`), the kept step of each
        interval (`trace.kept`) in red."""
        if time.monotonic() - self.last_trace < TRACE_EVERY_S:
            return
        self.last_trace = time.monotonic()
        self._at(step, episode)
        score = trace.score.detach().cpu().numpy().astype(np.float32)
        kept = trace.kept.detach().cpu().numpy()
        t = np.arange(len(score), dtype=np.float32)
        height = np.log10(np.maximum(score, 1e-12))
        self.stream.log("trace/score", self.rr.Points2D(np.stack([t, -height], axis=1), radii=0.3,
                                                        colors=[70, 130, 180]))
        self.stream.log("trace/kept", self.rr.Points2D(np.stack([t[kept], -height[kept]], axis=1), radii=0.6,
                                                       colors=[220, 20, 60]))
        if kept.any():
            gaps = np.diff(np.append(t[kept], len(t)))
            self._scalar("agent/selection/gap_max", float(gaps.max()))

    def frame(self, image: np.ndarray, step: int, episode: int, index: int) -> None:
        self._at(step, episode)
        self.stream.set_time("frame", sequence=index)
        self.stream.log("frames/evaluation", self.rr.Image(image))

    def replay(self, episodes: list[dict], evaluations: list[dict]) -> None:
        """Log a resumed run's stored history first."""
        self.pending.extend(episodes)
        self.flush()
        for row in evaluations:
            self.evaluation(row)

    def close(self) -> None:
        """Send what is pending and disconnect. A viewer that cannot be reached (`connect` to a closed port)
        costs the run nothing: it is said in one line and the run's own outcome stands."""
        try:
            self.flush()
            self.stream.flush()
            self.stream.disconnect()
        except Exception as error:  # noqa: BLE001 - whatever the sink raises, the run is stored already
            where = self.options.address if self.options.mode == "connect" else self.options.mode
            print(f"rerun: the viewer ({where}) did not receive this run's data ({type(error).__name__}: "
                  f"{str(error)[:200]}); the run itself is stored in its run directory", flush=True)



RENDER_HELP = "headless MuJoCo renders with MUJOCO_GL=egl (or osmesa); Box2D and classic control need pygame"
