"""Cutting the takes into clips at candidate frames, and the transitions between the cuts.

Glossary:
- Cut: a build frame of a take where one clip ends (its end frame) and the next starts.
  Transition ``(A, i) -> (B, j)`` goes from the clip of A ending at cut ``i`` to the clip of B
  starting at cut ``j``. Cuts of one take lie at least ``min_clip_s`` apart and from the take's
  first and last frames, so every clip lasts at least that long.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from motiontree.graph.build.candidates import Candidates
from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.graph.build.takes import BuildTake
from motiontree.graph.posedist import (
    WindowFeatures,
    pair_distances,
)


def cut_takes(
    takes: Sequence[BuildTake],
    candidates: Candidates,
    windows: Sequence[WindowFeatures],
    config: BuildConfig = BUILD_DEFAULTS,
) -> tuple[list[list[int]], list[tuple[int, int, int, int, float]]]:
    """Choose the cuts of every take and the transitions between them.

    The cuts are chosen among the candidates' frames, one at a time: next is the frame that
    matches most of the cuts already made (window distance below the threshold), then the one
    that takes part in most candidates, then the one matching them most closely; a cut must lie
    at least ``min_clip_s`` from the other cuts of its take and be a frame the spec can name
    (near a take's ends it may leave a piece too short for a clip, which the build leaves
    out). Matching the cuts made, rather than taking each candidate on its own, lines the cuts
    of all takes up at the same few poses (the same gait phases of a walk), so that most cuts
    join most others. Every pair of cuts whose windows match becomes a transition; cuts that
    join nothing are dropped again. Returns the sorted cuts of each take and the transitions
    ``(take a, cut i, take b, cut j, distance)``, both ways round.
    """
    min_len = max(1, round(config.min_clip_s * config.fps))
    row_of = [{int(f): r for r, f in enumerate(w.frame)} for w in windows]
    allowed = [t.representable() for t in takes]
    degree = Counter(zip(candidates.take_a.tolist(), candidates.frame_a.tolist(), strict=True))
    ends = [(t, k) for (t, k) in sorted(degree) if allowed[t][k] and k in row_of[t]]
    n = len(ends)
    if n == 0:
        return [[] for _ in takes], []
    e_take = np.array([t for t, _ in ends], dtype=np.int64)
    e_frame = np.array([k for _, k in ends], dtype=np.int64)
    e_row = np.array([row_of[t][k] for t, k in ends], dtype=np.int64)
    potential = np.array([degree[e] for e in ends], dtype=np.float64)
    score = np.zeros(n)
    closeness = np.zeros(n)  # summed (threshold - distance) to matching cuts: a tie-break
    free = np.ones(n, dtype=bool)
    chosen: list[int] = []

    def distances_to(e: int) -> np.ndarray:
        d = np.full(n, np.inf)
        t, r = int(e_take[e]), int(e_row[e])
        for u in range(len(takes)):
            sel = np.flatnonzero(e_take == u)
            if len(sel):
                d[sel] = pair_distances(windows[t], np.full(len(sel), r), windows[u], e_row[sel])
        return d

    dist_rows: list[np.ndarray] = []
    while free.any():
        cand = np.flatnonzero(free)
        e = int(cand[np.lexsort((closeness[cand], potential[cand], score[cand]))[-1]])
        chosen.append(e)
        d = distances_to(e)
        same = e_take == e_take[e]
        near = same & (np.abs(e_frame - e_frame[e]) < min_len)
        d[near] = np.inf
        free &= ~near
        match = d < config.threshold_m
        score += match
        closeness += np.where(match, config.threshold_m - d, 0.0)
        dist_rows.append(d)

    out: list[tuple[int, int, int, int, float]] = []
    chosen_arr = np.array(chosen, dtype=np.int64)
    for c, d in zip(chosen, dist_rows, strict=True):
        for o in chosen_arr[d[chosen_arr] < config.threshold_m]:
            out.append(
                (int(e_take[c]), int(e_frame[c]), int(e_take[o]), int(e_frame[o]), float(d[o]))
            )
    used = {(a, i) for a, i, _, _, _ in out} | {(b, j) for _, _, b, j, _ in out}
    cuts = [sorted(k for (t, k) in used if t == u) for u in range(len(takes))]
    return cuts, sorted(out)
