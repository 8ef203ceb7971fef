"""Crowds: many avatars, each with its own feasible motion tree, sharing one scene.

A control-layer package (it never imports panda3d or matplotlib). ``commitments`` states what
an avatar publishes and the rule that keeps avatars apart; ``scheduler`` how one frame's spare
time is shared; ``goals`` where avatars start and go (reachability, ``.scen`` problems);
``sim`` runs the crowd (``Crowd``). docs/CROWDS.md describes the model.
"""

from motiontree.crowd.commitments import Board, commitment_boxes, hold_meets_moving
from motiontree.crowd.config import CROWD_DEFAULTS, CrowdConfig
from motiontree.crowd.scheduler import FrameShares, split_tests, urgency_order
from motiontree.crowd.sim import Avatar, Crowd

__all__ = [
    "CROWD_DEFAULTS",
    "Avatar",
    "Board",
    "Crowd",
    "CrowdConfig",
    "FrameShares",
    "commitment_boxes",
    "hold_meets_moving",
    "split_tests",
    "urgency_order",
]
