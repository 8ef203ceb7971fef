"""The crowd figures of ``motiontree bench``: CPU milliseconds per frame of a crowd on the
built-in maze, per avatar, and how many avatars one core steps at 30 fps at that budget."""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def crowd_section(graph: Any, avatars: int, frames: int, tests_per_avatar: int,
                  seed: int = 0) -> dict[str, Any]:
    """Run ``avatars`` avatars on ``builtin:maze`` for ``frames`` frames at
    ``tests_per_avatar`` tests each per frame (after one frame to compile or load the kernels);
    CPU time of this process, so a loaded machine's waiting is not counted."""
    from motiontree.crowd import Crowd, FrameShares
    from motiontree.scene import load_scene

    crowd = Crowd(load_scene("builtin:maze"), graph, avatars, np.random.default_rng(seed))
    crowd.step(FrameShares(avatars, tests=tests_per_avatar * avatars))
    cpu0 = time.process_time()
    for _ in range(frames):
        crowd.step(FrameShares(avatars, tests=tests_per_avatar * avatars))
    ms = 1e3 * (time.process_time() - cpu0) / max(1, frames)
    s = crowd.summary()
    per_avatar = ms / avatars
    return {
        "scene": "builtin:maze",
        "avatars": avatars,
        "tests_per_avatar": tests_per_avatar,
        "cpu_ms_per_frame": ms,
        "cpu_ms_per_avatar": per_avatar,
        "avatars_per_core_30fps": (1000.0 / 30.0) / per_avatar if per_avatar > 0 else None,
        "repair_us": s["repair_us_mean"],
        "collision_frames": s["collision_frames"],
    }
