"""The motion matching section of ``motiontree bench``: search time per query and database
size, for the built-in database and for a user's graph.

Figures per graph (``motiontree.matching.bench_matching``): ``frames`` (database rows) and
``features`` (columns), ``build_s`` (seconds to build it), ``brute_us`` (the numba brute-force
kernel) and ``kdtree_us`` (scipy's cKDTree), medians in microseconds per query on one core,
and ``default_backend``/``default_us``, the backend ``MatchingConfig.search`` picks for that
size.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

BUILTIN_GRAPH = "builtin:default"


def matching_section(
    graph_spec: str = BUILTIN_GRAPH,
    n_queries: int = 500,
    progress: Callable[[str], None] | None = None,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """One entry per graph: the built-in one, then ``graph_spec`` when it is another; each is
    ``{"graph": spec, **bench_matching(...)}``."""
    from motiontree.graph import load_graph
    from motiontree.matching import bench_matching

    specs = [BUILTIN_GRAPH] + ([graph_spec] if graph_spec != BUILTIN_GRAPH else [])
    out = []
    for spec in specs:
        if progress:
            progress(f"motion matching search: {spec}")
        out.append({"graph": spec,
                    **bench_matching(load_graph(spec), n_queries=n_queries, seed=seed)})
    return out
