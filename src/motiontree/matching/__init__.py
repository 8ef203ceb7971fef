"""Motion matching: the controller game studios use, as the tree's peer in the same harness.

Beside ``motiontree.planner`` (it may import motion, graph, scene and planner, never control,
viewer, experiments or cli). ``make_mm`` and ``make_mm_blind`` have the signature of
``motiontree.experiments.baselines.make_canned``; ``bench_matching`` gives the search timings.
See docs/MATCHING.md.
"""

from motiontree.matching.bench import bench_matching
from motiontree.matching.controller import MatchingPlanner, make_mm, make_mm_blind
from motiontree.matching.database import (
    FEATURE_GROUPS,
    MATCHING_DEFAULTS,
    MatchingConfig,
    MatchingDatabase,
    database_build,
)
from motiontree.matching.search import KDTreeSearch, search_brute, search_brute_numpy

__all__ = [
    "FEATURE_GROUPS",
    "MATCHING_DEFAULTS",
    "KDTreeSearch",
    "MatchingConfig",
    "MatchingDatabase",
    "MatchingPlanner",
    "bench_matching",
    "database_build",
    "make_mm",
    "make_mm_blind",
    "search_brute",
    "search_brute_numpy",
]
