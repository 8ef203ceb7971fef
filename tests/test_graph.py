"""Motion graph: the CSR model, boundary pose distances, spec files, validation, built-ins, CLI."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import Cli
from motiontree.errors import InputError
from motiontree.graph import (
    GraphSpec,
    MotionGraph,
    Take,
    boundary_distances,
    boundary_from_motion,
    build_graph,
    load_graph,
    parse_spec,
    read_take,
    validate_graph,
)
from motiontree.graph.model import to_local
from motiontree.motion.bvh import read_bvh, write_bvh
from motiontree.motion.clip import ClipSet, clip_from_motion
from motiontree.motion.library import builtin_clips, builtin_motions
from motiontree.motion.quat import quat_about_axis, quat_identity, quat_yaw
from motiontree.motion.skeleton import Motion, forward_kinematics
from strategies import graph_edges, tiny_clipset

# ---------------------------------------------------------------------------- hand-made motions

_JOINTS = ["hips", "spine", "head", "lhip", "lknee", "lfoot", "rhip", "rknee", "rfoot"]
_PARENTS = np.array([-1, 0, 1, 0, 3, 4, 0, 6, 7], dtype=np.int64)
_OFFSETS = np.array(
    [
        [0, 0, 0],
        [0, 0.3, 0],
        [0, 0.3, 0],
        [0.1, 0, 0],
        [0, -0.45, 0],
        [0, -0.45, 0],
        [-0.1, 0, 0],
        [0, -0.45, 0],
        [0, -0.45, 0],
    ],
    dtype=np.float64,
)


def gait_motion(
    n_frames: int = 30,
    speed: float = 1.4,
    turn_rad: float = 0.0,
    swing_rad: float = 0.4,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    fps: float = 30.0,
    joints: list[str] | None = None,
) -> Motion:
    """A cyclic stick-figure gait of ``n_frames`` frames plus the end frame.

    Local joint rotations repeat after ``n_frames`` frames, so the end frame has the same
    body pose as frame 0: its end boundary equals its start boundary. The legs start apart
    (the cycle starts at the swing's extreme), so a ``swing_rad=0`` stand differs from it.
    """
    f = n_frames + 1
    t = np.arange(f)
    phase = 2 * np.pi * t / n_frames + np.pi / 2
    heading = start[2] + turn_rad * t / n_frames
    step = speed / fps
    x = start[0] + np.concatenate(([0.0], np.cumsum(step * np.sin(heading[:-1]))))
    z = start[1] + np.concatenate(([0.0], np.cumsum(step * np.cos(heading[:-1]))))
    rot = quat_identity((f, len(_JOINTS)))
    rot[:, 0] = quat_about_axis("Y", heading)
    rot[:, 3] = quat_about_axis("X", swing_rad * np.sin(phase))
    rot[:, 6] = quat_about_axis("X", -swing_rad * np.sin(phase))
    rot[:, 4] = quat_about_axis("X", 0.2 * swing_rad * (1 + np.cos(phase)))
    rot[:, 7] = quat_about_axis("X", 0.2 * swing_rad * (1 - np.cos(phase)))
    trans = np.broadcast_to(_OFFSETS, (f, len(_JOINTS), 3)).copy()
    trans[:, 0] = np.stack((x, np.full(f, 0.95), z), axis=1)
    channels = [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")]
    channels += [("Zrotation", "Xrotation", "Yrotation")] * (len(_JOINTS) - 1)
    return Motion(
        joint_names=list(joints or _JOINTS),
        parents=_PARENTS.copy(),
        offsets=_OFFSETS.copy(),
        channels=channels,
        fps=fps,
        rotations=rot,
        translations=trans,
        name="gait",
    )


def stand_motion(n_frames: int = 20, **kw: object) -> Motion:
    return gait_motion(n_frames, speed=0.0, swing_rad=0.0, **kw)  # type: ignore[arg-type]


def whole_clip(motion: Motion, name: str, tags: tuple[str, ...] = ()) -> tuple:
    clip = clip_from_motion(motion, 0, motion.n_frames - 1, name, tags)
    return clip, boundary_from_motion(motion, 0, motion.n_frames - 1, clip)


def graph_of(n: int, edges: list[tuple[int, int]], blend: list[int] | None = None) -> MotionGraph:
    return MotionGraph.from_edges(tiny_clipset(n), edges, blend, name="test")


# ---------------------------------------------------------------------------- model


def test_from_edges_builds_sorted_unique_successors_and_matching_predecessors() -> None:
    """Repeated edges collapse, successor lists are ascending, predecessors mirror them."""
    g = graph_of(4, [(2, 1), (0, 3), (0, 1), (0, 3), (3, 0), (1, 1)], blend=[1, 2, 3, 9, 4, 5])
    assert g.n_edges() == 5
    assert g.successors(0).tolist() == [1, 3]
    assert g.successors(2).tolist() == [1]
    assert g.predecessors(1).tolist() == [0, 1, 2]
    assert g.predecessors(2).tolist() == []
    assert g.dead_ends().tolist() == []
    # the repeated edge 0 -> 3 keeps the longer blend
    e = {tuple(map(int, ab)): int(b) for ab, b in zip(g.edges(), g.blend_frames, strict=True)}
    assert e[(0, 3)] == 9 and e[(1, 1)] == 5


def test_graph_rejects_malformed_csr_arrays() -> None:
    """Offsets that do not cover the successor array, or indices out of range, are refused."""
    cs = tiny_clipset(3)
    with pytest.raises(ValueError, match="succ_offset"):
        MotionGraph(cs, np.array([0, 1, 2]), np.array([0, 1]))
    with pytest.raises(ValueError, match="successor indices"):
        MotionGraph(cs, np.array([0, 1, 1, 1]), np.array([5]))
    with pytest.raises(ValueError, match="blend_frames"):
        MotionGraph(cs, np.array([0, 1, 1, 1]), np.array([1]), blend_frames=np.array([1, 2]))


def test_subgraph_keeps_only_edges_between_kept_clips_with_their_blends() -> None:
    """Indices are renumbered in the original order and names follow their clips."""
    g = graph_of(5, [(0, 1), (1, 3), (3, 0), (3, 4), (4, 2), (2, 2)], blend=[1, 2, 3, 4, 5, 6])
    sub = g.subgraph(["c3", "c0", "c1"])
    assert sub.names == ("c0", "c1", "c3")
    pairs = {(sub.names[a], sub.names[b]): int(bl) for (a, b), bl in
             zip(sub.edges(), sub.blend_frames, strict=True)}
    assert pairs == {("c0", "c1"): 1, ("c1", "c3"): 2, ("c3", "c0"): 3}
    assert sub.clipset.n_frames.tolist() == [g.clipset.n_frames[i] for i in (0, 1, 3)]


def test_largest_scc_finds_the_biggest_cycle_and_prefers_the_lowest_index_on_ties() -> None:
    """Two 2-cycles tie; a 3-cycle beats them; single clips form their own components."""
    g = graph_of(7, [(0, 1), (1, 0), (2, 3), (3, 2), (1, 2), (6, 6)])
    assert g.largest_scc().tolist() == [0, 1]
    g = graph_of(7, [(0, 1), (1, 0), (4, 5), (5, 6), (6, 4), (1, 4)])
    assert g.largest_scc().tolist() == [4, 5, 6]
    assert not g.is_strongly_connected()
    assert g.subgraph(g.largest_scc()).is_strongly_connected()


def test_to_dot_lists_every_clip_and_edge_and_escapes_quotes() -> None:
    """Each edge is one arrow line; blends label the arrows; quotes in names are escaped."""
    cs = tiny_clipset(3)
    clips = [replace(c, name=n) for c, n in zip(cs.clips, ['say "hi"', "b", "c"], strict=True)]
    g = MotionGraph.from_edges(ClipSet.from_clips(clips), [(0, 1), (1, 2), (2, 0)], [0, 6, 0])
    dot = g.to_dot()
    assert dot.startswith('digraph "motion graph" {')
    assert '"say \\"hi\\"" -> "b";' in dot
    assert '"b" -> "c" [label="6f"];' in dot
    assert dot.count("->") == 3
    assert dot.rstrip().endswith("}")


def test_to_networkx_mirrors_nodes_and_edges() -> None:
    """The networkx export (optional dependency) has the same nodes, edges and blends."""
    nx = pytest.importorskip("networkx", reason="networkx is optional and not installed")
    g = graph_of(3, [(0, 1), (1, 2), (2, 0)], [1, 2, 3])
    ng = g.to_networkx()
    assert isinstance(ng, nx.DiGraph)
    assert set(ng.edges) == {("c0", "c1"), ("c1", "c2"), ("c2", "c0")}
    assert ng.edges["c1", "c2"]["blend_frames"] == 2


def _reach(n: int, edges: list[tuple[int, int]]) -> np.ndarray:
    """Reachability ``(n, n)`` bool by repeated boolean matrix products (paths of length >= 1)."""
    a = np.zeros((n, n), dtype=bool)
    for x, y in edges:
        a[x, y] = True
    r = a.copy()
    for _ in range(n):
        r = r | ((r.astype(int) @ a.astype(int)) > 0)
    return r


@settings(max_examples=80)
@given(graph_edges())
def test_random_graphs_prune_to_strongly_connected_and_report_dead_ends(
    case: tuple[int, list[tuple[int, int]]],
) -> None:
    """Pruning to the largest SCC leaves a strongly connected graph that no bigger SCC beats;
    every clip without successors is reported as a dead end; predecessors mirror successors."""
    n, edges = case
    g = graph_of(n, edges)
    reach = _reach(n, edges)
    keep = g.largest_scc()
    sub = g.subgraph(keep)
    n_comp, _ = sub.strong_components()
    assert n_comp == 1
    # oracle: i and j share a component when each reaches the other (or i == j)
    mutual = (reach & reach.T) | np.eye(n, dtype=bool)
    biggest = int(mutual.sum(axis=1).max())
    assert len(keep) == biggest
    assert all(mutual[keep[0], k] for k in keep)
    if len(keep) > 1 or reach[keep[0], keep[0]]:
        assert sub.is_strongly_connected()
    no_succ = {f"c{i}" for i in range(n) if not any(a == i for a, _ in edges)}
    problems = validate_graph(g)
    reported = {p.clips[0] for p in problems if p.kind == "dead-end"}
    assert reported == no_succ
    for p in problems:
        if p.kind == "dead-end":
            assert f"clip {p.clips[0]!r} is a dead end" in p.message
    outside = [p for p in problems if p.kind == "not-strongly-connected"]
    assert bool(outside) == (len(keep) < n)
    if outside:
        assert set(outside[0].clips) == {f"c{i}" for i in range(n)} - {f"c{k}" for k in keep}
    for c in range(n):
        assert g.predecessors(c).tolist() == sorted({a for a, b in edges if b == c})
        assert g.successors(c).tolist() == sorted({b for a, b in edges if a == c})


# ---------------------------------------------------------------------------- boundary poses


def test_cyclic_gait_joins_itself_and_a_standing_pose_does_not() -> None:
    """A gait whose body pose repeats has zero end-to-start distance to itself, whatever its
    turn; a stand differs from it by more than a threshold of a few centimetres."""
    walk, bw = whole_clip(gait_motion(), "walk")
    left, bl = whole_clip(gait_motion(turn_rad=0.5), "left")
    stand, bs = whole_clip(stand_motion(), "stand")
    d = boundary_distances([bw, bl, bs])
    assert d[0, 0] < 1e-9 and d[0, 1] < 1e-9 and d[1, 0] < 1e-9 and d[1, 1] < 1e-9
    assert d[2, 2] < 1e-9
    assert d[2, 0] > 0.05 and d[0, 2] > 0.05
    assert left.turn_rad == pytest.approx(0.5)


@settings(max_examples=30)
@given(
    x=st.floats(-50, 50),
    z=st.floats(-50, 50),
    h=st.floats(-math.pi, math.pi),
    swing=st.floats(0.0, 0.8),
)
def test_boundary_distance_ignores_where_a_take_was_recorded(
    x: float, z: float, h: float, swing: float
) -> None:
    """Moving and turning a whole take on the ground leaves every boundary distance unchanged."""
    base = [whole_clip(gait_motion(swing_rad=swing), "a")[1], whole_clip(stand_motion(), "b")[1]]
    moved = [
        whole_clip(gait_motion(swing_rad=swing, start=(x, z, h)), "a")[1],
        whole_clip(stand_motion(start=(x, z, h)), "b")[1],
    ]
    np.testing.assert_allclose(boundary_distances(moved), boundary_distances(base), atol=1e-9)


def test_boundary_distance_is_infinite_across_skeletons_and_velocity_weight_adds() -> None:
    """Different joint sets cannot be compared; a velocity weight only ever adds distance."""
    _, a = whole_clip(gait_motion(), "a")
    _, b = whole_clip(gait_motion(joints=[f"x{i}" for i in range(9)]), "b")
    _, fast = whole_clip(gait_motion(speed=3.0), "fast")
    d = boundary_distances([a, b, fast])
    assert np.isinf(d[0, 1]) and np.isinf(d[1, 0]) and d[0, 2] < 1e-9
    dv = boundary_distances([a, b, fast], velocity_weight_s=0.1)
    assert dv[0, 2] > 0.1 * 1.2  # every joint moves about 1.6 m/s faster


# ---------------------------------------------------------------------------- spec files

_HEADER = """
[graph]
name = "synthetic"
scale = 1.0
blend_s = 0.1
"""


@pytest.fixture
def takes(tmp_path: Path) -> Path:
    """A folder of small BVH takes (metres, 30 fps): a straight and a turning gait cycle, a
    stand, and a gait on a skeleton with other joint names."""
    d = tmp_path / "takes"
    d.mkdir()
    write_bvh(gait_motion(), d / "walk.bvh")
    write_bvh(gait_motion(turn_rad=0.6), d / "left.bvh")
    write_bvh(stand_motion(), d / "stand.bvh")
    write_bvh(gait_motion(joints=[f"x{i}" for i in range(9)]), d / "other.bvh")
    return tmp_path


def write_spec(folder: Path, body: str, header: str = _HEADER) -> Path:
    path = folder / "graph.toml"
    path.write_text(header + body, encoding="utf-8")
    return path


_THREE = """
[[clip]]
name = "walk"
file = "takes/walk.bvh"
tags = ["walk"]
[[clip]]
name = "left"
file = "takes/left.bvh"
tags = ["walk", "turn"]
[[clip]]
name = "stand"
file = "takes/stand.bvh"
"""


def edge_names(g: MotionGraph) -> set[tuple[str, str]]:
    return {(g.names[a], g.names[b]) for a, b in g.edges()}


def test_listed_transitions_make_the_edges_with_blend_lengths_in_frames(takes: Path) -> None:
    """Each listed pair becomes one edge; blend_s turns into frames at the graph's fps."""
    spec = write_spec(takes, _THREE + """
[[transition]]
from = "stand"
to = "walk"
blend_s = 0.5
[[transition]]
from = ["walk", "left"]
to = ["walk", "left", "stand"]
""")
    g = load_graph(spec)
    assert g.name == "synthetic" and g.source == str(spec)
    assert edge_names(g) == {("stand", "walk")} | {
        (a, b) for a in ("walk", "left") for b in ("walk", "left", "stand")
    }
    blend = dict(zip(map(tuple, g.edges().tolist()), g.blend_frames.tolist(), strict=True))
    assert blend[(g.clipset.index("stand"), g.clipset.index("walk"))] == 15
    assert blend[(g.clipset.index("walk"), g.clipset.index("left"))] == 3
    assert g.clipset.clips[g.clipset.index("left")].tags == {"walk", "turn"}
    assert g.clipset.clips[0].source == "takes/walk.bvh:0-30"
    assert g.clipset.n_frames.tolist() == [30, 30, 20]


def test_auto_transitions_join_matching_boundaries_only(takes: Path) -> None:
    """Gait cycles (straight or turning) join each other, the stand joins itself only."""
    spec = write_spec(takes, _THREE + "[transitions]\nauto = true\nthreshold = 0.02\n")
    g = load_graph(spec)
    gait = {"walk", "left"}
    assert edge_names(g) == {(a, b) for a in gait for b in gait} | {("stand", "stand")}
    assert set(g.blend_frames.tolist()) == {3}


def test_frame_ranges_count_file_frames_and_map_through_resampling(takes: Path) -> None:
    """A 60 fps take cut at file frames [10, 50] gives 20 frames at 30 fps; one file is read
    once however many clips cut it."""
    write_bvh(gait_motion(n_frames=60, fps=60.0), takes / "takes" / "walk60.bvh")
    spec = write_spec(takes, """
[[clip]]
name = "a"
file = "takes/walk60.bvh"
frames = [10, 50]
[[clip]]
name = "b"
file = "takes/walk60.bvh"
frames = [50, 60]
[transitions]
auto = true
threshold = 1e-6
velocity_weight_s = 0
""")
    reads: list[Path] = []

    def counting_read(path: Path, scale: str | float, fps: float) -> Take:
        reads.append(path)
        return read_take(path, scale, fps)

    g, problems = build_graph(parse_spec(spec), read=counting_read)
    assert problems == [] and g is not None
    assert g.clipset.fps == 30.0
    assert g.clipset.n_frames.tolist() == [20, 5]
    assert len(reads) == 1
    # b starts at the frame where a ends, so only a -> b joins (b ends at a's phase 0, not 10)
    assert edge_names(g) == {("a", "b")}
    assert g.clipset.clips[0].duration_s == pytest.approx(40 / 60)
    assert g.clipset.clips[1].source == "takes/walk60.bvh:50-60"


def test_scale_converts_file_units_to_metres(takes: Path) -> None:
    """A take written in centimetres and read with scale = 0.01 walks the same distance."""
    write_bvh(gait_motion().scaled(100.0), takes / "takes" / "walk_cm.bvh")
    clip = "[[clip]]\nname = 'w'\nfile = '{}'\n"
    m = load_graph(write_spec(takes, clip.format("takes/walk.bvh")))
    header = _HEADER.replace("scale = 1.0", "scale = 0.01")
    cm = load_graph(write_spec(takes, clip.format("takes/walk_cm.bvh"), header=header))
    auto = load_graph(
        write_spec(takes, clip.format("takes/walk_cm.bvh"), header=_HEADER.replace(
            "scale = 1.0", 'scale = "auto"'))
    )
    np.testing.assert_allclose(cm.clipset.end_pose, m.clipset.end_pose, atol=1e-6)
    assert m.clipset.end_pose[0, 1] == pytest.approx(1.4, rel=1e-3)
    assert 0.005 <= auto.clipset.end_pose[0, 1] / 140.0 <= 0.02


def _problems(spec: Path) -> list[tuple[str, str, str]]:
    return [(p.kind, p.severity, p.message) for p in validate_graph(spec)]


def test_unknown_clip_in_a_transition_is_an_error_with_a_suggestion(takes: Path) -> None:
    """The message names the transition, the key and the unknown clip, and suggests a name."""
    spec = write_spec(takes, _THREE + '[[transition]]\nfrom = "walk"\nto = ["wlak", "left"]\n')
    (kind, severity, message), = _problems(spec)
    assert (kind, severity) == ("unknown-clip", "error")
    assert message == "[[transition]] #1: 'to' names unknown clip 'wlak' (did you mean 'walk'?)"
    with pytest.raises(InputError, match=r"graph\.toml: \[\[transition\]\] #1: 'to' names"):
        load_graph(spec)


def test_empty_and_out_of_file_frame_ranges_are_errors(takes: Path) -> None:
    """frames = [b, a] with b >= a, a negative start, or an end at or past the file's last
    frame are each reported with the numbers involved."""
    spec = write_spec(takes, """
[[clip]]
name = "empty"
file = "takes/walk.bvh"
frames = [12, 12]
[[clip]]
name = "negative"
file = "takes/walk.bvh"
frames = [-1, 5]
[[clip]]
name = "long"
file = "takes/walk.bvh"
frames = [5, 31]
[[clip]]
name = "ok"
file = "takes/walk.bvh"
frames = [5, 30]
""")
    got = _problems(spec)
    need = "need 0 <= first < end"
    assert got == [
        ("empty-range", "error", f"clip 'empty': frames [12, 12] are empty: {need}"),
        ("empty-range", "error", f"clip 'negative': frames [-1, 5] are empty: {need}"),
        (
            "range-past-end",
            "error",
            "clip 'long': frames [5, 31] go past the end of takes/walk.bvh (31 frames, so the "
            "end frame can be at most 30)",
        ),
    ]
    with pytest.raises(InputError) as exc:
        load_graph(spec)
    assert str(exc.value) == (
        f"{spec}: clip 'empty': frames [12, 12] are empty: need 0 <= first < end "
        "(and 2 more; see 'motiontree graph check')"
    )


def test_unreadable_and_missing_bvh_files_carry_the_readers_message(takes: Path) -> None:
    """A malformed BVH reports the reader's one-line message (file and line); a missing one
    says so with the path as written in the spec."""
    (takes / "takes" / "broken.bvh").write_text("HIERARCHY\nROOT hips\n{\n  OFFSET 0 0\n")
    spec = write_spec(takes, """
[[clip]]
name = "broken"
file = "takes/broken.bvh"
[[clip]]
name = "gone"
file = "takes/gone.bvh"
[[clip]]
name = "walk"
file = "takes/walk.bvh"
""")
    problems = validate_graph(spec)
    assert [p.kind for p in problems] == ["bvh-read", "bvh-read"]
    with pytest.raises(InputError) as exc:
        read_bvh(takes / "takes" / "broken.bvh")
    assert problems[0].message == f"clip 'broken': {exc.value}"
    assert "broken.bvh:" in problems[0].message and "\n" not in problems[0].message
    assert problems[1].message == "clip 'gone': takes/gone.bvh: no such BVH file"


def test_duplicate_clip_names_are_an_error(takes: Path) -> None:
    """The second clip of a name is refused; the first still loads."""
    spec = write_spec(takes, _THREE + "[[clip]]\nname = 'walk'\nfile = 'takes/left.bvh'\n")
    assert _problems(spec) == [
        ("duplicate-name", "error", "clip name 'walk' is used more than once")
    ]


def test_dead_ends_and_clips_outside_the_largest_scc_are_warnings(takes: Path) -> None:
    """A graph with a dead end loads; check lists the dead end and every clip outside the
    largest strongly connected component."""
    spec = write_spec(takes, _THREE + """
[[transition]]
from = ["walk", "left"]
to = ["walk", "left"]
[[transition]]
from = "walk"
to = "stand"
""")
    g = load_graph(spec)
    assert g.dead_ends().tolist() == [g.clipset.index("stand")]
    assert _problems(spec) == [
        ("dead-end", "warning", "clip 'stand' is a dead end: no transition leaves it"),
        (
            "not-strongly-connected",
            "warning",
            "1 of 3 clips are not in the largest strongly connected component (the avatar "
            "cannot both reach them and come back): 'stand'",
        ),
    ]
    pruned = g.subgraph(g.largest_scc())
    assert pruned.names == ("walk", "left") and validate_graph(pruned) == []


def test_a_blend_longer_than_a_clip_it_joins_is_a_warning(takes: Path) -> None:
    """blend_s = 0.8 s is 24 frames: longer than the 20-frame stand, not the 30-frame walk."""
    spec = write_spec(takes, _THREE + """
[[transition]]
from = ["walk", "left", "stand"]
to = ["walk", "left", "stand"]
blend_s = 0.8
""")
    got = [m for k, _, m in _problems(spec) if k == "blend-too-long"]
    assert len(got) == 5  # every edge touching the stand
    assert "transition 'walk' -> 'stand' blends over 24 frames, longer than clip 'stand' " \
        "(20 frames)" in got


def test_clips_on_different_skeletons_are_reported(takes: Path) -> None:
    """A clip whose joints differ is named with both joint counts; auto transitions never
    join it to the others."""
    spec = write_spec(
        takes,
        _THREE + "[[clip]]\nname = 'odd'\nfile = 'takes/other.bvh'\n"
        "[transitions]\nauto = true\nthreshold = 0.02\n",
    )
    g = load_graph(spec)
    odd = g.clipset.index("odd")
    assert g.successors(odd).tolist() == [odd]
    mismatch = [p for p in validate_graph(spec) if p.kind == "skeleton-mismatch"]
    assert len(mismatch) == 1 and mismatch[0].clips == ("odd",)
    assert mismatch[0].message == (
        "clips 'odd' use a different skeleton from 'walk', 'left', 'stand' (joint 0 is 'x0', "
        "not 'hips'): transitions between them cannot blend"
    )


_CLIP = "[[clip]]\nname = 'walk'\nfile = 'takes/walk.bvh'\n"


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("[graph\nname = 'x'\n", ":1: TOML syntax: Expected ']' at the end of a table declaration"),
        ("[graph]\nname = 'x'\nfps = \n", ":3: "),
        ("[graph]\nfps = 'fast'\n" + _CLIP, "[graph]: 'fps' must be a number, got the string"),
        ("[graph]\nfps = 0\n" + _CLIP, "[graph]: 'fps' must be a finite number in [1, 1000]"),
        ("[graph]\nscale = 'big'\n" + _CLIP, "[graph]: 'scale' must be \"auto\" or a number"),
        ("[graph]\nscale = -2\n" + _CLIP, "'scale' must be a finite number in [1e-06, 1000]"),
        ("[graph]\nblend = 0.2\n" + _CLIP, "[graph]: unknown key 'blend' (expected one of: b"),
        ("[graph]\nname = 'x'\n", "spec: no clips: add at least one [[clip]] table"),
        ("[[clip]]\nfile = 'takes/walk.bvh'\n", "[[clip]] #1: missing key 'name'"),
        ("[[clip]]\nname = 'walk'\n", "[[clip]] #1 ('walk'): missing key 'builtin' or 'file'"),
        (
            "[[clip]]\nname = 'w'\nfile = 'a.bvh'\nbuiltin = 'walk'\n",
            "[[clip]] #1 ('w'): give either 'builtin' or 'file', not both",
        ),
        (
            _CLIP + "frames = [3]\n",
            "[[clip]] #1 ('walk'): 'frames' must be two integers [first, end], got a list",
        ),
        (_CLIP + "frames = '3-9'\n", "'frames' must be two integers [first, end], got the string"),
        (_CLIP + "tags = 'walk'\n", "[[clip]] #1 ('walk'): 'tags' must be a list of strings"),
        (_CLIP + "name2 = 1\n", "[[clip]] #1 ('walk'): unknown key 'name2'"),
        (_CLIP + "[[transition]]\nfrom = 'walk'\n", "[[transition]] #1: missing key 'to'"),
        (
            _CLIP + "[[transition]]\nfrom = 'walk'\nto = [1, 2]\n",
            "[[transition]] #1: 'to' must be a clip name or a list of clip names, got a list",
        ),
        (_CLIP + "[transitions]\nauto = 'yes'\n", "[transitions]: 'auto' must be true or false"),
        (_CLIP + "[transitions]\nthreshold = -1\n",
         "'threshold' must be a finite number in (0, 100]"),
        ("transition = 3\n" + _CLIP, "spec: 'transition' must be an array of tables"),
        ("clip = 'walk'\n", "spec: 'clip' must be an array of tables written [[clip]]"),
        ("[graph]\n[sequence]\n", "spec: unknown key 'sequence'"),
    ],
)
def test_spec_parse_errors_are_one_line_input_errors_naming_the_file(
    tmp_path: Path, body: str, message: str
) -> None:
    """Bad TOML (with its line), missing keys, wrong types and unknown keys each raise one
    InputError line that starts with the spec file; check reports the same line."""
    spec = tmp_path / "bad.toml"
    spec.write_text(body, encoding="utf-8")
    with pytest.raises(InputError) as exc:
        load_graph(spec)
    text = str(exc.value)
    assert text.startswith(f"{spec}:") and "\n" not in text
    assert message in text
    (problem,) = validate_graph(spec)
    assert problem.kind == "spec" and problem.message == text


