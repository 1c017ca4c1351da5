"""The command-line side of rerun: `--rerun` on `suite run`, and `suite view RUN_DIR`."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from suite.cli.common import console
from suite.core.errors import UsageError
from suite.viewer.rerun_log import MODES, ViewerOptions


def add_viewer_arguments(run) -> None:
    group = run.add_argument_group("rerun (live and recorded views)")
    group.add_argument("--rerun", nargs="?", const="save", choices=MODES, default=None,
                       help="save (default when given: <run>/run.rrd, headless), spawn a local viewer, or "
                            "connect to a running one")
    group.add_argument("--rerun-addr", default=None,
                       help="viewer address for --rerun connect (default rerun+http://127.0.0.1:9876/proxy)")
    group.add_argument("--rerun-frames", action="store_true",
                       help="also log rendered frames of evaluation episodes (headless MuJoCo: MUJOCO_GL=egl)")


def viewer_options(args) -> ViewerOptions | None:
    if args.rerun is None:
        if args.rerun_frames or args.rerun_addr:
            raise UsageError("--rerun-frames and --rerun-addr need --rerun (save, spawn or connect)")
        return None
    if args.rerun_addr and args.rerun != "connect":
        raise UsageError("--rerun-addr is for --rerun connect")
    if args.rerun == "spawn" and not _has_display():
        raise UsageError("--rerun spawn opens a viewer window, and there is no display here: use --rerun save "
                         "(then suite view RUN_DIR where there is one) or --rerun connect to a remote viewer")
    return ViewerOptions(mode=args.rerun, address=args.rerun_addr, frames=args.rerun_frames)


def add_parser(commands) -> None:
    view = commands.add_parser("view", help="open a run's stored rerun recording (run.rrd)")
    view.add_argument("run_dir", type=Path, help="a run directory, e.g. results/quick/Hopper-v5/amtd/seed-0")


def _has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args) -> int:
    recording = args.run_dir / "run.rrd" if args.run_dir.is_dir() else args.run_dir
    if not (recording.exists() or recording.is_symlink()):
        raise UsageError(f"no recording at {recording}: run with --rerun save to write one")
    if recording.is_symlink() or not recording.is_file():
        raise UsageError(f"{recording} is {'a symbolic link' if recording.is_symlink() else 'not a regular file'}, "
                         "not a recording the suite wrote: the viewer is not opened on it")
    viewer = shutil.which("rerun") or f"{sys.executable} -m rerun"
    command = f"{viewer} {recording.resolve()}"
    if not _has_display():
        console.print(f"no display here; open the recording where there is one with:\n  {command}", highlight=False)
        return 0
    console.print(f"opening {recording.resolve()}", highlight=False)
    return subprocess.call([*viewer.split(), str(recording.resolve())])
