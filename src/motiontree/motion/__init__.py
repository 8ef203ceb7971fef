"""Motion data: skeletons, BVH files, forward kinematics, clips and the built-in library."""

from motiontree.motion.clip import (
    DEFAULT_MARGINS,
    BodyMargins,
    Clip,
    ClipSet,
    clip_from_motion,
    pose_compose,
    to_world,
)
from motiontree.motion.skeleton import Motion, forward_kinematics

__all__ = [
    "DEFAULT_MARGINS",
    "BodyMargins",
    "Clip",
    "ClipSet",
    "Motion",
    "clip_from_motion",
    "forward_kinematics",
    "pose_compose",
    "to_world",
]
