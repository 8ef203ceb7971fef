"""Foot slide: how far a planted foot travels, to judge a transition's blend.

Glossary:
- Foot: a joint whose median height is below ``foot_height_m``; it is planted in a frame when
  it is within ``contact_m`` of its lowest height.
- Slide of a run of frames: for the foot that slides most, its horizontal travel between
  consecutive frames in which it is planted, metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.graph.build.takes import BuildTake
from motiontree.motion.footlock import planted_travel


def foot_joints(takes: Sequence[BuildTake], config: BuildConfig = BUILD_DEFAULTS) -> np.ndarray:
    """Indices ``(k,)`` of the joints whose median height over all takes is below
    ``foot_height_m``."""
    y = np.concatenate([t.positions[t.first :, :, 1] for t in takes])
    return np.flatnonzero(np.median(y, axis=0) < config.foot_height_m).astype(np.int64)


def contact_heights(
    takes: Sequence[BuildTake], feet: np.ndarray, config: BuildConfig = BUILD_DEFAULTS
) -> np.ndarray:
    """Height ``(k,)`` metres below which each foot joint counts as planted."""
    y = np.concatenate([t.positions[t.first :, :, 1][:, feet] for t in takes])
    return np.percentile(y, 2.0, axis=0) + config.contact_m


def foot_slide(positions: np.ndarray, feet: np.ndarray, contact_y: np.ndarray) -> float:
    """Slide (metres) of the frames ``positions (n, J, 3)``: the horizontal travel of the foot
    that slides most, between consecutive frames where it is planted in both
    (``motion.footlock.planted_travel``)."""
    return planted_travel(positions, feet, contact_y)
