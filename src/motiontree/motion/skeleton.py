"""Skeletal motion as arrays: the ``Motion`` type and forward kinematics.

Glossary:
- ``J`` joints in parent-before-child order; ``parents[j] < j`` and the root has parent -1.
  BVH End Sites are joints too (no channels, ``is_end_site`` True) so that positions of
  hands, feet and head tips exist and a file writes back the way it was read.
- ``F`` frames at ``fps`` frames per second.
- ``rotations``: ``(F, J, 4)`` float64 local unit quaternions (w, x, y, z), see ``quat``.
- ``translations``: ``(F, J, 3)`` float64 local translations in the file's own units: the
  joint's offset, or the values of its position channels where it has them.
- Axes are the file's own; motiontree's clips are +Y up (see ARCHITECTURE.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from motiontree.motion.quat import quat_mul, quat_rotate


@dataclass(frozen=True, eq=False)
class Motion:
    """A skeleton and its animation, all per-frame data as arrays."""

    joint_names: list[str]
    parents: np.ndarray  # (J,) int64, -1 for the root
    offsets: np.ndarray  # (J, 3) float64, file units
    channels: list[tuple[str, ...]]  # per joint, BVH channel names in file order
    fps: float
    rotations: np.ndarray  # (F, J, 4) float64
    translations: np.ndarray  # (F, J, 3) float64, file units
    is_end_site: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # (J,)
    name: str = ""

    def __post_init__(self) -> None:
        if self.is_end_site.shape != (len(self.joint_names),):
            object.__setattr__(self, "is_end_site", np.zeros(len(self.joint_names), dtype=bool))

    @property
    def n_frames(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def duration_s(self) -> float:
        return self.n_frames / self.fps

    def joint_index(self, name: str) -> int:
        """Index of the joint called ``name``; ``KeyError`` if there is none."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def world_positions(self) -> np.ndarray:
        """Joint positions ``(F, J, 3)`` float64 in the file's own units and axes."""
        return forward_kinematics(self.parents, self.rotations, self.translations)[0]

    def world_rotations(self) -> np.ndarray:
        """Global joint rotations ``(F, J, 4)``."""
        return forward_kinematics(self.parents, self.rotations, self.translations)[1]

    def frames(self, start: int, stop: int) -> Motion:
        """The frames ``[start, stop)`` as a new motion (arrays are views where possible)."""
        return replace(
            self, rotations=self.rotations[start:stop], translations=self.translations[start:stop]
        )

    def scaled(self, factor: float) -> Motion:
        """The same motion with every length times ``factor`` (e.g. centimetres to metres)."""
        return replace(self, offsets=self.offsets * factor, translations=self.translations * factor)


def forward_kinematics(
    parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions ``(F, J, 3)`` and rotations ``(F, J, 4)`` from local ones.

    ``parents`` must list every parent before its children. Vectorised over frames; one
    numpy step per joint.
    """
    n_frames, n_joints = rotations.shape[:2]
    pos = np.empty((n_frames, n_joints, 3), dtype=np.float64)
    rot = np.empty((n_frames, n_joints, 4), dtype=np.float64)
    for j in range(n_joints):
        p = int(parents[j])
        if p < 0:
            pos[:, j] = translations[:, j]
            rot[:, j] = rotations[:, j]
        else:
            pos[:, j] = pos[:, p] + quat_rotate(rot[:, p], translations[:, j])
            rot[:, j] = quat_mul(rot[:, p], rotations[:, j])
    return pos, rot
