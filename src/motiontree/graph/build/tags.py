"""Automatic clip tags (idle, stop, walk, run, turn left/right) from a clip's root motion.

Glossary:
- Axes: +Y up, ground y = 0, metres, seconds, radians. Heading 0 faces +Z; positive turns
  toward +X, the avatar's left.
"""

from __future__ import annotations

import math

import numpy as np

from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.motion.clip import Clip


def clip_tags(clip: Clip, config: BuildConfig = BUILD_DEFAULTS) -> tuple[str, ...]:
    """Tags from the clip's root motion: ``idle``+``stay`` (stays put), ``stop`` (moves, then
    comes to rest), ``walk`` or ``run`` (by mean ground speed), ``turn`` with ``left`` or
    ``right`` (turns further than ``turn_tag_deg``)."""
    track = np.vstack((clip.root_track, clip.end_pose[None]))
    step = np.hypot(*np.diff(track[:, :2], axis=0).T) * clip.fps  # (F,) m/s
    mean = float(step.mean())
    edge = max(1, min(len(step), round(config.edge_s * clip.fps)))
    start, end = float(step[:edge].mean()), float(step[-edge:].mean())
    tags: list[str] = []
    if mean < config.idle_speed:
        tags += ["idle", "stay"]
    elif end < config.stop_end_speed and start > end:
        tags.append("stop")
    elif mean >= config.run_speed:
        tags.append("run")
    else:
        tags.append("walk")
    turn = math.degrees(clip.turn_rad)
    if abs(turn) >= config.turn_tag_deg:
        tags += ["turn", "left" if turn > 0 else "right"]
    return tuple(tags)
