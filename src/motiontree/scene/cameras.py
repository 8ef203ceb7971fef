"""Automatic placement of designer cameras over ground regions.

Glossary:
- Axes: +Y up, ground y = 0, metres. A heading of 0 looks toward +Z, positive toward +X.
- Region: a ground rectangle ``(minx, minz, maxx, maxz)`` one camera covers.
- View heading: the ground direction the camera looks along, ``(sin h, cos h)`` in (x, z).
- A camera stands behind its region (against the view direction) and above it, aimed at the
  region's centre on the ground and pitched down by ``camera_pitch_deg``. It is placed high
  and far enough back to stand behind the region's near edge, and its vertical field of view
  is widened until the whole region, up to a standing person's height, fits a window of
  ``camera_aspect``. Which camera is active at a moment is the control layer's business.
"""

from __future__ import annotations

import math

import numpy as np

from motiontree.scene.model import DEFAULTS, Camera, SceneDefaults

# How far behind the region's near edge the camera stands at least, metres.
_BEHIND_EDGE_M = 1.0


def camera_for_region(
    name: str,
    region: tuple[float, float, float, float] | np.ndarray,
    view_heading_rad: float | None = None,
    defaults: SceneDefaults = DEFAULTS,
) -> Camera:
    """A camera looking over ``region`` along ``view_heading_rad`` from behind and above.

    ``view_heading_rad`` defaults to ``defaults.camera_view_heading_deg`` (toward +Z).
    """
    if view_heading_rad is None:
        view_heading_rad = math.radians(defaults.camera_view_heading_deg)
    r = np.asarray(region, dtype=np.float64)
    cx, cz = 0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3])
    fwd = np.array([math.sin(view_heading_rad), math.cos(view_heading_rad)])
    corners = np.array([[r[0], r[1]], [r[2], r[1]], [r[0], r[3]], [r[2], r[3]]]) - (cx, cz)
    half_depth = float(np.max(corners @ fwd))
    tan_pitch = math.tan(math.radians(defaults.camera_pitch_deg))
    height = max(defaults.camera_height_m, (half_depth + _BEHIND_EDGE_M) * tan_pitch)
    back = height / tan_pitch
    position = np.array([cx - fwd[0] * back, height, cz - fwd[1] * back])
    target = np.array([cx, 0.0, cz])
    return Camera(name, position, target, fov_to_cover(position, target, r, defaults), r)


def fov_to_cover(position: np.ndarray, target: np.ndarray, region: np.ndarray,
                  defaults: SceneDefaults) -> float:
    """Vertical field of view (degrees) showing the region's corners at ground and head height.

    ``position``, ``target``: ``(3,)`` float64 metres; ``region``: ``(4,)`` float64 metres.
    """
    f = target - position
    f /= np.linalg.norm(f)
    right = np.cross(f, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    pts = np.array([[x, y, z] for x in (region[0], region[2]) for z in (region[1], region[3])
                    for y in (0.0, defaults.person_height_m)]) - position
    depth = pts @ f
    # A corner behind the camera cannot be shown; the widest lens is the best there is.
    if np.any(depth <= 1e-6):
        return defaults.camera_fov_range_deg[1]
    need = max(float(np.max(np.abs(pts @ up) / depth)),
               float(np.max(np.abs(pts @ right) / depth)) / defaults.camera_aspect)
    fov = math.degrees(2.0 * math.atan(need)) + defaults.camera_fov_margin_deg
    lo, hi = defaults.camera_fov_range_deg
    return float(min(max(fov, lo), hi))


def tile_regions(bounds: tuple[float, float, float, float] | np.ndarray,
                 max_side_m: float = DEFAULTS.camera_region_max_m) -> np.ndarray:
    """Split the floor into equal regions no longer than ``max_side_m``: ``(N, 4)`` float64.

    Regions are listed row by row (z, then x); neighbours share their borders exactly.
    """
    b = np.asarray(bounds, dtype=np.float64)
    nx = max(1, math.ceil((b[2] - b[0]) / max_side_m - 1e-9))
    nz = max(1, math.ceil((b[3] - b[1]) / max_side_m - 1e-9))
    xs = np.linspace(b[0], b[2], nx + 1)
    zs = np.linspace(b[1], b[3], nz + 1)
    return np.array([[xs[i], zs[j], xs[i + 1], zs[j + 1]] for j in range(nz) for i in range(nx)])


def auto_cameras(bounds: tuple[float, float, float, float] | np.ndarray,
                 defaults: SceneDefaults = DEFAULTS) -> tuple[Camera, ...]:
    """One camera per floor tile (see ``tile_regions``), all looking the same world direction.

    Names are ``cam_<row>_<col>`` with row along z and col along x.
    """
    b = np.asarray(bounds, dtype=np.float64)
    regions = tile_regions(b, defaults.camera_region_max_m)
    nx = max(1, math.ceil((b[2] - b[0]) / defaults.camera_region_max_m - 1e-9))
    # The tiles are equal, so one placement shifted to each tile's centre serves them all.
    first = camera_for_region("", regions[0], defaults=defaults)
    centres = 0.5 * (regions[:, :2] + regions[:, 2:])
    out = []
    for k, (reg, c) in enumerate(zip(regions, centres, strict=True)):
        shift = np.array([c[0] - centres[0, 0], 0.0, c[1] - centres[0, 1]])
        out.append(Camera(f"cam_{k // nx}_{k % nx}", first.position + shift,
                          first.target + shift, first.fov_deg, reg))
    return tuple(out)