def test_missing_spec_file_and_unknown_builtin_graph_are_input_errors(tmp_path: Path) -> None:
    """A spec path that does not exist, or a builtin: name that is not a built-in graph."""
    with pytest.raises(InputError, match=r"nope\.toml: no such graph spec file$"):
        load_graph(tmp_path / "nope.toml")
    with pytest.raises(InputError, match=r"unknown built-in graph 'fancy'; .*builtin:default"):
        load_graph("builtin:fancy")


# ---------------------------------------------------------------------------- real takes


def test_auto_transitions_on_a_real_take_join_a_cut_at_the_same_frame(shared_data: Path) -> None:
    """A CMU walk cut in two at frame 58: the first half's end boundary is the second half's
    start boundary exactly, while frames half a gait cycle apart stay above the threshold."""
    bvh = shared_data / "cmu_bvh" / "16_15_walk_snu30.bvh"
    g, problems = build_graph(_real_spec(bvh, [(0, 58), (58, 116), (0, 17)], auto=True))
    assert problems == [] and g is not None
    assert g.clipset.n_frames.tolist() == [58, 58, 17]
    edges = edge_names(g)
    assert ("c0", "c1") in edges
    assert ("c2", "c1") not in edges and ("c2", "c0") not in edges
    height = float(g.clipset.clip_y[0, 1])
    assert 1.5 < height < 2.1  # centimetre-ish CMU units were detected and scaled to metres
    # a whole-take walk travels about 1.1-1.5 m/s forward (+Z) in its own start frame
    speed = g.clipset.end_pose[0, 1] / g.clipset.clips[0].duration_s
    assert 0.9 < speed < 1.6


