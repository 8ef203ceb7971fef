"""Does look-ahead help? (see ``running``)."""

from motiontree.experiments.evaluate.running import *  # noqa: F403
