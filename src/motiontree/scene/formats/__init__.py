"""Scene files (see ``grid``)."""

from motiontree.scene.formats.grid import *  # noqa: F403
