"""MuJoCo prints its warnings straight to stderr, where they break into the progress display of every
matrix worker. They are routed into Python's `warnings` instead, so that `-W` and filters apply, and the
one that gymnasium's own HalfCheetah model raises under mujoco >= 4 (a deprecated `settotalmass`
attribute in an asset this project does not own, harmless to the simulation) is filtered out."""

from __future__ import annotations

import warnings
from functools import cache


class MuJoCoWarning(RuntimeWarning):
    pass


def _warn(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", MuJoCoWarning, stacklevel=2)


@cache
def route_mujoco_warnings() -> None:
    try:
        import mujoco
    except ImportError:
        return
    warnings.filterwarnings("ignore", message="MuJoCo: compiler attribute 'settotalmass' is deprecated",
                            category=MuJoCoWarning)
    mujoco.set_mju_user_warning(_warn)