def _real_spec(bvh: Path, ranges: list[tuple[int, int]], auto: bool) -> GraphSpec:
    from motiontree.graph import ClipSpec

    clips = tuple(
        ClipSpec(i + 1, f"c{i}", file=str(bvh), frames=r) for i, r in enumerate(ranges)
    )
    return GraphSpec(
        path="real.toml", base_dir=bvh.parent, name="real", fps=30.0, scale="auto",
        blend_s=0.2, clips=clips, transitions=(), auto=auto, threshold_m=0.05,
        velocity_weight_s=0.0,
    )


# ---------------------------------------------------------------------------- command line


_CYCLE = _THREE + """
[[transition]]
from = ["walk", "left", "stand"]
to = ["walk", "left", "stand"]
"""


def test_cli_check_prints_one_summary_line_for_a_valid_spec(takes: Path, cli: Cli) -> None:
    """Exit 0 and one line with the clip and transition counts."""
    spec = write_spec(takes, _CYCLE)
    result = cli("graph", "check", str(spec))
    assert result.code == 0, result.out
    lines = result.out.strip().splitlines()
    assert lines == [
        "ok: synthetic: 3 clips, 9 transitions, 2.7 s of motion at 30 fps, strongly connected"
    ]


def test_cli_check_lists_every_problem_one_per_line_and_exits_2(takes: Path, cli: Cli) -> None:
    """Errors and warnings each get a line naming the spec; a count line closes the list."""
    spec = write_spec(takes, _THREE + """
[[clip]]
name = "walk"
file = "takes/left.bvh"
[[transition]]
from = "walk"
to = ["left", "stnad"]
""")
    result = cli("graph", "check", str(spec))
    assert result.code == 2
    lines = result.out.strip().splitlines()
    assert lines[0] == f"error: {spec}: clip name 'walk' is used more than once"
    assert lines[1].startswith(f"error: {spec}: [[transition]] #1: 'to' names unknown clip")
    assert lines[-1] == f"{spec}: 2 errors, 0 warnings"
    assert len(lines) == 3


