"""The camera rig: which designer camera is active, and camera-space commands in world terms.

Glossary:
- A camera covers a ground region ``(minx, minz, maxx, maxz)`` in metres. Its yaw is the
  heading (radians, 0 toward +Z, positive toward +X) of its view direction projected on the
  ground; a camera looking straight down has yaw 0 (the top of the screen is +Z).
- Camera space: ``x`` right on the screen, ``y`` up on the screen = forward on the ground.
  For a camera of yaw ``h`` (right-handed, +Y up) forward is ``(sin h, cos h)`` and screen
  right is ``(-cos h, sin h)`` in world ``(x, z)``: a camera looking along +Z sees +X on the
  left of the screen.
- Hysteresis: the active camera stays active while the avatar is inside its region grown by
  ``hysteresis_m``; only then does the rig switch to the camera whose region the avatar is
  deepest inside.
- Held-key rule: a command stays in the frame of the camera that was active when it was first
  given, for as long as the same direction stays held. A camera switch while "up" is held
  therefore does not turn the avatar; releasing or changing the key picks up the new camera.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np


class CameraLike(Protocol):
    """What the rig reads from a scene camera (``motiontree.scene.Camera`` has it)."""

    @property
    def name(self) -> str: ...

    @property
    def position(self) -> np.ndarray:
        """(3,) float64, metres."""
        ...

    @property
    def target(self) -> np.ndarray:
        """(3,) float64, metres."""
        ...

    @property
    def region(self) -> np.ndarray:
        """(4,) float64 (minx, minz, maxx, maxz), metres."""
        ...


def camera_yaw(position: np.ndarray, target: np.ndarray) -> float:
    """Heading of the view from ``position (3,)`` to ``target (3,)`` projected on the ground.

    Returns 0 (screen top = +Z) when the view is vertical.
    """
    dx = float(target[0] - position[0])
    dz = float(target[2] - position[2])
    if math.hypot(dx, dz) < 1e-9:
        return 0.0
    return math.atan2(dx, dz)


def camera_to_world(command: np.ndarray, yaw: float) -> np.ndarray:
    """World ground vector ``(2,)`` ``(x, z)`` of camera-space ``command (2,)`` for ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    cx, cy = float(command[0]), float(command[1])
    return np.array([-cx * c + cy * s, cx * s + cy * c], dtype=np.float64)


def world_to_camera(vec: np.ndarray, yaw: float) -> np.ndarray:
    """Camera-space vector ``(2,)`` of world ground vector ``vec (2,)`` ``(x, z)`` (inverse)."""
    c, s = math.cos(yaw), math.sin(yaw)
    x, z = float(vec[0]), float(vec[1])
    return np.array([-x * c + z * s, x * s + z * c], dtype=np.float64)


def region_depth(regions: np.ndarray, x: float, z: float) -> np.ndarray:
    """How deep ``(x, z)`` lies inside each region ``(N, 4)``, metres; negative outside.

    Inside it is the distance to the nearest border; outside it is minus the distance to the
    region (so the nearest region has the largest value).
    """
    dx_in = np.minimum(x - regions[:, 0], regions[:, 2] - x)
    dz_in = np.minimum(z - regions[:, 1], regions[:, 3] - z)
    inside = np.minimum(dx_in, dz_in)
    ox = np.maximum(0.0, -dx_in)
    oz = np.maximum(0.0, -dz_in)
    outside = -np.hypot(ox, oz)
    return np.where((dx_in >= 0) & (dz_in >= 0), inside, outside)


