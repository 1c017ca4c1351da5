"""MuJoCo prints its warnings straight to stderr, where they break into the progress display of every
matrix worker. They are routed into Python's `warnings` instead, so that `-W` and filters apply, and the
one that gymnasium's own HalfCheetah model raises under mujoco >= 4 (a deprecated `settotalmass`
attribute in an asset this project does not own, harmless to the simulation) is filtered out.

MuJoCo imports the renderer that MUJOCO_GL names as it is imported, and fails to import at all where that
renderer is missing (osmesa without OSMesa: an AttributeError from PyOpenGL). A renderer is never needed to
train, so a MUJOCO_GL that cannot be imported is checked in a subprocess first, reported once, and dropped."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from functools import cache


class MuJoCoWarning(RuntimeWarning):
    pass


def _warn(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", MuJoCoWarning, stacklevel=2)


def _drop_unusable_renderer() -> None:
    backend = os.environ.get("MUJOCO_GL")
    if not backend or "mujoco" in sys.modules:
        return
    probe = subprocess.run([sys.executable, "-c", "import mujoco"], capture_output=True, text=True, timeout=120)
    if probe.returncode != 0:
        last = (probe.stderr.strip().splitlines() or ["unknown error"])[-1]
        print(f"MUJOCO_GL={backend} cannot be used here ({last}); training without a renderer (no frames). For "
              "headless rendering install that backend (osmesa: libosmesa6) or use MUJOCO_GL=egl", file=sys.stderr,
              flush=True)
        del os.environ["MUJOCO_GL"]


@cache
def route_mujoco_warnings() -> None:
    _drop_unusable_renderer()
    warnings.filterwarnings("ignore", module="glfw")     # GLFW's own lines where no display exists
    try:
        import mujoco
    except ImportError:
        return
    warnings.filterwarnings("ignore", message="MuJoCo: compiler attribute 'settotalmass' is deprecated",
                            category=MuJoCoWarning)
    mujoco.set_mju_user_warning(_warn)
