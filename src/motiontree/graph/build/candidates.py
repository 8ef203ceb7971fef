"""Candidate transitions: frame pairs of the takes whose poses are close.

Glossary:
- Candidate: frames ``(take A, i)`` and ``(take B, j)`` whose windows are a local minimum of the
  pose distance (``graph.posedist``) below ``threshold_m``. It stands for two transitions, A at i
  to B at j and back: the window distance is symmetric.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.graph.build.takes import BuildTake
from motiontree.graph.posedist import (
    WindowFeatures,
    local_minima,
    window_features,
    window_weights,
)


@dataclass(frozen=True, eq=False)
class Candidates:
    """Candidate frame pairs, one row each way (see the module glossary), best first."""

    take_a: np.ndarray  # (n,) int64
    frame_a: np.ndarray  # (n,) int64 build frames
    take_b: np.ndarray  # (n,) int64
    frame_b: np.ndarray  # (n,) int64
    distance_m: np.ndarray  # (n,) float64
    pairs: int  # distinct candidates (a pair and its mirror count once)


def take_windows(takes: Sequence[BuildTake], config: BuildConfig) -> list[WindowFeatures]:
    """Each take's pose-distance windows (``posedist.window_features``)."""
    step = max(1, round(config.fps / config.window_hz))
    n_window = max(2, round(config.window_s * config.fps / step))
    w = window_weights(n_window, np.ones(takes[0].positions.shape[1]))
    return [window_features(t.positions, n_window, w, t.first, step) for t in takes]


def find_candidates(
    takes: Sequence[BuildTake],
    config: BuildConfig = BUILD_DEFAULTS,
    windows: Sequence[WindowFeatures] | None = None,
) -> Candidates:
    """Local minima of the pose distance below the threshold, over every pair of takes
    (a take with itself included, leaving out frames closer than a minimum clip)."""
    feats = take_windows(takes, config) if windows is None else windows
    radius = max(1, round(config.minima_radius_s * config.fps))
    min_gap = max(1, round(config.min_clip_s * config.fps))
    rows: list[tuple[np.ndarray, ...]] = []
    pairs = 0
    for a in range(len(takes)):
        for b in range(a, len(takes)):
            fa, fb = feats[a], feats[b]
            if len(fa.frame) == 0 or len(fb.frame) == 0:
                continue
            ia, ib, d = local_minima(
                fa, fb, config.threshold_m, radius, min_gap=min_gap if a == b else None
            )
            if a == b:
                # The matrix is symmetric: each candidate appears with its mirror already.
                pairs += int(np.sum(ia < ib))
                rows.append(
                    (np.full(len(ia), a), fa.frame[ia], np.full(len(ia), b), fb.frame[ib], d)
                )
            else:
                pairs += len(ia)
                rows.append(
                    (np.full(len(ia), a), fa.frame[ia], np.full(len(ia), b), fb.frame[ib], d)
                )
                rows.append(
                    (np.full(len(ia), b), fb.frame[ib], np.full(len(ia), a), fa.frame[ia], d)
                )
    if not rows:
        z = np.zeros(0, dtype=np.int64)
        return Candidates(z, z, z, z, np.zeros(0), 0)
    cols = [np.concatenate([r[k] for r in rows]) for k in range(5)]
    order = np.lexsort((cols[3], cols[2], cols[1], cols[0], cols[4]))
    ta, fa_, tb, fb_, dist = (c[order] for c in cols)
    return Candidates(
        ta.astype(np.int64),
        fa_.astype(np.int64),
        tb.astype(np.int64),
        fb_.astype(np.int64),
        dist.astype(np.float64),
        pairs,
    )
