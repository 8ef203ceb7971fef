"""Units and resampling: scale detection on the real files, physical checks, slerp resampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiontree.motion import (
    DEFAULT_UNITS,
    Motion,
    detect_scale,
    detect_units,
    read_bvh,
    resample,
    standing_height_m,
    to_metres,
)
from motiontree.motion.quat import quat_slerp
from strategies import bvh_motions

CMU_ASF_UNIT_M = 0.0254 / 0.45


@pytest.fixture(scope="module")
def motions(shared_data: Path) -> dict[str, Motion]:
    paths = sorted((shared_data / "cmu_bvh").glob("*.bvh"))
    assert paths, "the shared data should hold the CMU BVH files"
    return {p.name: read_bvh(p, drop_tpose=True) for p in paths}


def documented_units(name: str) -> str:
    """The unit SOURCES.md gives for each conversion (cgspeed keeps the ASF unit)."""
    return "cmu" if "cgspeed" in name else "cm"


def test_every_file_has_a_plausible_height(motions: dict[str, Motion]) -> None:
    """Each file's guessed unit is its documented one and gives an adult height of 1.5-2.0 m."""
    for name, m in motions.items():
        guess = detect_units(m)
        assert guess.name == documented_units(name), name
        assert guess.scale == (CMU_ASF_UNIT_M if guess.name == "cmu" else 0.01)
        assert 1.5 <= guess.height_m <= 2.0, (name, guess)
        assert standing_height_m(m) == pytest.approx(guess.height_m)
        assert standing_height_m(m, scale=guess.scale) == pytest.approx(guess.height_m)


def test_cmu_unit_agrees_with_gravity(motions: dict[str, Motion]) -> None:
    """In the playground jumps, the root falls at g during flight: with the detected scale and
    the 120 fps header the fitted acceleration is 9.81 m/s^2 to within 10 %."""
    m = to_metres(motions["01_01_playground_jumps_turn_around_cgspeed_mb.bvh"])
    p = m.world_positions()
    feet = [m.joint_index(n) for n in ("LeftToeBase_End", "RightToeBase_End")]
    feet_y = p[:, feet, 1].min(axis=1)
    airborne = feet_y > np.percentile(feet_y, 5) + 0.08  # both feet 8 cm off the ground
    t = np.arange(m.n_frames) / m.fps
    accels = []
    start = None
    for i, up in enumerate(np.append(airborne, False)):
        if up and start is None:
            start = i
        elif not up and start is not None:
            if i - start >= 20:  # a flight of at least 1/6 s; trim take-off and landing
                a, b = start + 3, i - 3
                accels.append(2.0 * np.polyfit(t[a:b], p[a:b, 0, 1], 2)[0])
            start = None
    assert len(accels) >= 5, "the take has several forward jumps"
    assert np.median(accels) == pytest.approx(-9.81, rel=0.10)


def test_same_trial_same_speed_in_two_conversions(motions: dict[str, Motion]) -> None:
    """CMU trial 16_15 walks at the same speed in the IMUSim (120 fps) and SNU (30 fps) files
    once both are in metres: units and frame rates of the two agree."""
    speeds = []
    for name in ("16_15_walk_imusim.bvh", "16_15_walk_snu30.bvh"):
        m = to_metres(motions[name])
        root = m.translations[:, 0, [0, 2]]
        speeds.append(np.linalg.norm(root[-1] - root[0]) / ((m.n_frames - 1) / m.fps))
    assert 0.8 < speeds[0] < 1.8
    assert speeds[1] == pytest.approx(speeds[0], rel=0.15)


def test_to_metres_scales_lengths_only(motions: dict[str, Motion]) -> None:
    """``to_metres`` multiplies offsets, translations and positions by the scale, nothing else."""
    m = motions["16_15_walk_snu30.bvh"]
    metres = to_metres(m)
    assert detect_scale(m) == 0.01
    assert np.allclose(metres.world_positions(), 0.01 * m.world_positions())
    assert np.array_equal(metres.rotations, m.rotations)
    assert np.allclose(to_metres(m, scale=0.5).offsets, 0.5 * m.offsets)
    with pytest.raises(ValueError):
        to_metres(m, scale=0.0)