class CameraRig:
    """Active-camera choice with hysteresis and the held-key rule (see the module glossary).

    ``names (N,)``, ``yaws (N,)`` radians and ``regions (N, 4)`` metres. With no cameras at all
    the rig has one virtual camera called ``default`` looking toward +Z and covering everything.
    """

    def __init__(
        self,
        names: Sequence[str],
        yaws: Sequence[float],
        regions: np.ndarray,
        hysteresis_m: float = 0.75,
        held_key_tolerance_rad: float = math.radians(10.0),
    ) -> None:
        if len(names) == 0:
            names, yaws = ["default"], [0.0]
            regions = np.array([[-math.inf, -math.inf, math.inf, math.inf]])
        self.names = tuple(names)
        self.yaws = np.asarray(yaws, dtype=np.float64).reshape(-1)
        self.regions = np.asarray(regions, dtype=np.float64).reshape(-1, 4)
        if not (len(self.names) == len(self.yaws) == len(self.regions)):
            raise ValueError("camera names, yaws and regions must have the same length")
        self.hysteresis_m = float(hysteresis_m)
        self.tolerance_rad = float(held_key_tolerance_rad)
        self.active = 0
        self._held_dir: np.ndarray | None = None  # (2,) unit camera-space direction
        self._held_yaw = 0.0
        self._held_camera = 0

    @classmethod
    def from_cameras(
        cls,
        cameras: Sequence[CameraLike],
        hysteresis_m: float = 0.75,
        held_key_tolerance_rad: float = math.radians(10.0),
    ) -> CameraRig:
        """A rig over scene cameras (``name``, ``position``, ``target``, ``region``)."""
        names = [c.name for c in cameras]
        yaws = [camera_yaw(np.asarray(c.position), np.asarray(c.target)) for c in cameras]
        regions = np.array([np.asarray(c.region, dtype=np.float64) for c in cameras])
        return cls(names, yaws, regions.reshape(-1, 4), hysteresis_m, held_key_tolerance_rad)

    @property
    def n_cameras(self) -> int:
        return len(self.names)

    @property
    def active_name(self) -> str:
        return self.names[self.active]

    @property
    def active_yaw(self) -> float:
        return float(self.yaws[self.active])

    @property
    def held_camera(self) -> int | None:
        """Camera whose frame the held command is in, or None when nothing is held."""
        return None if self._held_dir is None else self._held_camera

    def best_camera(self, x: float, z: float) -> int:
        """The camera whose region ``(x, z)`` is deepest inside (nearest, if in none)."""
        return int(np.argmax(region_depth(self.regions, x, z)))

    def reset(self, x: float, z: float) -> None:
        """Pick the camera for an avatar placed at ``(x, z)`` and forget any held command."""
        self.active = self.best_camera(x, z)
        self._held_dir = None

    def update(self, x: float, z: float) -> bool:
        """Follow the avatar at ``(x, z)``; True when the active camera changed."""
        r = self.regions[self.active]
        # region_depth of the one active region, on scalars (every avatar, every frame).
        dx_in = np.minimum(x - r[0], r[2] - x)
        dz_in = np.minimum(z - r[1], r[3] - z)
        if dx_in >= 0 and dz_in >= 0:
            depth = np.minimum(dx_in, dz_in)
        else:
            depth = -np.hypot(np.maximum(0.0, -dx_in), np.maximum(0.0, -dz_in))
        if depth >= -self.hysteresis_m:
            return False
        best = self.best_camera(x, z)
        changed = best != self.active
        self.active = best
        return changed

    def select(self, index: int) -> None:
        """Make camera ``index`` active (a manual switch); the held-key rule still applies."""
        if not 0 <= index < self.n_cameras:
            raise IndexError(f"no camera {index}; the rig has {self.n_cameras}")
        self.active = index

    def command_to_world(self, command: np.ndarray) -> np.ndarray:
        """World direction ``(2,)`` for camera-space ``command (2,)`` under the held-key rule.

        A zero command releases the held key and returns zeros. A command within the tolerance
        of the previous frame's keeps the frame of the camera it was first given in; any other
        command is taken in the active camera's frame and starts a new hold.
        """
        cx, cy = float(command[0]), float(command[1])
        n = math.hypot(cx, cy)
        if n == 0.0 or not math.isfinite(n):
            self._held_dir = None
            return np.zeros(2, dtype=np.float64)
        d = np.array([cx / n, cy / n])
        held = self._held_dir
        if held is None or float(d @ held) < math.cos(self.tolerance_rad):
            self._held_yaw = self.active_yaw
            self._held_camera = self.active
        # Follow the stick's slow drift, so a held stick keeps its frame until it jumps or rests.
        self._held_dir = d
        return camera_to_world(np.array([cx, cy]), self._held_yaw)
