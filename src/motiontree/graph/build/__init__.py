"""Build a motion graph from raw BVH takes (see ``assemble``)."""

from motiontree.graph.build.assemble import *  # noqa: F403