@settings(max_examples=40)
@given(
    unit=st.sampled_from(DEFAULT_UNITS.known_units),
    name=st.sampled_from(
        ["16_15_walk_imusim.bvh", "dataset-1_walk-back_normal_001.bvh", "16_35_run_jog_snu30.bvh"]
    ),
)
def test_detection_follows_rescaling(motions: dict[str, Motion], unit, name: str) -> None:
    """A take rescaled into any known unit is detected in that unit, at the same height."""
    label, scale = unit
    metres = to_metres(motions[name])
    rescaled = metres.scaled(1.0 / scale)
    guess = detect_units(rescaled)
    assert guess.name == label
    assert guess.height_m == pytest.approx(standing_height_m(metres, scale=1.0))


def test_empty_motion_has_no_height(motions: dict[str, Motion]) -> None:
    """Height detection needs frames; an empty take is a ValueError, not a crash."""
    with pytest.raises(ValueError):
        detect_units(motions["16_35_run_jog_snu30.bvh"].frames(0, 0))


# -------------------------------------------------------------------------------- resampling


def test_resample_120_to_30_keeps_duration_and_shared_poses(motions: dict[str, Motion]) -> None:
    """Every 4th frame of a 120 fps take is kept exactly and the duration stays within half a
    new frame."""
    for name, m in motions.items():
        if m.fps != 120.0:
            continue
        r = resample(m, 30.0)
        assert r.fps == 30.0
        assert abs(r.duration_s - m.duration_s) <= 0.5 / 30.0 + 1e-12, name
        shared = np.arange(r.n_frames) * 4
        assert shared[-1] < m.n_frames
        assert np.array_equal(r.rotations, m.rotations[shared]), name
        assert np.array_equal(r.translations, m.translations[shared]), name
        assert np.allclose(r.world_positions(), m.world_positions()[shared])


def test_upsampling_slerps_between_frames(motions: dict[str, Motion]) -> None:
    """30 -> 120 fps keeps the source frames and puts slerp/lerp midpoints between them."""
    m = motions["16_15_walk_snu30.bvh"]
    r = resample(m, 120.0)
    k = np.arange(m.n_frames - 1)
    assert np.array_equal(r.rotations[4 * k], m.rotations[k])
    mid = quat_slerp(m.rotations[k], m.rotations[k + 1], 0.5)
    assert np.allclose(r.rotations[4 * k + 2], mid, atol=1e-12)
    lerp = 0.25 * m.translations[k] + 0.75 * m.translations[k + 1]
    assert np.allclose(r.translations[4 * k + 3], lerp)
    assert np.array_equal(r.rotations[-1], m.rotations[-1])  # past the end: the last frame


def test_resample_same_rate_is_identity(motions: dict[str, Motion]) -> None:
    """Resampling to the take's own rate changes nothing."""
    m = motions["131_01_start_walk_stop_cgspeed_max.bvh"]
    r = resample(m, m.fps)
    assert np.array_equal(r.rotations, m.rotations)
    assert np.array_equal(r.translations, m.translations)


@pytest.mark.parametrize("fps", [0.0, -30.0, float("nan"), float("inf")])
def test_resample_rejects_bad_rates(motions: dict[str, Motion], fps: float) -> None:
    """A frame rate must be a positive number."""
    with pytest.raises(ValueError):
        resample(motions["16_35_run_jog_snu30.bvh"], fps)


@settings(max_examples=60)
@given(m=bvh_motions(max_frames=12), fps=st.floats(1.0, 240.0))
def test_resample_invariants(m: Motion, fps: float) -> None:
    """Any resampling keeps the skeleton, unit rotations, translations within the source range
    and the duration within half a new frame (at least one frame is always kept)."""
    r = resample(m, fps)
    assert r.joint_names == m.joint_names and r.fps == fps
    if m.n_frames == 0:
        assert r.n_frames == 0
        return
    if m.duration_s >= 0.5 / fps:  # else the one frame kept is longer than the take
        assert abs(r.duration_s - m.duration_s) <= 0.5 / fps + 1e-9
    else:
        assert r.n_frames == 1
    assert np.allclose(np.linalg.norm(r.rotations, axis=-1), 1.0)
    lo, hi = m.translations.min(axis=0), m.translations.max(axis=0)
    assert np.all(r.translations >= lo - 1e-9) and np.all(r.translations <= hi + 1e-9)
    assert np.array_equal(r.rotations[0], m.rotations[0])