def test_cli_check_reports_a_broken_spec_file_in_one_line(tmp_path: Path, cli: Cli) -> None:
    """Bad TOML is one error line, not a traceback."""
    spec = tmp_path / "g.toml"
    spec.write_text("[graph\n")
    result = cli("graph", "check", str(spec))
    assert result.code == 2
    assert result.out.splitlines()[0].startswith(f"error: {spec}:1: ")


def test_cli_show_tables_clips_with_their_successors(
    takes: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each clip is a row with its frame count, duration, displacement, turn and successors."""
    spec = write_spec(takes, _CYCLE)
    monkeypatch.setenv("COLUMNS", "200")  # one table row a line
    result = cli("graph", "show", str(spec))
    assert result.code == 0, result.out
    rows = {line.split("│")[1].strip(): line for line in result.out.splitlines()
            if line.count("│") >= 7}
    assert set(rows) == {"walk", "left", "stand"}
    cells = [c.strip() for c in rows["left"].split("│")[1:-1]]
    left = load_graph(spec).clipset.clips[1]
    assert cells[:3] == ["left", "30", "1.00"]
    assert float(cells[3]) == pytest.approx(np.hypot(*left.displacement), abs=0.005)
    assert cells[4] == "+34"  # the take turns 0.6 rad to the left
    assert cells[5] == "turn, walk" and cells[6] == "walk, left, stand"


def test_cli_export_dot_to_stdout_and_to_a_file_without_overwriting(takes: Path, cli: Cli) -> None:
    """DOT goes to stdout or --out; an existing file is kept unless --force is given."""
    spec = write_spec(takes, _CYCLE)
    result = cli("graph", "export", str(spec), "--dot")
    assert result.code == 0
    assert result.out == load_graph(spec).to_dot()
    out = takes / "g.dot"
    to_file = ["graph", "export", str(spec), "--dot", "--out", str(out)]
    assert cli(*to_file).code == 0
    assert out.read_text() == result.out
    out.write_text("keep me")
    again = cli(*to_file)
    assert again.code == 2 and again.err == f"error: {out}: exists; pass --force to overwrite it\n"
    assert out.read_text() == "keep me"
    assert cli(*to_file, "--force").code == 0
    assert out.read_text() == result.out
    nofmt = cli("graph", "export", str(spec))
    assert nofmt.code == 2 and nofmt.err.startswith("error: ") and "--dot" in nofmt.err
    assert len(nofmt.err.splitlines()) == 1


def test_cli_main_turns_a_bad_spec_into_one_error_line_and_exit_2(takes: Path, cli: Cli) -> None:
    """Through the real entry point, show on a spec with an unknown clip prints error: ..."""
    spec = write_spec(takes, _THREE + "[[transition]]\nfrom = 'walk'\nto = 'nope'\n")
    result = cli("graph", "show", str(spec))
    assert result.code == 2
    err = result.err.strip().splitlines()
    assert err == [f"error: {spec}: [[transition]] #1: 'to' names unknown clip 'nope'"]


# ---------------------------------------------------------------------------- built-in graph

# The boundary classes of the built-in clips, as the library contract states them.
_CONTRACT = {
    "idle": ("STAND", "STAND"),
    "turn_left_90": ("STAND", "STAND"),
    "turn_right_90": ("STAND", "STAND"),
    "step_back": ("STAND", "STAND"),
    "walk_start": ("STAND", "WALK"),
    "walk": ("WALK", "WALK"),
    "walk_left_30": ("WALK", "WALK"),
    "walk_left_90": ("WALK", "WALK"),
    "walk_right_30": ("WALK", "WALK"),
    "walk_right_90": ("WALK", "WALK"),
    "walk_stop": ("WALK", "STAND"),
    "crouch_down": ("STAND", "CROUCH"),
    "crouch_idle": ("CROUCH", "CROUCH"),
    "crouch_walk": ("CROUCH", "CROUCH"),
    "crouch_left": ("CROUCH", "CROUCH"),
    "crouch_right": ("CROUCH", "CROUCH"),
    "stand_up": ("CROUCH", "STAND"),
    "step_left_90": ("WALK", "WALK"),
    "step_right_90": ("WALK", "WALK"),
}


def test_builtin_graph_is_valid_strongly_connected_and_follows_the_classes() -> None:
    """builtin:default has every built-in clip, no problems, one strong component, and an
    edge a -> b exactly when a's end class is b's start class."""
    g = load_graph("builtin:default")
    assert set(g.names) == set(_CONTRACT)
    assert validate_graph("builtin:default") == []
    assert g.is_strongly_connected()
    expected = {(a, b) for a in _CONTRACT for b in _CONTRACT if _CONTRACT[a][1] == _CONTRACT[b][0]}
    assert edge_names(g) == expected
    assert g.blend_frames is None
    assert load_graph("builtin:default") is g  # built once


def _world_ground(parents: np.ndarray, rot: np.ndarray, trans: np.ndarray) -> tuple:
    """Joint positions (J, 3) of one frame and its root's ground pose (x, z, heading)."""
    pos, _ = forward_kinematics(parents, rot[None], trans[None])
    return pos[0], np.array([trans[0, 0], trans[0, 2], quat_yaw(rot[0])])


def test_every_builtin_edge_joins_matching_boundary_poses() -> None:
    """Recomputed from the library's motions by forward kinematics: for every edge, the
    source's end frame and the target's first frame, each seen from its own root ground
    pose, put every joint within a millimetre; every non-edge differs by centimetres."""
    g = load_graph("builtin:default")
    motions = builtin_motions()
    ends, starts = {}, {}
    for name, m in motions.items():
        p, pose = _world_ground(m.parents, m.rotations[-1], m.translations[-1])
        ends[name] = to_local(p, pose)
        p, pose = _world_ground(m.parents, m.rotations[0], m.translations[0])
        starts[name] = to_local(p, pose)
    edges = edge_names(g)
    for a in g.names:
        for b in g.names:
            gap = np.linalg.norm(ends[a] - starts[b], axis=1)
            if (a, b) in edges:
                assert gap.max() < 1e-3, (a, b)
            else:
                assert gap.mean() > 0.02, (a, b)


def test_cli_check_accepts_the_builtin_graph(cli: Cli) -> None:
    """graph check builtin:default exits 0 with its summary."""
    result = cli("graph", "check", "builtin:default")
    assert result.code == 0
    assert result.out.startswith("ok: built-in default graph: 19 clips, 125 transitions, ")
    assert result.out.strip().endswith(", strongly connected")


def test_spec_with_builtin_clips_keeps_their_tags_and_resamples_them(tmp_path: Path) -> None:
    """Built-in clips in a spec: renamed, retagged when asked, resampled to the spec's fps,
    and auto transitions between them follow the boundary classes."""
    spec = write_spec(tmp_path, """
[graph]
fps = 60
[[clip]]
builtin = "walk"
[[clip]]
name = "go"
builtin = "walk_start"
tags = ["begin"]
[[clip]]
builtin = "idle"
[transitions]
auto = true
""", header="")
    g = load_graph(spec)
    by_name = {c.name: c for c in builtin_clips()}
    assert g.names == ("walk", "go", "idle")
    assert g.clipset.fps == 60.0
    assert g.clipset.clips[0].tags == by_name["walk"].tags
    assert g.clipset.clips[1].tags == {"begin"}
    for clip, base in zip(g.clipset.clips, ("walk", "walk_start", "idle"), strict=True):
        assert clip.n_frames == 2 * by_name[base].n_frames
        np.testing.assert_allclose(clip.end_pose, by_name[base].end_pose, atol=1e-6)
    assert edge_names(g) == {("walk", "walk"), ("go", "walk"), ("idle", "idle"), ("idle", "go")}
    assert set(g.blend_frames.tolist()) == {12}


def test_unknown_builtin_clip_is_an_error_listing_the_library(tmp_path: Path) -> None:
    """A misspelt built-in name gets a suggestion and the list of every built-in clip."""
    from motiontree.motion.library import FULL_CLIP_TABLE, SEGMENT_TURN_TABLE

    spec = write_spec(tmp_path, "[[clip]]\nname = 'w'\nbuiltin = 'wlak'\n", header="")
    (p,) = validate_graph(spec)
    assert p.kind == "unknown-builtin" and p.severity == "error"
    assert p.message.startswith("clip 'w': no built-in clip named 'wlak' (did you mean 'walk'?)")
    every = FULL_CLIP_TABLE + SEGMENT_TURN_TABLE
    assert p.message.endswith(", ".join(sorted(c.name for c in every)))


def test_spec_may_name_clips_of_the_full_library(tmp_path: Path) -> None:
    """A spec may use the clips only builtin:full holds (pivots, jog): they load as built."""
    spec = write_spec(
        tmp_path,
        "[[clip]]\nname = 'p'\nbuiltin = 'pivot_left_90'\n"
        "[[clip]]\nname = 'j'\nbuiltin = 'jog'\n"
        "[[transition]]\nfrom = 'j'\nto = 'j'\n",
        header="",
    )
    g = load_graph(spec)
    assert g.names == ("p", "j")
    assert abs(g.clipset.clips[0].turn_rad - math.pi / 2) < math.radians(3)


def test_spec_mixing_builtin_clips_and_a_real_cmu_take_loads(
    shared_data: Path, tmp_path: Path
) -> None:
    """A CMU walk beside built-in clips: it loads at 30 fps in metres with its own skeleton
    (reported as a mismatch), listed transitions join it, auto ones never cross skeletons."""
    bvh = shared_data / "cmu_bvh" / "16_15_walk_snu30.bvh"
    text = f"""
[graph]
name = "mixed"
[[clip]]
builtin = "walk"
[[clip]]
builtin = "walk_stop"
[[clip]]
name = "cmu_walk"
file = "{bvh}"
frames = [0, 58]
tags = ["walk", "mocap"]
[[transition]]
from = ["walk", "cmu_walk"]
to = "cmu_walk"
[transitions]
auto = true
"""
    path = tmp_path / "mixed.toml"
    path.write_text(text, encoding="utf-8")
    g = load_graph(path)
    problems = validate_graph(path)
    assert g.names == ("walk", "walk_stop", "cmu_walk")
    cmu = g.clipset.clips[2]
    assert cmu.n_frames == 58 and cmu.fps == 30.0 and cmu.tags == {"walk", "mocap"}
    assert 1.0 < float(np.max(cmu.positions[..., 1])) < 2.0  # metres, +Y up
    assert cmu.joint_names != g.clipset.clips[0].joint_names
    assert edge_names(g) == {
        ("walk", "walk"), ("walk", "walk_stop"), ("walk", "cmu_walk"), ("cmu_walk", "cmu_walk"),
    }
    assert set(g.blend_frames.tolist()) == {6}
    kinds = [p.kind for p in problems]
    assert "skeleton-mismatch" in kinds and "dead-end" in kinds
    assert all(p.severity == "warning" for p in problems)
