"""Microseconds per motion matching query: numba brute force versus scipy's cKDTree.

Databases: the built-in graph's, any graph spec given (e.g. one built from the CMU takes with
``motiontree graph build ../shared/data/cmu_bvh/subject16_snu30/*.bvh --out /tmp/cmu.toml``),
and the last one tiled ``--tile`` times with small noise, to show where the k-d tree starts to
win (the figures of docs/MATCHING.md). Queries are rows moved by seeded noise.
Run: ``python benchmarks/bench_matching.py [GRAPH ...] [--tile 4 16 64] [--queries N]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from motiontree.graph import load_graph
from motiontree.matching import KDTreeSearch, bench_matching, database_build, search_brute
from motiontree.matching.bench import median_us


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("graphs", nargs="*", default=[])
    ap.add_argument("--tile", type=int, nargs="*", default=[4, 16, 64])
    ap.add_argument("--queries", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    specs = ["builtin:default", *args.graphs]
    print(f"{'database':<40} {'frames':>7} {'brute us':>9} {'kdtree us':>10}")
    for spec in specs:
        got = bench_matching(load_graph(spec), n_queries=args.queries, seed=args.seed)
        print(f"{spec:<40} {got['frames']:>7} {got['brute_us']:>9.1f} {got['kdtree_us']:>10.1f}")
    base = database_build(load_graph(specs[-1])).features
    rng = np.random.default_rng(args.seed)
    for k in args.tile:
        feats = np.ascontiguousarray(np.concatenate(
            [base + rng.normal(scale=0.05, size=base.shape) for _ in range(k)]))
        queries = feats[rng.integers(0, len(feats), args.queries)] + rng.normal(
            scale=0.3, size=(args.queries, feats.shape[1]))
        allowed = np.ones(len(feats), dtype=np.bool_)
        brute = median_us(lambda q, a, f=feats: search_brute(f, q, a), queries, allowed)
        kd = median_us(KDTreeSearch(feats), queries, allowed)
        print(f"{specs[-1] + f' x{k}':<40} {len(feats):>7} {brute:>9.1f} {kd:>10.1f}")


if __name__ == "__main__":
    main()
