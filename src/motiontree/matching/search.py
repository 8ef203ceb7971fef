"""Nearest-row search in the matching database: a numba brute force, a k-d tree, a numpy oracle.

Glossary:
- ``features``: ``(N, D)`` float64 normalised rows; ``query``: ``(D,)`` float64 normalised the
  same way; cost: the squared Euclidean distance of the two.
- ``allowed``: ``(N,)`` bool; rows where it is False are never returned.
- Result: ``(row, cost)``, the allowed row of least cost, ties to the lowest row index;
  ``(-1, inf)`` when no row is allowed.
- Backends: ``search_brute`` (one flat loop with an early exit once a row's partial cost
  reaches the best so far, as Holden's ``database_search``), ``KDTreeSearch`` (scipy's cKDTree,
  asking for more neighbours until one is allowed and no tie can hide beyond them) and
  ``search_brute_numpy``, the oracle both are tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial import cKDTree


def search_brute_numpy(
    features: np.ndarray, query: np.ndarray, allowed: np.ndarray
) -> tuple[int, float]:
    """The oracle: every cost, then the first allowed minimum (see the module glossary)."""
    cost = np.sum((features - query[None, :]) ** 2, axis=1)
    cost = np.where(allowed, cost, np.inf)
    if not np.any(allowed):
        return -1, math.inf
    r = int(np.argmin(cost))
    return r, float(cost[r])


@njit(cache=True, nogil=True)
def search_brute(
    features: np.ndarray, query: np.ndarray, allowed: np.ndarray
) -> tuple[int, float]:
    """The allowed row of least cost, ties to the lowest index (see the module glossary).

    ``features (N, D)`` float64 C-contiguous, ``query (D,)`` float64, ``allowed (N,)`` bool.
    A row stops being summed as soon as its partial cost reaches the best so far; a later row
    must be strictly better to win, so ties go to the lowest index. Allocates nothing.
    """
    best = -1
    best_cost = np.inf
    n, d = features.shape
    for r in range(n):
        if not allowed[r]:
            continue
        acc = 0.0
        for k in range(d):
            t = features[r, k] - query[k]
            acc += t * t
            if acc >= best_cost:
                break
        if acc < best_cost:
            best_cost = acc
            best = r
    return best, best_cost


class KDTreeSearch:
    """scipy's cKDTree over the rows, with the ``allowed`` mask and the tie rule of the
    module glossary (exact costs recomputed in numpy for the rows it returns)."""

    def __init__(self, features: np.ndarray, first_k: int = 8) -> None:
        self.features = np.ascontiguousarray(features, dtype=np.float64)
        self.tree = cKDTree(self.features)
        self.first_k = int(first_k)

    def __call__(self, query: np.ndarray, allowed: np.ndarray) -> tuple[int, float]:
        n = self.features.shape[0]
        k = min(self.first_k, n)
        while True:
            dist, idx = self.tree.query(query, k=k)
            idx = np.atleast_1d(idx)
            dist = np.atleast_1d(dist)
            ok = allowed[idx]
            if np.any(ok):
                rows = idx[ok]
                cost = np.sum((self.features[rows] - query[None, :]) ** 2, axis=1)
                best = float(cost.min())
                # A tie (or a rounding twin) may sit beyond the k returned rows only if the
                # farthest returned one is no farther than the best.
                if k >= n or dist[-1] ** 2 > best * (1.0 + 1e-9) + 1e-12:
                    tied = rows[cost <= best]
                    r = int(tied.min())
                    return r, float(cost[rows == r][0])
            elif k >= n:
                return -1, math.inf
            k = min(4 * k, n)


def make_search(features: np.ndarray, backend: str, kdtree_min_rows: int = 5000):  # noqa: ANN201
    """A ``search(query, allowed) -> (row, cost)`` over ``features`` with ``backend`` "brute",
    "kdtree" or "auto" (brute below ``kdtree_min_rows`` rows). ``ValueError`` for another."""
    feats = np.ascontiguousarray(features, dtype=np.float64)
    if backend == "auto":
        backend = "brute" if feats.shape[0] < kdtree_min_rows else "kdtree"
    if backend == "brute":
        return lambda q, allowed: search_brute(feats, q, allowed)
    if backend == "kdtree":
        return KDTreeSearch(feats)
    raise ValueError(f"unknown search backend {backend!r} (expected brute, kdtree or auto)")
