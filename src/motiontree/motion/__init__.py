"""Motion data: skeletons, BVH files, forward kinematics, clips and the built-in library."""

from motiontree.motion.bvh import detect_tpose, format_bvh, parse_bvh, read_bvh, write_bvh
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
from motiontree.motion.units import (
    DEFAULT_UNITS,
    UnitsConfig,
    UnitsGuess,
    detect_scale,
    detect_units,
    resample,
    standing_height_m,
    to_metres,
)

__all__ = [
    "DEFAULT_MARGINS",
    "DEFAULT_UNITS",
    "BodyMargins",
    "Clip",
    "ClipSet",
    "Motion",
    "UnitsConfig",
    "UnitsGuess",
    "clip_from_motion",
    "detect_scale",
    "detect_tpose",
    "detect_units",
    "format_bvh",
    "forward_kinematics",
    "parse_bvh",
    "pose_compose",
    "read_bvh",
    "resample",
    "standing_height_m",
    "to_metres",
    "to_world",
    "write_bvh",
]
