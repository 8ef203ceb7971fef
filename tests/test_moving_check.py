"""The independent check of crowd trajectories (motiontree.scene.timed.crowd_collisions):
hand-made crossings and a brute-force loop over every row, box and pair."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from motiontree.scene.moving import NO_MOVING, MovingBoxes, moving_boxes_at
from motiontree.scene.timed import crowd_collisions
from strategies import moving_paths

FPS = 8.0  # frame times k / 8 s are exact, so touching in time and space is exact


def _trajectory(centres: np.ndarray, frames: np.ndarray | None = None,
                half: tuple[float, float, float] = (0.25, 0.875, 0.25)) -> dict[str, np.ndarray]:
    """Trajectory columns for an avatar box of half-size ``half`` centred at ``centres
    (N, 3)``; frame ``k`` at ``t = k / FPS``."""
    c = np.asarray(centres, dtype=np.float64)
    f = np.arange(len(c)) if frames is None else np.asarray(frames)
    h = np.array(half)
    out = {"frame": f, "t": f / FPS}
    for i, a in enumerate("xyz"):
        out[f"aabb_min_{a}"] = c[:, i] - h[i]
        out[f"aabb_max_{a}"] = c[:, i] + h[i]
    return out


def test_a_box_crossing_the_path_hits_the_frames_when_it_is_there():
    """An avatar standing at the origin is hit while a 1 m cart sliding along x at 1 m/s covers
    it: the cart's x range [t - 3, t - 2] meets (-0.25, 0.25) for 1.75 < t < 3.25 (open
    overlap: the frames at exactly 1.75 s and 3.25 s touch and are free)."""
    n = 40
    avatar = _trajectory(np.tile([0.0, 0.875, 0.0], (n, 1)))
    cart = MovingBoxes.from_paths([((1.0, 1.0, 1.0), [0.0, 16.0],
                                    [(-3.0, 0.0, -0.5), (13.0, 0.0, -0.5)], "loop")])
    got = crowd_collisions([avatar], cart)
    t = avatar["t"]
    want = (t > 1.75) & (t < 3.25)
    np.testing.assert_array_equal(got.moving[0], want)
    assert got.n_moving == 11 and got.n_avatars == 0


def test_two_avatars_crossing_collide_only_when_their_boxes_meet():
    """Two avatars walking toward each other along x meet in the middle; frames with a gap are
    free, touching (at x = -0.25 and 0.25) is free, overlapping frames count for both."""
    x = (np.arange(49) - 24) / 8.0  # 1/8 m per frame, through 0
    a = _trajectory(np.column_stack((x, np.full(49, 0.875), np.zeros(49))))
    b = _trajectory(np.column_stack((-x, np.full(49, 0.875), np.zeros(49))))
    got = crowd_collisions([a, b])
    want = np.abs(x) < 0.25
    np.testing.assert_array_equal(got.avatars[0], want)
    np.testing.assert_array_equal(got.avatars[1], want)
    assert got.n_avatars == 6 and got.n_moving == 0
    # The same walk 1 m apart in z never collides.
    c = _trajectory(np.column_stack((-x, np.full(49, 0.875), np.ones(49))))
    assert crowd_collisions([a, c]).n_avatars == 0


def test_avatars_are_compared_at_the_same_frame_number():
    """Rows pair up by their ``frame`` column, not by row index: an avatar that joins later is
    compared with the frames it shares."""
    still = _trajectory(np.zeros((10, 3)))
    late = _trajectory(np.zeros((4, 3)) + [5.0, 0.0, 0.0], frames=np.arange(6, 10))
    late["aabb_min_x"][2] = 0.0  # frame 8 reaches over the first avatar
    got = crowd_collisions([still, late], NO_MOVING)
    assert np.flatnonzero(got.avatars[0]).tolist() == [8]
    assert np.flatnonzero(got.avatars[1]).tolist() == [2]


def _brute(trajectories, moving):
    hit_m, hit_a = [], []
    for tr in trajectories:
        rows = len(tr["frame"])
        hm = np.zeros(rows, dtype=bool)
        for r in range(rows):
            lo = [tr[f"aabb_min_{ax}"][r] for ax in "xyz"]
            hi = [tr[f"aabb_max_{ax}"][r] for ax in "xyz"]
            for box in moving_boxes_at(moving, float(tr["t"][r])):
                if all(lo[k] < box[k + 3] and box[k] < hi[k] for k in range(3)):
                    hm[r] = True
        hit_m.append(hm)
        hit_a.append(np.zeros(rows, dtype=bool))
    for i, a in enumerate(trajectories):
        for j, b in enumerate(trajectories):
            if i == j:
                continue
            for r in range(len(a["frame"])):
                for q in range(len(b["frame"])):
                    if a["frame"][r] != b["frame"][q]:
                        continue
                    if all(a[f"aabb_min_{ax}"][r] < b[f"aabb_max_{ax}"][q]
                           and b[f"aabb_min_{ax}"][q] < a[f"aabb_max_{ax}"][r] for ax in "xyz"):
                        hit_a[i][r] = True
    return hit_m, hit_a


@st.composite
def crowds(draw: st.DrawFn, max_avatars: int = 4, max_rows: int = 12):
    """Avatars' trajectories on a 1/8 m lattice (touching happens), each a run of frames with
    its own first frame, random steps of an avatar-sized box near the origin."""
    out = []
    q = st.integers(-24, 24).map(lambda v: v / 8)
    for _ in range(draw(st.integers(1, max_avatars))):
        n = draw(st.integers(1, max_rows))
        first = draw(st.integers(0, 5))
        centres = np.array([(draw(q), 0.875, draw(q)) for _ in range(n)])
        out.append(_trajectory(centres, frames=np.arange(first, first + n),
                               half=(0.25, 0.875, draw(st.sampled_from([0.25, 0.5])))))
    return out


@given(crowds(), moving_paths(half_extent_m=3.0))
def test_check_matches_a_brute_force_loop(trajectories, moving):
    """Every row's moving and avatar hits are what a plain loop over rows, boxes and pairs
    finds."""
    got = crowd_collisions(trajectories, moving)
    want_m, want_a = _brute(trajectories, moving)
    for g, w in zip(got.moving, want_m, strict=True):
        np.testing.assert_array_equal(g, w)
    for g, w in zip(got.avatars, want_a, strict=True):
        np.testing.assert_array_equal(g, w)
