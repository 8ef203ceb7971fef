"""Building motion graphs from BVH takes: pose distance, candidates, cuts, blends, pruning, the
spec written and the CLI; a graph built from real CMU takes walks the built-in maze."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motiontree.errors import InputError
from motiontree.graph import check_spec, graph_problems, load_graph
from motiontree.graph.build import (
    BUILD_DEFAULTS,
    BuildConfig,
    blend_positions,
    build_from_takes,
    clip_tags,
    find_candidates,
    read_takes,
    summary_lines,
    take_windows,
    turn_histogram,
    write_spec,
)
from motiontree.graph.posedist import (
    apply_ground_motion,
    distance_matrix,
    local_minima,
    window_distance_pair,
    window_features,
    window_weights,
)
from motiontree.motion import library, write_bvh
from motiontree.motion.quat import quat_about_axis, quat_mul
from motiontree.motion.skeleton import Motion
from strategies import ground_motions, window_clouds

WALKS = (
    "16_11_walk_veer_left_snu30.bvh",
    "16_13_walk_veer_right_snu30.bvh",
    "16_15_walk_snu30.bvh",
    "16_17_walk_90deg_left_turn_snu30.bvh",
    "16_19_walk_90deg_right_turn_snu30.bvh",
    "16_33_slow_walk_stop_snu30.bvh",
)


def _window(pos: np.ndarray, centre: int, k: int) -> np.ndarray:
    half = k // 2
    return pos[centre - half : centre - half + k].reshape(-1, 3)


# -- pose distance --------------------------------------------------------------------------


@settings(max_examples=60)
@given(window_clouds(), window_clouds(), st.integers(0, 3))
def test_distance_matrix_matches_explicit_alignment(a, b, seed):
    """Every entry of the all-pairs matrix equals the distance after explicitly aligning the
    two windows by the best rigid ground motion (the per-pair oracle)."""
    (pa, k), (pb, _) = a, b
    k = min(k, len(pb))
    jw = np.random.default_rng(seed).uniform(0.1, 1.0, pa.shape[1])
    pb = pb[:, : pa.shape[1]] if pb.shape[1] >= pa.shape[1] else np.resize(pb, pa.shape)
    w = window_weights(k, jw)
    fa, fb = window_features(pa, k, w), window_features(pb, k, w)
    d = distance_matrix(fa, fb)
    for r, i in enumerate(fa.frame):
        for c, j in enumerate(fb.frame):
            oracle = window_distance_pair(_window(pa, i, k), _window(pb, j, k), w)
            assert d[r, c] == pytest.approx(oracle, abs=1e-6)


@settings(max_examples=60)
@given(window_clouds(), ground_motions(), ground_motions())
def test_distance_is_zero_for_identical_windows_and_ignores_moving_takes(cloud, ma, mb):
    """A window is at distance 0 from itself, and moving or turning either take on the ground
    changes no distance."""
    pos, k = cloud
    w = window_weights(k, np.ones(pos.shape[1]))
    f = window_features(pos, k, w)
    base = distance_matrix(f)
    assert np.all(np.abs(np.diag(base)) < 1e-6)
    fa = window_features(apply_ground_motion(pos, *ma), k, w)
    fb = window_features(apply_ground_motion(pos, *mb), k, w)
    np.testing.assert_allclose(distance_matrix(fa, fb), base, atol=1e-6)


@settings(max_examples=40)
@given(window_clouds(max_frames=16), window_clouds(max_frames=16), st.integers(1, 3),
       st.integers(1, 4), st.booleans())
def test_local_minima_match_a_brute_force_search(a, b, radius, block_rows, same):
    """Local minima found block by block are exactly the cells no neighbour within ``radius``
    undercuts, below the threshold; for one take the near-diagonal band is left out."""
    (pa, k), (pb, _) = a, b
    if same:
        pb = pa
    else:
        pb = np.resize(pb, (len(pb), pa.shape[1], 3))
    k = min(k, len(pa), len(pb))
    w = window_weights(k, np.ones(pa.shape[1]))
    fa, fb = window_features(pa, k, w), window_features(pb, k, w)
    gap = 3 if same else None
    d = distance_matrix(fa, fb)
    if gap is not None:
        d[np.abs(fa.frame[:, None] - fb.frame[None, :]) < gap] = np.inf
    threshold = float(np.median(d[np.isfinite(d)])) if np.isfinite(d).any() else 1.0
    expect = set()
    for i in range(d.shape[0]):
        for j in range(d.shape[1]):
            hood = d[max(0, i - radius) : i + radius + 1, max(0, j - radius) : j + radius + 1]
            if d[i, j] < threshold and d[i, j] <= hood.min():
                expect.add((i, j))
    ia, ib, dist = local_minima(fa, fb, threshold, radius, gap, block_rows=block_rows)
    assert set(zip(ia.tolist(), ib.tolist(), strict=True)) == expect
    np.testing.assert_allclose(dist, d[ia, ib], atol=1e-9)


# -- synthetic takes --------------------------------------------------------------------------


def _periodic_walk(cycles: int) -> Motion:
    """The built-in walk cycle repeated ``cycles`` times as one take (metres, 30 fps)."""
    m = library.builtin_motions()["walk"]
    n = m.n_frames - 1  # the last frame is the first one a cycle on
    step = m.translations[n, 0] - m.translations[0, 0]
    trans = []
    for k in range(cycles):
        t = m.translations[:n].copy()
        t[:, 0] += k * step
        trans.append(t)
    last = m.translations[n:].copy()
    last[:, 0] += (cycles - 1) * step
    rot = np.concatenate([m.rotations[:n]] * cycles + [m.rotations[n:]])
    return replace(m, rotations=rot, translations=np.concatenate(trans + [last]), name="walk")


def _moved(motion: Motion, theta: float, tx: float, tz: float) -> Motion:
    """The take turned by ``theta`` about +Y and moved by ``(tx, tz)`` on the ground."""
    rot = motion.rotations.copy()
    rot[:, 0] = quat_mul(quat_about_axis("Y", np.full(len(rot), theta)), rot[:, 0])
    trans = motion.translations.copy()
    trans[:, 0] = apply_ground_motion(trans[:, 0], theta, tx, tz)
    return replace(motion, rotations=rot, translations=trans)


@pytest.fixture(scope="module")
def walk_bvh(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("takes") / "walk4.bvh"
    write_bvh(_periodic_walk(4), path)
    return path


def test_a_take_joined_to_itself_yields_a_loop(walk_bvh):
    """One walking take gets transitions from later in the take back to earlier frames, so the
    kept graph loops: strongly connected, every clip from that take, no validation problem."""
    b = build_from_takes([walk_bvh])
    g = b.graph
    assert g.n_clips >= 2 and g.is_strongly_connected()
    assert graph_problems(g) == [] and b.problems == ()
    back = [
        e for e in b.edges
        if e.kind == "transition" and b.clips[e.target].start < b.clips[e.source].end
    ]
    assert back, "no transition jumps back in the take"
    kept = {b.clips[int(c)].name for c in b.kept}
    assert any(b.clips[e.source].name in kept and b.clips[e.target].name in kept for e in back)
    assert {Path(c.source.rsplit(":", 1)[0]).name for c in g.clipset.clips} == {walk_bvh.name}
    min_frames = round(BUILD_DEFAULTS.min_clip_s * BUILD_DEFAULTS.fps)
    assert np.all(g.clipset.n_frames >= min_frames)


def test_a_skeleton_mismatch_is_a_one_line_error_naming_the_file(walk_bvh, tmp_path):
    """A take whose joints or hierarchy differ from the first take's stops the build with one
    line that names that take and says how it differs."""
    m = _periodic_walk(2)
    renamed = replace(m, joint_names=[*m.joint_names[:3], "Paw", *m.joint_names[4:]])
    other = tmp_path / "other.bvh"
    write_bvh(renamed, other)
    with pytest.raises(InputError) as err:
        build_from_takes([walk_bvh, other])
    text = str(err.value)
    assert "\n" not in text and str(other) in text and "skeleton differs" in text
    assert f"joint 3 is 'Paw', not {m.joint_names[3]!r}" in text
    legs = m.parents.copy()
    legs[4] = 0  # the toe hangs from the hips: same joints, another hierarchy
    regrafted = tmp_path / "regrafted.bvh"
    write_bvh(replace(m, parents=legs), regrafted)
    with pytest.raises(InputError, match="skeleton differs") as err:
        build_from_takes([walk_bvh, regrafted])
    assert "\n" not in str(err.value) and str(regrafted) in str(err.value)
    assert f"{m.joint_names[4]!r} hangs from {m.joint_names[0]!r}" in str(err.value)
    with pytest.raises(InputError, match="given twice"):
        build_from_takes([walk_bvh, walk_bvh])
    with pytest.raises(InputError, match="no such BVH file"):
        build_from_takes([tmp_path / "missing.bvh"])


def test_automatic_tags_follow_root_speed_and_turn():
    """Clips that stay put are idle/stay, clips that come to rest stop, others walk; clips
    turning far enough are turn with left (positive heading) or right."""
    clips = {c.name: c for c in library.builtin_clips()}
    assert set(clip_tags(clips["idle"])) == {"idle", "stay"}
    assert set(clip_tags(clips["walk"])) == {"walk"}
    assert "stop" in clip_tags(clips["walk_stop"])
    assert set(clip_tags(clips["walk_left_90"])) == {"walk", "turn", "left"}
    assert set(clip_tags(clips["walk_right_90"])) == {"walk", "turn", "right"}
    assert set(clip_tags(clips["turn_left_90"])) == {"idle", "stay", "turn", "left"}


def test_blend_model_without_foot_locking_draws_what_the_player_draws():
    """The builder's model of a blended clip change (the baked transition, used to measure
    foot slide), without foot locking, gives the very joint positions the control layer's
    playback draws, frame by frame (the playback's own blend does not lock feet)."""
    from motiontree.control.playback import Playback
    from motiontree.motion.clip import ClipSet

    cs = ClipSet.from_clips(library.builtin_clips())
    a, b = cs.index("idle"), cs.index("walk")  # a standing end, a mid-stride start
    blend = 6
    pos = blend_positions(cs.clips[a], cs.clips[b], blend, footlock=None)
    pb = Playback(cs, blend_frames=blend)
    pb.start(a, np.zeros(3), float(cs.n_frames[a] - 1), blend=False)
    np.testing.assert_allclose(pb.sample().joints, pos[0], atol=1e-6)
    pb.start(b, cs.end_pose[a], 0.0, blend=True, blend_frames=blend)
    offset = 0.0
    for k in range(blend + 1):
        pb.tau = float(k)
        drawn = pb.sample().joints
        np.testing.assert_allclose(drawn, pos[k + 1], atol=1e-9)
        offset = max(offset, float(np.abs(drawn - cs.clips[b].positions[k]).max()))
    assert offset > 0.01  # the poses differ, so the blend did something to check


# -- real takes -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cmu_build(request):
    data = request.getfixturevalue("shared_data") / "cmu_bvh"
    files = sorted(data.glob("16_*_snu30.bvh"))
    assert len(files) >= len(WALKS)
    return files, build_from_takes(files)


def test_candidates_come_in_mirrored_pairs_below_the_threshold(shared_data):
    """Each candidate from take A at i to take B at j has its mirror B at j to A at i at the
    same distance, and every candidate is below the threshold."""
    files = [shared_data / "cmu_bvh" / f for f in WALKS[:3]]
    takes, _, _ = read_takes(files)
    c = find_candidates(takes, BUILD_DEFAULTS, take_windows(takes, BUILD_DEFAULTS))
    assert c.pairs > 0 and len(c.distance_m) == 2 * c.pairs
    rows = {
        (a, i, b, j): d
        for a, i, b, j, d in zip(c.take_a, c.frame_a, c.take_b, c.frame_b, c.distance_m,
                                 strict=True)
    }
    for (a, i, b, j), d in rows.items():
        assert rows[(b, j, a, i)] == pytest.approx(d)
    assert np.all(c.distance_m < BUILD_DEFAULTS.threshold_m)


def test_cmu_graph_is_sound_and_cut_as_asked(cmu_build):
    """The CMU walking graph: strongly connected, no validation problem, clips at least the
    minimum length and not overlapping within a take, transitions below the threshold and
    blends that slide a planted foot at most the limit, clips from every walking take."""
    files, b = cmu_build
    g = b.graph
    cfg = b.config
    assert g.is_strongly_connected() and b.problems == () and graph_problems(g) == []
    assert np.all(g.clipset.n_frames >= round(cfg.min_clip_s * cfg.fps))
    spans: dict[int, list[tuple[int, int]]] = {}
    for c in b.clips:
        spans.setdefault(c.take, []).append((c.start, c.end))
    for s in spans.values():
        s.sort()
        assert all(e0 <= s1 for (_, e0), (s1, _) in zip(s, s[1:], strict=False))
    trans = [e for e in b.edges if e.kind == "transition"]
    assert trans and all(e.distance_m < cfg.threshold_m for e in trans)
    assert all(e.slide_m <= cfg.max_slide_m for e in trans)
    takes_kept = {b.takes[b.clips[int(c)].take].path.name for c in b.kept}
    assert set(WALKS) - {"16_33_slow_walk_stop_snu30.bvh"} <= takes_kept
    # Both turn directions are covered, so no warning about them.
    turns = np.degrees(g.clipset.end_pose[:, 2])
    assert turns.max() > 60 and turns.min() < -60
    assert sum(n for _, _, n in turn_histogram(g)) == g.n_clips
    text = "\n".join(summary_lines(b))
    assert "cannot serve a 'left'" not in text and "cannot serve a 'right'" not in text
    assert f"{b.frames_in} frames" in text and f"{b.candidates} candidate" in text
    dropped_names = {n for n, _ in b.dropped}
    assert dropped_names.isdisjoint(g.names) and len(dropped_names) + g.n_clips == len(b.clips)


def test_moving_a_take_on_the_ground_changes_nothing_built(shared_data, tmp_path):
    """A take turned and moved on the ground gives the same clips and transitions."""
    from motiontree.motion import read_bvh

    src = shared_data / "cmu_bvh" / "16_15_walk_snu30.bvh"
    moved = tmp_path / "16_15_walk_snu30.bvh"
    write_bvh(_moved(read_bvh(src), 2.1, 350.0, -120.0), moved)  # file units: centimetres
    a, b = build_from_takes([src]), build_from_takes([moved])
    assert [(c.start, c.end) for c in a.clips] == [(c.start, c.end) for c in b.clips]
    assert [(e.source, e.target, e.kind) for e in a.edges] == [
        (e.source, e.target, e.kind) for e in b.edges
    ]
    np.testing.assert_allclose([e.distance_m for e in a.edges], [e.distance_m for e in b.edges],
                               atol=1e-6)


def test_written_spec_loads_as_built_and_is_never_overwritten(cmu_build, tmp_path):
    """The spec written loads (graph check finds nothing) into the graph built: same clips,
    frames and transitions; writing again without force keeps the file."""
    _, b = cmu_build
    out = tmp_path / "specs" / "cmu.toml"
    out.parent.mkdir()
    write_spec(b, out)
    graph, problems = check_spec(out)
    assert problems == [] and graph is not None
    assert graph.names == b.graph.names
    np.testing.assert_array_equal(graph.edges(), b.graph.edges())
    np.testing.assert_array_equal(graph.clipset.n_frames, b.graph.clipset.n_frames)
    np.testing.assert_allclose(graph.clipset.end_pose, b.graph.clipset.end_pose, atol=1e-12)
    assert [sorted(c.tags) for c in graph.clipset.clips] == [
        sorted(c.tags) for c in b.graph.clipset.clips
    ]
    before = out.read_text()
    with pytest.raises(InputError, match="exists"):
        write_spec(b, out)
    assert out.read_text() == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["cmu.toml"]


def test_user_labels_in_the_written_spec_are_kept(cmu_build, tmp_path):
    """Tags edited into the written spec by hand are the tags the loaded graph carries."""
    _, b = cmu_build
    out = tmp_path / "cmu.toml"
    write_spec(b, out)
    name = b.graph.names[0]
    text = out.read_text()
    block = text.index(f'name = "{name}"')
    tags_at = text.index("tags = [", block)
    end = text.index("\n", tags_at)
    out.write_text(text[:tags_at] + 'tags = ["crouch", "walk"]' + text[end:])
    g = load_graph(out)
    assert g.clipset.clips[0].tags == frozenset({"crouch", "walk"})


def test_cli_build_writes_a_spec_that_loads(shared_data, tmp_path, cli):
    """'graph build' prints its summary and writes a spec that 'graph check' accepts; it keeps
    an existing file unless --force; a skeleton mismatch is one error line, exit 2."""
    files = [str(shared_data / "cmu_bvh" / f) for f in WALKS[:3]]
    out = tmp_path / "g.toml"
    code, text, err = cli("graph", "build", *files, "--out", str(out))
    assert code == 0, err
    assert "candidate transitions" in text and f"wrote {out}" in text
    assert cli("graph", "check", str(out))[0] == 0
    assert load_graph(out).n_clips > 1
    before = out.read_text()
    code, _, err = cli("graph", "build", *files, "--out", str(out),
                       "--threshold", "0.05")
    assert code == 2 and "exists" in err and out.read_text() == before
    code, _, err = cli("graph", "build", *files, "--out", str(out),
                       "--threshold", "0.05", "--force")
    assert code == 0, err
    other = str(shared_data / "cmu_bvh" / "16_15_walk_imusim.bvh")
    code, _, err = cli("graph", "build", files[0], other,
                       "--out", str(tmp_path / "x.toml"))
    assert code == 2 and err.count("\n") == 1 and "skeleton differs" in err and other in err
    assert not (tmp_path / "x.toml").exists()
    code, _, err = cli("graph", "build", files[0], "--scale", "big",
                       "--out", str(tmp_path / "x.toml"))
    assert code == 2 and "--scale" in err


def test_cmu_graph_walks_the_maze_to_the_goal(cmu_build, tmp_path):
    """The autopilot steers the avatar on the CMU graph through builtin:maze (2 m corridors,
    ten turns) to the goal without touching a wall, using clips of several takes."""
    from motiontree.control import BudgetSpec, run_headless

    _, b = cmu_build
    spec = tmp_path / "cmu.toml"
    write_spec(b, spec)
    result = run_headless(scene="builtin:maze", graph=str(spec), autopilot=True,
                          budget=BudgetSpec(tests=200), seconds=100.0)
    s = result.summary
    assert s["reached_goal"], s
    assert s["collisions"] == 0 and s["out_of_bounds"] == 0
    takes = Counter(name.rsplit(":", 1)[0] for name in result.clips_played)
    assert len(takes) >= 3, takes
    assert math.isfinite(s["time_to_goal_s"])


def test_takes_that_never_loop_are_refused(tmp_path):
    """A take that matches itself nowhere (a walk coming to a stop) gives no graph the avatar
    could keep playing: an input error saying what to try, and no spec written."""
    stop = tmp_path / "stop.bvh"
    write_bvh(library.builtin_motions()["walk_stop"], stop)
    with pytest.raises(InputError, match="no transition joins the clips into a loop") as err:
        build_from_takes([stop])
    assert "--threshold" in str(err.value) and "\n" not in str(err.value)


def test_bad_settings_are_refused():
    """A blend longer than the shortest clip, or a non-positive threshold, is an input error."""
    with pytest.raises(InputError, match="blend"):
        build_from_takes(["x.bvh"], BuildConfig(blend_s=1.0, min_clip_s=0.5))
    with pytest.raises(InputError, match="positive"):
        build_from_takes(["x.bvh"], BuildConfig(threshold_m=0.0))
