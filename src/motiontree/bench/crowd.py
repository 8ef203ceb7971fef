"""The crowd figures of ``motiontree bench``: CPU milliseconds per frame of a crowd on the
built-in maze (the median frame), per avatar, and how many avatars one core steps at 30 fps at
that budget, the autopilots that steer them included."""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def crowd_section(graph: Any, avatars: int, frames: int, tests_per_avatar: int,
                  seed: int = 0, warm_frames: int = 45) -> dict[str, Any]:
    """Run ``avatars`` avatars on ``builtin:maze`` for ``frames`` frames at
    ``tests_per_avatar`` tests each per frame, after ``warm_frames`` frames (1.5 s: every
    avatar has chosen a clip, so every kernel a frame calls is compiled or loaded). The figure
    is the median of the frames' CPU time in this process, so a loaded machine's waiting is
    not counted, nor a rare slow frame."""
    from motiontree.crowd import Crowd, FrameShares
    from motiontree.scene import load_scene

    crowd = Crowd(load_scene("builtin:maze"), graph, avatars, np.random.default_rng(seed))
    for _ in range(warm_frames):
        crowd.step(FrameShares(avatars, tests=tests_per_avatar * avatars))
    cpu_ms = []
    for _ in range(frames):
        cpu0 = time.process_time()
        crowd.step(FrameShares(avatars, tests=tests_per_avatar * avatars))
        cpu_ms.append(1e3 * (time.process_time() - cpu0))
    ms = float(np.median(cpu_ms)) if cpu_ms else 0.0
    s = crowd.summary()
    per_avatar = ms / avatars
    return {
        "scene": "builtin:maze",
        "avatars": avatars,
        "tests_per_avatar": tests_per_avatar,
        "cpu_ms_per_frame": ms,
        "cpu_ms_per_frame_mean": float(np.mean(cpu_ms)) if cpu_ms else 0.0,
        "cpu_ms_per_avatar": per_avatar,
        "avatars_per_core_30fps": (1000.0 / 30.0) / per_avatar if per_avatar > 0 else None,
        "repair_us": s["repair_us_mean"],
        "collision_frames": s["collision_frames"],
    }
