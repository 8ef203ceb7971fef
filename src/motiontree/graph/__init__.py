"""The motion graph: clips as nodes, feasible transitions as edges; spec files; validation."""

from motiontree.graph.builtin import BUILTIN_GRAPHS, builtin_boundaries, builtin_graph
from motiontree.graph.model import (
    Boundary,
    MotionGraph,
    Problem,
    boundary_distances,
    boundary_from_motion,
    boundary_of,
    end_frame_positions,
)
from motiontree.graph.spec import (
    DEFAULTS,
    ClipSpec,
    GraphDefaults,
    GraphSpec,
    Take,
    TransitionSpec,
    build_graph,
    load_graph,
    parse_spec,
    read_take,
)
from motiontree.graph.validate import check_spec, graph_problems, validate_graph

__all__ = [
    "BUILTIN_GRAPHS",
    "DEFAULTS",
    "Boundary",
    "ClipSpec",
    "GraphDefaults",
    "GraphSpec",
    "MotionGraph",
    "Problem",
    "Take",
    "TransitionSpec",
    "boundary_distances",
    "boundary_from_motion",
    "boundary_of",
    "build_graph",
    "builtin_boundaries",
    "builtin_graph",
    "check_spec",
    "end_frame_positions",
    "graph_problems",
    "load_graph",
    "parse_spec",
    "read_take",
    "validate_graph",
]
