"""Speed measurements of the collision kernel and the tree growth (``motiontree bench``).

A layer above the core: it imports ``scene``, ``graph`` and ``planner``, and no core module
imports it. Speed is measured here and in ``benchmarks/``, never in pass/fail tests.

- ``collision``: candidates per second through the collision kernel and its numpy oracle.
- ``growth``: end-to-end growth rates and wall-clock overruns, beside an idle clock loop's.
- ``matching``: motion matching search time per query and database size.
- ``run``: the scenes, the sizes (``BenchConfig``) and the one JSON-ready result.
"""

from motiontree.bench.collision import benchmark_kernel, broad_free_fraction
from motiontree.bench.growth import growth_rates, spin_overruns
from motiontree.bench.matching import matching_section
from motiontree.bench.run import BenchConfig, generated_room_map, run_bench

__all__ = [
    "BenchConfig",
    "benchmark_kernel",
    "broad_free_fraction",
    "generated_room_map",
    "growth_rates",
    "matching_section",
    "run_bench",
    "spin_overruns",
]
