"""How fast the matching search runs on this machine (for ``motiontree bench``).

Speed is measured here, never in pass/fail tests. Queries are database rows moved by seeded
noise (about what a query off the data looks like), so every backend answers the same ones;
each figure is the median over the queries of one call's wall time, single-threaded.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from motiontree.matching.database import MATCHING_DEFAULTS, MatchingConfig, database_build
from motiontree.matching.search import KDTreeSearch, make_search, search_brute


def median_us(fn: Any, queries: np.ndarray, allowed: np.ndarray) -> float:
    """Median wall time (microseconds) of ``fn(query, allowed)`` over ``queries (Q, D)``."""
    fn(queries[0], allowed)  # compile / warm up
    times = np.empty(len(queries))
    for k, q in enumerate(queries):
        t0 = time.perf_counter()
        fn(q, allowed)
        times[k] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def bench_matching(
    graph: Any,
    config: MatchingConfig = MATCHING_DEFAULTS,
    n_queries: int = 500,
    noise: float = 0.3,
    seed: int = 0,
) -> dict[str, Any]:
    """Search timings on ``graph``'s database: ``brute_us`` (numba kernel), ``kdtree_us``
    (scipy cKDTree) and ``default_us`` (the configured backend, ``default_backend``), medians
    in microseconds per query; ``frames`` and ``features``, the database's size; ``build_s``,
    the time to build it."""
    t0 = time.perf_counter()
    db = database_build(graph, config)
    build_s = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    feats = np.ascontiguousarray(db.features)
    rows = rng.integers(0, db.n_rows, size=n_queries)
    queries = feats[rows] + rng.normal(scale=noise, size=(n_queries, db.n_features))
    allowed = np.ones(db.n_rows, dtype=np.bool_)
    kd = KDTreeSearch(feats)
    default = config.search
    if default == "auto":
        default = "brute" if db.n_rows < config.kdtree_min_rows else "kdtree"
    return {
        "frames": db.n_rows,
        "features": db.n_features,
        "build_s": build_s,
        "brute_us": median_us(lambda q, a: search_brute(feats, q, a), queries, allowed),
        "kdtree_us": median_us(kd, queries, allowed),
        "default_backend": default,
        "default_us": median_us(make_search(feats, default), queries, allowed),
    }
