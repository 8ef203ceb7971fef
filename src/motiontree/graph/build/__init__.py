"""Build a motion graph from raw BVH takes (``motiontree graph build``), one step a module.

- ``config``: every default (``BuildConfig``, ``BUILD_DEFAULTS``);
- ``takes``: the BVH takes read in metres at the build's rate;
- ``candidates``: frame pairs whose poses are close (local minima of the pose distance);
- ``cutting``: the cuts of each take and the transitions between them;
- ``tags``: automatic clip tags from the root motion;
- ``footslide`` and ``blending``: how far a transition's blend slides a planted foot;
- ``assemble``: the whole build, pruned to its largest strongly connected component;
- ``spec_writer``: the graph spec (TOML) of a build;
- ``summary``: the build's summary and warnings.
"""

from motiontree.graph.build.assemble import (
    ClipPlan,
    EdgePlan,
    GraphBuild,
    build_from_takes,
    graph_of_spec,
)
from motiontree.graph.build.blending import blend_positions, blend_positions_many
from motiontree.graph.build.candidates import Candidates, find_candidates, take_windows
from motiontree.graph.build.config import BUILD_DEFAULTS, BuildConfig
from motiontree.graph.build.cutting import cut_takes
from motiontree.graph.build.footslide import contact_heights, foot_joints, foot_slide
from motiontree.graph.build.spec_writer import spec_text, write_spec
from motiontree.graph.build.summary import build_warnings, summary_lines, turn_histogram
from motiontree.graph.build.tags import clip_tags
from motiontree.graph.build.takes import BuildTake, read_takes

__all__ = [
    "BUILD_DEFAULTS",
    "BuildConfig",
    "BuildTake",
    "Candidates",
    "ClipPlan",
    "EdgePlan",
    "GraphBuild",
    "blend_positions",
    "blend_positions_many",
    "build_from_takes",
    "build_warnings",
    "clip_tags",
    "contact_heights",
    "cut_takes",
    "find_candidates",
    "foot_joints",
    "foot_slide",
    "graph_of_spec",
    "read_takes",
    "spec_text",
    "summary_lines",
    "take_windows",
    "turn_histogram",
    "write_spec",
]
