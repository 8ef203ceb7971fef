"""The problems of an evaluation: planners named on the command line, the ``.scen``
problems chosen, and each problem's scene and start heading.

Glossary:
- A Moving AI cell ``(col, row)`` is the ground square ``[col c, (col + 1) c) x [row c,
  (row + 1) c)`` for the cell size ``c`` (``cell_m``), as ``read_movingai_map``.
- Problem: one ``.scen`` line: start and goal cells and the optimal octile path length in
  cells (times ``cell_m``: metres). The avatar starts at the start cell's centre facing along
  the first step of an optimal grid path, and reaches the goal when its root enters the circle
  of half a cell around the goal cell's centre.
- Problem choice: problems whose optimal time exceeds ``time_limit_s / time_slack`` are
  skipped (they could not be finished at a realistic pace); of the rest, ``problems`` are
  taken evenly over the buckets (several per bucket round-robin when there are fewer buckets
  than problems), one drawn with the seed inside each bucket.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from motiontree.errors import InputError
from motiontree.experiments.evaluate.config import PLANNERS


def parse_planners(text: str | Sequence[str]) -> tuple[str, ...]:
    """Planner names from ``"canned,greedy,fmt1"`` (or a sequence); ``InputError`` for an
    unknown or repeated one."""
    names = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    names = [s for s in names if s]
    if not names:
        raise InputError(f"no planner given (choose from {', '.join(PLANNERS)})")
    for n in names:
        if n not in PLANNERS:
            raise InputError(f"unknown planner {n!r} (choose from {', '.join(PLANNERS)})")
    if len(set(names)) != len(names):
        raise InputError(f"a planner is named twice in {','.join(names)}")
    return tuple(names)


def check_scen_fits_map(problems: Sequence[Any], grid: Any, scen_path: str) -> None:
    """``InputError`` when a problem is for another map size or starts or ends on a wall."""
    for p in problems:
        if (p.width, p.height) != (grid.width, grid.height):
            raise InputError(f"this problem is for a {p.width} x {p.height} map, but the map is "
                             f"{grid.width} x {grid.height}", scen_path, p.line)
        for label, c, r in (("start", p.start_col, p.start_row), ("goal", p.goal_col, p.goal_row)):
            if not grid.is_free(c, r):
                raise InputError(f"the {label} cell ({c}, {r}) is blocked in the map", scen_path,
                                 p.line)


def select_problems(
    problems: Sequence[Any],
    *,
    count: int | None,
    bucket: int | None,
    cell_m: float,
    walk_speed_mps: float,
    time_limit_s: float,
    time_slack: float,
    seed: int,
) -> tuple[list[Any], int]:
    """The problems to evaluate and how many were skipped as too long (see the glossary).

    ``bucket``: only that bucket's problems (all of them, or ``count`` of them). ``count``
    ``None`` with a bucket means all.
    """
    longest_s = time_limit_s / time_slack
    pool = [p for p in problems if bucket is None or p.bucket == bucket]
    ok = [p for p in pool if p.optimal_length * cell_m / walk_speed_mps <= longest_s + 1e-9]
    skipped = len(pool) - len(ok)
    if count is None:
        return ok, skipped
    if count <= 0 or not ok:
        return [], skipped
    rng = np.random.default_rng(seed)
    by_bucket: dict[int, list[Any]] = {}
    for p in ok:
        by_bucket.setdefault(p.bucket, []).append(p)
    for members in by_bucket.values():
        rng.shuffle(members)  # type: ignore[arg-type]
    keys = sorted(by_bucket)
    chosen: list[Any] = []
    rounds = 0
    while len(chosen) < min(count, len(ok)):
        left = [b for b in keys if len(by_bucket[b]) > rounds]
        need = min(count, len(ok)) - len(chosen)
        if len(left) > need:
            # Evenly spaced over the buckets still holding problems, ends included.
            idx = np.unique(np.round(np.linspace(0, len(left) - 1, need)).astype(int))
            left = [left[i] for i in idx]
        chosen.extend(by_bucket[b][rounds] for b in left)
        rounds += 1
    chosen.sort(key=lambda p: (p.bucket, p.line))
    return chosen, skipped


def _grid_graph(blocked: np.ndarray) -> sparse.csr_matrix:
    """Octile step costs between free cells (straight 1, diagonal sqrt 2, no corner cutting)
    as a sparse ``(H W, H W)`` matrix; cell ``(row, col)`` is node ``row W + col``."""
    h, w = blocked.shape
    free = ~blocked
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    costs: list[np.ndarray] = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = free[r0:r1, c0:c1]
        b = free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok = a & b
        if dr and dc:
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        rr, cc = np.nonzero(ok)
        src = (rr + r0) * w + (cc + c0)
        dst = (rr + r0 + dr) * w + (cc + c0 + dc)
        cost = math.sqrt(2.0) if dr and dc else 1.0
        rows += [src, dst]
        cols += [dst, src]
        costs += [np.full(len(src), cost), np.full(len(src), cost)]
    n = h * w
    return sparse.csr_matrix((np.concatenate(costs), (np.concatenate(rows),
                              np.concatenate(cols))), shape=(n, n))


def first_step_headings(grid: Any, problems: Sequence[Any]) -> list[float]:
    """Per problem, the heading (radians) of the first step of an optimal octile grid path from
    start to goal; ties go to the step closest to the straight line to the goal. A problem whose
    start is its goal faces +Z."""
    if not problems:
        return []
    blocked = np.asarray(grid.blocked, dtype=bool)
    h, w = blocked.shape
    graph = _grid_graph(blocked)
    goals = sorted({p.goal_row * w + p.goal_col for p in problems})
    dist = csgraph.dijkstra(graph, directed=False, indices=goals)
    row_of = {g: i for i, g in enumerate(goals)}
    out = []
    for p in problems:
        d = dist[row_of[p.goal_row * w + p.goal_col]]
        sr, sc = p.start_row, p.start_col
        if (sr, sc) == (p.goal_row, p.goal_col) or not np.isfinite(d[sr * w + sc]):
            out.append(math.atan2(p.goal_col - sc, p.goal_row - sr) if (sr, sc) != (
                p.goal_row, p.goal_col) else 0.0)
            continue
        straight = math.atan2(p.goal_col - sc, p.goal_row - sr)
        best: tuple[float, float, float] | None = None
        nbr = graph.getrow(sr * w + sc)
        for node, cost in zip(nbr.indices.tolist(), nbr.data.tolist(), strict=True):
            total = cost + d[node]
            r, c = divmod(node, w)
            heading = math.atan2(c - sc, r - sr)
            off = abs(math.remainder(heading - straight, 2.0 * math.pi))
            key = (round(total, 6), off, heading)
            if best is None or key < best:
                best = key
        out.append(best[2] if best is not None else straight)
    return out


def problem_scene(base: Any, problem: Any, heading_rad: float, cell_m: float) -> Any:
    """The map's scene with the avatar at the problem's start facing ``heading_rad`` and the
    goal circle (half a cell) at its goal; validated."""
    from motiontree.scene.formats import problem_start_goal
    from motiontree.scene.model import check_scene

    start, goal = problem_start_goal(problem, cell_m)
    start[2] = heading_rad
    return check_scene(base.with_start_goal(start, goal))
