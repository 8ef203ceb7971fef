"""Camera rig: command transform, region switching with hysteresis, the held-key rule."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from motiontree.control import (
    CameraRig,
    camera_to_world,
    camera_yaw,
    keys_to_command,
    world_to_camera,
)


def _cam(name, position, target, region):
    return SimpleNamespace(name=name, position=np.array(position, float),
                           target=np.array(target, float), region=np.array(region, float))


def two_rooms(hysteresis: float = 0.75) -> CameraRig:
    """West room x in [0, 10] seen looking +Z; east room x in [10, 20] seen looking +X."""
    west = _cam("west", (5, 6, -4), (5, 0, 5), (0, 0, 10, 10))
    east = _cam("east", (6, 6, 5), (15, 0, 5), (10, 0, 20, 10))
    return CameraRig.from_cameras([west, east], hysteresis_m=hysteresis)


def test_camera_space_to_world_follows_the_view_on_the_ground():
    """Up the screen is the view direction on the ground; right is its clockwise neighbour
    seen from above (right-handed, +Y up: a camera looking along +Z has +X on its left)."""
    assert math.isclose(camera_yaw(np.array([0, 5, -5.0]), np.array([0, 0, 0.0])), 0.0)
    assert np.allclose(camera_to_world(np.array([0, 1.0]), 0.0), [0, 1])
    assert np.allclose(camera_to_world(np.array([1.0, 0]), 0.0), [-1, 0])
    yaw_x = camera_yaw(np.array([0, 5, 0.0]), np.array([3, 0, 0.0]))
    assert math.isclose(yaw_x, math.pi / 2)
    assert np.allclose(camera_to_world(np.array([0, 1.0]), yaw_x), [1, 0])
    assert np.allclose(camera_to_world(np.array([1.0, 0]), yaw_x), [0, 1])
    # Straight down: the top of the screen is +Z.
    assert camera_yaw(np.array([2, 9, 2.0]), np.array([2, 0, 2.0])) == 0.0


@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi))
def test_world_to_camera_inverts_camera_to_world(x, y, yaw):
    """The two transforms are inverse rotations (lengths are kept)."""
    v = np.array([x, y])
    w = camera_to_world(v, yaw)
    assert np.allclose(world_to_camera(w, yaw), v, atol=1e-12)
    assert math.isclose(np.hypot(*w), np.hypot(*v), abs_tol=1e-12)


def test_switch_happens_past_the_region_border_with_hysteresis():
    """Walking east the view switches once x passes 10 + h; walking back, once x < 10 - h."""
    h = 0.75
    rig = two_rooms(h)
    rig.reset(2.0, 5.0)
    assert rig.active_name == "west"
    switched_at = []
    for x in np.arange(2.0, 18.0, 0.05):
        if rig.update(x, 5.0):
            switched_at.append((x, rig.active_name))
    assert len(switched_at) == 1
    x_sw, name = switched_at[0]
    assert name == "east" and 10 + h < x_sw <= 10 + h + 0.05 + 1e-9
    back = []
    for x in np.arange(18.0, 2.0, -0.05):
        if rig.update(x, 5.0):
            back.append((x, rig.active_name))
    assert len(back) == 1 and back[0][1] == "west" and 10 - h - 0.05 - 1e-9 <= back[0][0] < 10 - h


def test_no_flicker_when_pacing_along_a_border():
    """Going back and forth across the border within the hysteresis band never switches."""
    rig = two_rooms(0.75)
    rig.reset(9.0, 5.0)
    xs = 10 + 0.7 * np.sin(np.linspace(0, 20 * np.pi, 400))
    assert not any(rig.update(x, 5.0) for x in xs)
    assert rig.active_name == "west"


def test_reset_picks_the_region_the_avatar_is_deepest_in():
    """At start the camera is the one whose region holds the avatar; outside all, the nearest."""
    rig = two_rooms()
    rig.reset(17.0, 3.0)
    assert rig.active_name == "east"
    rig.reset(-3.0, 5.0)
    assert rig.active_name == "west"


def test_held_key_keeps_the_old_camera_frame_across_a_switch():
    """Holding "up" through a switch from a +Z camera to a +X camera keeps going +Z; letting go
    and pressing again (or another key) takes the new camera's frame."""
    rig = two_rooms()
    rig.reset(9.5, 5.0)
    up = keys_to_command(["up"])
    before = rig.command_to_world(up)
    assert np.allclose(before, [0, 1])
    for x in np.arange(9.5, 12.0, 0.1):
        rig.update(x, 5.0)
        held = rig.command_to_world(up)
        assert np.allclose(held, [0, 1])
    assert rig.active_name == "east"
    assert rig.held_camera == 0
    assert not rig.command_to_world(np.zeros(2)).any()
    assert np.allclose(rig.command_to_world(up), [1, 0])
    assert rig.held_camera == 1


def test_changing_the_key_takes_the_active_camera_frame():
    """A new key after a switch is read in the new camera's frame right away."""
    rig = two_rooms()
    rig.reset(9.5, 5.0)
    rig.command_to_world(keys_to_command(["up"]))
    rig.update(12.0, 5.0)
    assert rig.active_name == "east"
    # East camera looks along +X: its screen right is +Z... and "up+right" is +X+Z.
    w = rig.command_to_world(keys_to_command(["up", "right"]))
    assert np.allclose(w, np.array([1, 1]) / math.sqrt(2))


def test_a_drifting_stick_keeps_its_frame_until_it_jumps():
    """Small stick drift within the tolerance stays in the held frame; a jump re-reads it."""
    rig = two_rooms()
    rig.reset(9.5, 5.0)
    a = 0.0
    rig.command_to_world(np.array([math.sin(a), math.cos(a)]))
    rig.update(12.0, 5.0)
    for _ in range(20):
        a += math.radians(3)
        w = rig.command_to_world(np.array([math.sin(a), math.cos(a)]))
        assert np.allclose(w, camera_to_world(np.array([math.sin(a), math.cos(a)]), 0.0))
    a += math.radians(60)
    w = rig.command_to_world(np.array([math.sin(a), math.cos(a)]))
    assert np.allclose(w, camera_to_world(np.array([math.sin(a), math.cos(a)]), math.pi / 2))


def test_rig_without_cameras_has_one_default_view():
    """A scene without cameras still gets a camera: looking toward +Z, covering everything."""
    rig = CameraRig.from_cameras([])
    rig.reset(123.0, -45.0)
    assert rig.active_name == "default" and rig.active_yaw == 0.0
    assert not rig.update(-500.0, 800.0)
