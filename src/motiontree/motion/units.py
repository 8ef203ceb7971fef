"""File units to metres, standing height, and resampling to another frame rate.

Glossary:
- ``scale``: metres per file unit; ``motion.scaled(scale)`` gives a motion in metres.
- Up axis: +Y. Every BVH in the test data is +Y up (CMU conversions, the SNU retargets, Bandai
  Namco), so nothing here turns Z-up files upright.
- Joint extent of a frame: highest joint y minus lowest joint y, End Sites included, in file
  units. The upright extent of a motion is a high percentile of it over the frames, so that
  the body's most stretched frames count and a stray frame (arms flung up) does not.
- Standing height: an estimate of the performer's stature in metres, the upright extent plus
  the flesh beyond the joint centres that clips add (``clip.BodyMargins``: skull, soles).
  Joint centres stop short of the crown: the head End Site of the CMU skeletons sits about a
  hand below it.
- Known units: metres, centimetres, millimetres, inches, and the CMU ASF unit (1/0.45 inch,
  about 5.64 cm) kept by the CMU BVH conversions. The guess is the unit giving a standing
  height nearest a typical adult's (log distance), so it assumes an adult performer.
- Resampling: frame ``k`` of the result is at time ``k / fps``; rotations are slerped and
  translations interpolated linearly between the two source frames around that time.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from motiontree.motion.clip import DEFAULT_MARGINS, BodyMargins
from motiontree.motion.quat import quat_slerp
from motiontree.motion.skeleton import Motion


@dataclass(frozen=True)
class UnitsConfig:
    """Defaults of unit detection."""

    typical_height_m: float = 1.70
    upright_percentile: float = 90.0
    known_units: tuple[tuple[str, float], ...] = (
        ("m", 1.0),
        ("cm", 0.01),
        ("mm", 0.001),
        ("inch", 0.0254),
        ("cmu", 0.0254 / 0.45),
    )
    margins: BodyMargins = DEFAULT_MARGINS


DEFAULT_UNITS = UnitsConfig()


@dataclass(frozen=True)
class UnitsGuess:
    """The unit a motion seems to be in, its scale to metres and the height it implies."""

    name: str
    scale: float  # metres per file unit
    height_m: float


def upright_extent(motion: Motion, config: UnitsConfig = DEFAULT_UNITS) -> float:
    """The motion's upright joint extent in file units (see the glossary).

    Raises ``ValueError`` for a motion without frames.
    """
    if motion.n_frames == 0:
        raise ValueError("a motion without frames has no height")
    y = motion.world_positions()[..., 1]
    extent = y.max(axis=1) - y.min(axis=1)
    return float(np.percentile(extent, config.upright_percentile))


def _height_m(extent: float, scale: float, config: UnitsConfig) -> float:
    return extent * scale + config.margins.top_m + config.margins.bottom_m


def detect_units(motion: Motion, config: UnitsConfig = DEFAULT_UNITS) -> UnitsGuess:
    """The known unit that makes the performer's standing height most typical."""
    extent = upright_extent(motion, config)
    if extent <= 0.0:
        raise ValueError("the motion has no vertical extent to measure")
    target = np.log(config.typical_height_m)
    name, scale = min(
        config.known_units, key=lambda u: abs(np.log(_height_m(extent, u[1], config)) - target)
    )
    return UnitsGuess(name=name, scale=scale, height_m=_height_m(extent, scale, config))


def detect_scale(motion: Motion, config: UnitsConfig = DEFAULT_UNITS) -> float:
    """Metres per file unit, from the standing height (see ``detect_units``)."""
    return detect_units(motion, config).scale


def standing_height_m(
    motion: Motion, scale: float | None = None, config: UnitsConfig = DEFAULT_UNITS
) -> float:
    """Estimated stature in metres; ``scale`` (metres per file unit) is detected if not given."""
    if scale is None:
        return detect_units(motion, config).height_m
    return _height_m(upright_extent(motion, config), scale, config)


def to_metres(motion: Motion, scale: float | None = None) -> Motion:
    """The motion with all lengths in metres; ``scale`` is detected if not given."""
    if scale is None:
        scale = detect_scale(motion)
    if not scale > 0.0:
        raise ValueError(f"scale must be positive, got {scale}")
    return motion.scaled(scale)


def resample(motion: Motion, fps: float = 30.0) -> Motion:
    """The motion at ``fps`` frames per second, keeping its duration to within half a frame
    (a take of frames keeps at least one).

    Result frame ``k`` is source time ``k / fps``; times past the last source frame (when
    upsampling) hold the last frame. Source frames that fall exactly on a result frame are
    copied unchanged. Raises ``ValueError`` for a frame rate that is not positive.
    """
    if not (np.isfinite(fps) and fps > 0.0):
        raise ValueError(f"fps must be positive, got {fps}")
    n_src = motion.n_frames
    if n_src == 0:
        return replace(motion, fps=float(fps))
    n_out = max(1, int(round(n_src * fps / motion.fps)))
    src = np.arange(n_out) * (motion.fps / fps)
    # 120 -> 30 fps hits source frames exactly; keep them exact despite rounding.
    near = np.round(src)
    src = np.where(np.abs(src - near) < 1e-9, near, src)
    src = np.clip(src, 0.0, n_src - 1)
    if n_src == 1:
        rot = np.repeat(motion.rotations[:1], n_out, axis=0)
        trans = np.repeat(motion.translations[:1], n_out, axis=0)
        return replace(motion, fps=float(fps), rotations=rot, translations=trans)
    i0 = np.minimum(np.floor(src).astype(np.int64), n_src - 2)
    w = src - i0  # (n_out,) in [0, 1]
    r0, r1 = motion.rotations[i0], motion.rotations[i0 + 1]
    rot = quat_slerp(r0, r1, w[:, None])
    t0, t1 = motion.translations[i0], motion.translations[i0 + 1]
    trans = t0 + w[:, None, None] * (t1 - t0)
    at0, at1 = w == 0.0, w == 1.0
    rot[at0], trans[at0] = r0[at0], t0[at0]
    rot[at1], trans[at1] = r1[at1], t1[at1]
    return replace(motion, fps=float(fps), rotations=rot, translations=trans)
