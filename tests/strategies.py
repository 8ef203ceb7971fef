"""Hypothesis strategies shared by the test modules, one section per area."""

from __future__ import annotations

# collision
import math

import numpy as np
from hypothesis import strategies as st

from motiontree.motion.clip import DEFAULT_MARGINS, Clip, ClipSet
from motiontree.scene.moving import MODES, MovingBoxes
from motiontree.scene.timed import TimedBoxes


def make_clip_from_positions(
    name: str, positions: np.ndarray, end_pose: np.ndarray, fps: float = 30.0
) -> Clip:
    """A clip straight from clip-frame joint positions ``(F, J, 3)`` metres (chain skeleton,
    identity rotations), with per-frame AABBs grown by the default body margins."""
    f, j = positions.shape[:2]
    m = DEFAULT_MARGINS
    lo = positions.min(axis=1).astype(np.float64)
    hi = positions.max(axis=1).astype(np.float64)
    lo[:, [0, 2]] -= m.side_m
    hi[:, [0, 2]] += m.side_m
    lo[:, 1] = np.maximum(lo[:, 1] - m.bottom_m, 0.0)
    hi[:, 1] += m.top_m
    rot = np.zeros((f, j, 4))
    rot[..., 0] = 1.0
    track = np.column_stack(
        (positions[:, 0, 0], positions[:, 0, 2], np.linspace(0.0, end_pose[2], f, endpoint=False))
    )
    return Clip(
        name=name,
        fps=fps,
        joint_names=tuple(f"j{i}" for i in range(j)),
        parents=np.arange(-1, j - 1, dtype=np.int64),
        positions=positions.astype(np.float32),
        rotations=rot,
        translations=np.zeros((f, j, 3)),
        root_track=track.astype(np.float64),
        end_pose=np.asarray(end_pose, dtype=np.float64),
        aabb=np.concatenate((lo, hi), axis=1),
        source="test",
    )


def random_walk_clip(
    rng: np.random.Generator, name: str, n_frames: int, n_joints: int, quantum: float = 0.0
) -> Clip:
    """A plausible clip: joints scattered around a body that walks forward while turning and
    crouches down or stands up (so the vertical extent changes from frame to frame).

    The root (joint 0) starts over the origin facing +Z. ``quantum > 0`` snaps positions to
    multiples of it so that boxes on the same lattice can touch the avatar exactly.
    """
    speed = rng.uniform(0.0, 2.0)  # m/s
    turn = rng.uniform(-math.pi / 2, math.pi / 2)  # over the whole clip
    lateral = rng.uniform(-0.5, 0.5)  # m/s, side steps
    top = rng.uniform(0.9, 1.8)  # crouching to standing height of the head
    dt = 1.0 / 30.0
    body = np.column_stack(
        (
            rng.uniform(-0.3, 0.3, n_joints),
            rng.uniform(0.0, top, n_joints),
            rng.uniform(-0.3, 0.3, n_joints),
        )
    )
    body[0] = (0.0, 0.9 * top / 1.8, 0.0)
    swing = rng.uniform(-0.3, 0.3, n_joints)
    swing[0] = 0.0
    t = np.arange(n_frames + 1) * dt
    heading = turn * t / (n_frames * dt)
    c, s = np.cos(heading), np.sin(heading)
    vx = lateral * c + speed * s
    vz = -lateral * s + speed * c
    rx = np.concatenate(([0.0], np.cumsum(vx[:-1]) * dt))
    rz = np.concatenate(([0.0], np.cumsum(vz[:-1]) * dt))
    phase = np.sin(2 * math.pi * t[:n_frames] / 0.5)
    squat = np.linspace(rng.uniform(0.55, 1.0), rng.uniform(0.55, 1.0), n_frames)
    bz = body[None, :, 2] + swing[None, :] * phase[:, None]
    bx = np.broadcast_to(body[None, :, 0], bz.shape)
    pos = np.empty((n_frames, n_joints, 3))
    pos[..., 0] = rx[:n_frames, None] + bx * c[:n_frames, None] + bz * s[:n_frames, None]
    pos[..., 1] = body[None, :, 1] * squat[:, None]
    pos[..., 2] = rz[:n_frames, None] - bx * s[:n_frames, None] + bz * c[:n_frames, None]
    if quantum > 0:
        pos = np.round(pos / quantum) * quantum
    pos[0, 0, [0, 2]] = 0.0
    return make_clip_from_positions(name, pos, np.array([rx[-1], rz[-1], heading[-1]]))


@st.composite
def clip_sets(
    draw: st.DrawFn,
    max_clips: int = 4,
    max_frames: int = 12,
    max_joints: int = 8,
    lattice: bool | None = None,
) -> ClipSet:
    """Small random clip sets, on a 1/8 m lattice (exact touching cases) when ``lattice`` is
    True, off it when False, either when None."""
    seed = draw(st.integers(0, 2**32 - 1))
    n_clips = draw(st.integers(1, max_clips))
    on_lattice = draw(st.booleans()) if lattice is None else lattice
    quantum = 0.125 if on_lattice else 0.0
    rng = np.random.default_rng(seed)
    clips = [
        random_walk_clip(
            rng,
            f"c{i}",
            draw(st.integers(1, max_frames)),
            draw(st.integers(2, max_joints)),
            quantum,
        )
        for i in range(n_clips)
    ]
    return ClipSet.from_clips(clips)


@st.composite
def obstacle_boxes(
    draw: st.DrawFn, half_extent_m: float = 4.0, max_boxes: int = 12, lattice: bool | None = None
) -> np.ndarray:
    """``(B, 6)`` boxes around the origin: walls and pillars on the ground, low beams and
    table tops above it, and boxes high overhead; corners on a 1/8 m lattice (``lattice``
    True), free (False) or either (None)."""
    n = draw(st.integers(0, max_boxes))
    if lattice is None:
        lattice = draw(st.booleans())
    rows = []
    for _ in range(n):
        if lattice:
            q = st.integers(-8 * int(half_extent_m), 8 * int(half_extent_m)).map(lambda v: v / 8)
            x0, z0 = draw(q), draw(q)
            w = draw(st.integers(0, 16)) / 8
            d = draw(st.integers(0, 16)) / 8
        else:
            coord = st.floats(-half_extent_m, half_extent_m, allow_nan=False)
            x0, z0 = draw(coord), draw(coord)
            w = draw(st.floats(0.0, 2.0, allow_nan=False))
            d = draw(st.floats(0.0, 2.0, allow_nan=False))
        kind = draw(st.sampled_from(["ground", "beam", "high"]))
        if kind == "ground":
            y0, y1 = 0.0, draw(st.sampled_from([0.3, 0.8, 2.5]))
        elif kind == "beam":
            y0 = draw(st.sampled_from([0.75, 1.0, 1.25, 1.5]))
            y1 = y0 + 0.25
        else:
            y0, y1 = 2.5, 3.0
        rows.append((x0, y0, z0, x0 + w, y1, z0 + d))
    return np.array(rows, dtype=np.float64).reshape(-1, 6)


@st.composite
def ground_poses(draw: st.DrawFn, n: int, half_extent_m: float = 4.0) -> np.ndarray:
    """``(n, 3)`` poses near the origin; headings often multiples of 90 degrees."""
    coord = st.floats(-half_extent_m, half_extent_m, allow_nan=False)
    heading = st.one_of(
        st.sampled_from([0.0, math.pi / 2, math.pi, -math.pi / 2]),
        st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False),
    )
    return np.array([(draw(coord), draw(coord), draw(heading)) for _ in range(n)])


@st.composite
def frame_ranges(draw: st.DrawFn, clipset: ClipSet) -> tuple[int, int, int]:
    """A clip index ``c`` of ``clipset`` and a non-empty frame range ``f0 < f1 <= n_frames``."""
    c = draw(st.integers(0, clipset.n_clips - 1))
    n = int(clipset.n_frames[c])
    f0 = draw(st.integers(0, n - 1))
    return c, f0, draw(st.integers(f0 + 1, n))


# graph

_TINY_CLIPSETS: dict[int, ClipSet] = {}


def tiny_clipset(n: int) -> ClipSet:
    """``n`` two-frame clips ``c0 .. c{n-1}`` on one three-joint chain (cached per ``n``)."""
    if n not in _TINY_CLIPSETS:
        clips = []
        for i in range(n):
            pos = np.array([[[0, 0.9, 0], [0, 1.2, 0], [0, 1.5, 0.1 * i]]] * 2, dtype=np.float32)
            clips.append(
                Clip(
                    name=f"c{i}",
                    fps=30.0,
                    joint_names=("a", "b", "c"),
                    parents=np.array([-1, 0, 1], dtype=np.int64),
                    positions=pos,
                    rotations=np.tile([1.0, 0.0, 0.0, 0.0], (2, 3, 1)),
                    translations=np.zeros((2, 3, 3)),
                    root_track=np.zeros((2, 3)),
                    end_pose=np.array([0.0, 0.1, 0.0]),
                    aabb=np.tile([-0.1, 0.0, -0.1, 0.1, 1.6, 0.1 + 0.1 * i], (2, 1)),
                    tags=frozenset({"even" if i % 2 == 0 else "odd"}),
                    source="test",
                )
            )
        _TINY_CLIPSETS[n] = ClipSet.from_clips(clips)
    return _TINY_CLIPSETS[n]


@st.composite
def graph_edges(draw: st.DrawFn, max_clips: int = 9) -> tuple[int, list[tuple[int, int]]]:
    """A clip count ``n`` and a random directed edge list over ``0 .. n-1`` (self-loops and
    repeats allowed), sparse or dense."""
    n = draw(st.integers(1, max_clips))
    pair = st.tuples(st.integers(0, n - 1), st.integers(0, n - 1))
    return n, draw(st.lists(pair, max_size=3 * n))


# planner


def arc_clip(
    name: str, dist_m: float, turn_rad: float, n_frames: int = 10, tags: tuple[str, ...] = ()
) -> Clip:
    """A clip whose root travels ``dist_m`` along a circular arc turning by ``turn_rad`` (left
    positive), carrying a five-point body (pelvis, two feet, head, a hand) 1.7 m tall."""
    t = np.linspace(0.0, 1.0, n_frames + 1)
    h = turn_rad * t
    if abs(turn_rad) < 1e-9:
        x, z = np.zeros_like(t), dist_m * t
    else:
        r = dist_m / turn_rad
        x, z = r * (1.0 - np.cos(h)), r * np.sin(h)
    body = np.array(
        [[0, 0.9, 0], [0.15, 0.05, 0.1], [-0.15, 0.05, -0.1], [0, 1.58, 0], [0.25, 1.3, 0]]
    )
    c, s = np.cos(h)[:, None], np.sin(h)[:, None]
    pos = np.empty((n_frames + 1, len(body), 3))
    pos[..., 0] = x[:, None] + body[None, :, 0] * c + body[None, :, 2] * s
    pos[..., 1] = body[None, :, 1]
    pos[..., 2] = z[:, None] - body[None, :, 0] * s + body[None, :, 2] * c
    clip = make_clip_from_positions(name, pos[:-1], np.array([x[-1], z[-1], h[-1]]))
    return Clip(**{**clip.__dict__, "tags": frozenset(tags)})


class ToyGraph:
    """What the planner reads of a motion graph: a clip set and successor lists (no edge
    costs, no baked blends, no continuations)."""

    edge_cost = None
    baked = False
    continuation = None

    def __init__(self, clips: list[Clip], successors: list[list[int]]) -> None:
        self.clipset = ClipSet.from_clips(clips)
        self.succ_offset = np.cumsum([0] + [len(s) for s in successors]).astype(np.int64)
        self.succ = np.array([c for s in successors for c in s], dtype=np.int64)

    def successors(self, c: int) -> np.ndarray:
        return self.succ[self.succ_offset[c] : self.succ_offset[c + 1]]


def toy_graph() -> ToyGraph:
    """Idle, walk 1 m, and 45-degree left and right turns, every clip followed by every clip."""
    clips = [
        arc_clip("idle", 0.0, 0.0, tags=("idle", "stay")),
        arc_clip("walk", 1.0, 0.0, tags=("walk",)),
        arc_clip("left", 1.0, math.pi / 4, tags=("walk", "turn")),
        arc_clip("right", 1.0, -math.pi / 4, tags=("walk", "turn")),
    ]
    return ToyGraph(clips, [[0, 1, 2, 3]] * 4)


@st.composite
def toy_graphs(draw: st.DrawFn, max_clips: int = 6) -> ToyGraph:
    """Random graphs of arc clips (one of them an idle clip) with random successor lists."""
    n = draw(st.integers(2, max_clips))
    clips = [arc_clip("c0", 0.0, 0.0, tags=("idle",))]
    for i in range(1, n):
        dist = draw(st.floats(0.2, 1.5))
        turn = draw(st.floats(-math.pi / 2, math.pi / 2))
        frames = draw(st.integers(4, 12))
        clips.append(arc_clip(f"c{i}", dist, turn, n_frames=frames))
    succ = [
        sorted(draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=n))) for _ in range(n)
    ]
    return ToyGraph(clips, succ)


# bvh
_BVH_POSITIONS = ("Xposition", "Yposition", "Zposition")
_BVH_ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")


@st.composite
def bvh_motions(draw: st.DrawFn, max_joints: int = 7, max_frames: int = 6):
    """Random ``Motion``s as a BVH file can hold them, joints in file (depth-first) order.

    Any rotation order, 0-3 rotation channels, position channels (any subset and order) on any
    joint, End Sites named as the reader names them, integer and fractional frame rates.
    """
    from motiontree.motion.quat import quat_about_axis, quat_identity, quat_mul
    from motiontree.motion.skeleton import Motion

    n = draw(st.integers(1, max_joints))
    parents_in = [-1] + [draw(st.integers(0, i - 1)) for i in range(1, n)]
    end_sites = [draw(st.booleans()) for _ in range(n)]
    children: list[list[int]] = [[] for _ in range(n)]
    for j in range(1, n):
        children[parents_in[j]].append(j)
    # Depth-first relabelling (End Site of a joint after its joint children, as written).
    order: list[tuple[int, bool]] = []

    def visit(j: int) -> None:
        order.append((j, False))
        for c in children[j]:
            visit(c)
        if end_sites[j]:
            order.append((j, True))

    visit(0)
    index = {}
    names, parents, is_end, channels = [], [], [], []
    for k, (j, end) in enumerate(order):
        if end:
            names.append(f"j{j}_End")
            parents.append(index[j])
            is_end.append(True)
            channels.append(())
            continue
        index[j] = k
        names.append(f"j{j}")
        parents.append(-1 if parents_in[j] < 0 else index[parents_in[j]])
        is_end.append(False)
        pos = draw(st.permutations(_BVH_POSITIONS))[: draw(st.integers(0, 3))]
        rot = draw(st.permutations(_BVH_ROTATIONS))[: draw(st.sampled_from([0, 1, 2, 3, 3, 3]))]
        chans = list(pos + rot)
        if draw(st.booleans()):
            chans = draw(st.permutations(chans))
        channels.append(tuple(chans))
    n_joints = len(names)
    n_frames = draw(st.integers(0, max_frames))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    offsets = np.round(rng.normal(0.0, 10.0, (n_joints, 3)), 3)
    translations = np.repeat(offsets[None], n_frames, axis=0)
    rotations = quat_identity((n_frames, n_joints))
    for j, chans in enumerate(channels):
        for c in chans:
            axis = "XYZ".index(c[0])
            if c.endswith("position"):
                translations[:, j, axis] = rng.normal(0.0, 50.0, n_frames)
            else:
                angle = np.deg2rad(rng.uniform(-180.0, 180.0, n_frames))
                rotations[:, j] = quat_mul(rotations[:, j], quat_about_axis(c[0], angle))
    fps = draw(st.sampled_from([24.0, 30.0, 60.0, 120.0, 29.97, 7.5]))
    return Motion(
        joint_names=names,
        parents=np.array(parents, dtype=np.int64),
        offsets=offsets,
        channels=channels,
        fps=fps,
        rotations=rotations,
        translations=translations,
        is_end_site=np.array(is_end, dtype=bool),
        name="random",
    )


# scene


@st.composite
def blocked_grids(draw: st.DrawFn, max_rows: int = 10, max_cols: int = 10) -> np.ndarray:
    """``(H, W)`` bool grids of blocked cells, from empty to full, often with whole blocked rows
    and columns (the shapes rectangle merging has to get right)."""
    h = draw(st.integers(1, max_rows))
    w = draw(st.integers(1, max_cols))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    grid = rng.random((h, w)) < draw(st.sampled_from([0.0, 0.1, 0.5, 0.9, 1.0]))
    if draw(st.booleans()):
        grid[rng.integers(h)] = True
        grid[:, rng.integers(w)] = True
    return grid


@st.composite
def ascii_maze_texts(draw: st.DrawFn, max_rows: int = 8, max_cols: int = 10) -> str:
    """Random ASCII mazes: a wall border around a mix of floor, walls and every obstacle
    letter, with one ``S`` and one ``G`` on floor cells."""
    h = draw(st.integers(3, max_rows))
    w = draw(st.integers(4, max_cols))  # at least two inner cells for S and G
    inner = st.sampled_from(list("....##blpt"))
    rows = [["#"] * w] + [
        ["#"] + [draw(inner) for _ in range(w - 2)] + ["#"] for _ in range(h - 2)
    ] + [["#"] * w]
    cells = [(r, c) for r in range(1, h - 1) for c in range(1, w - 1)]
    s, g = draw(st.lists(st.sampled_from(cells), min_size=2, max_size=2, unique=True))
    rows[s[0]][s[1]] = "S"
    rows[g[0]][g[1]] = "G"
    return "\n".join("".join(r) for r in rows) + "\n"


# control


@st.composite
def room_scenes(draw: st.DrawFn, size_m: float = 9.0, max_boxes: int = 6):
    """Scenes of one ``size_m`` square room: random walls, pillars, knee-high blocks, beams one
    can duck under and high shelves, a start a standing person fits at, and a goal."""
    from motiontree.scene import Scene
    from motiontree.scene.model import SceneDefaults, person_hits

    rows, kinds = [], []
    for _ in range(draw(st.integers(0, max_boxes))):
        kind = draw(st.sampled_from(["wall", "pillar", "low", "beam", "high"]))
        x0 = draw(st.floats(0.0, size_m - 0.2))
        z0 = draw(st.floats(0.0, size_m - 0.2))
        long_side = draw(st.floats(0.5, size_m / 2))
        short_side = draw(st.floats(0.1, 0.6))
        w, d = (long_side, short_side) if draw(st.booleans()) else (short_side, long_side)
        y0, y1 = {
            "wall": (0.0, 2.5), "pillar": (0.0, 2.5), "low": (0.0, 0.5),
            "beam": (draw(st.sampled_from([1.0, 1.25, 1.4])), 1.6), "high": (1.9, 2.3),
        }[kind]
        rows.append((x0, y0, z0, min(size_m, x0 + w), y1, min(size_m, z0 + d)))
        kinds.append(kind)
    boxes = np.array(rows, dtype=np.float64).reshape(-1, 6)
    roomy = SceneDefaults(person_radius_m=0.6)
    coord = st.floats(0.8, size_m - 0.8)
    for _ in range(30):
        sx, sz = draw(coord), draw(coord)
        if len(person_hits(boxes, sx, sz, roomy)) == 0:
            break
    else:
        boxes, kinds = boxes[:0], []
    heading = draw(st.sampled_from([0.0, math.pi / 2, math.pi, -math.pi / 2, 0.4]))
    return Scene(
        name="room", boxes=boxes, kinds=tuple(kinds), start=np.array([sx, sz, heading]),
        goal=np.array([draw(coord), draw(coord), 0.5]), cameras=(),
        bounds=np.array([0.0, 0.0, size_m, size_m]),
    )


@st.composite
def key_sequences(draw: st.DrawFn, max_segments: int = 6):
    """Held keys over time: a list of ``(frames, keys)`` segments, no key among the choices."""
    from motiontree.control.input import DIRECTION_KEYS

    keys = st.sampled_from([(), *DIRECTION_KEYS])
    return draw(st.lists(st.tuples(st.integers(10, 120), keys), min_size=1,
                         max_size=max_segments))


# library
@st.composite
def builtin_clip_chains(draw: st.DrawFn, max_len: int = 6, full: bool = False) -> list[str]:
    """Names of built-in clips (the 17 of ``CLIP_TABLE``, or with ``full`` every clip) in an
    order the boundary classes allow (each ends where the next starts), beginning with any
    clip."""
    from motiontree.motion.library import CLIP_TABLE, FULL_CLIP_TABLE

    table = FULL_CLIP_TABLE if full else CLIP_TABLE
    chain = [draw(st.sampled_from([c.name for c in table]))]
    by_name = {c.name: c for c in table}
    for _ in range(draw(st.integers(1, max_len - 1))):
        end = by_name[chain[-1]].end
        chain.append(draw(st.sampled_from([c.name for c in table if c.start == end])))
    return chain


# evaluate
@st.composite
def aabb_rows_and_boxes(draw: st.DrawFn, max_rows: int = 12, max_boxes: int = 6):
    """Trajectory AABB columns (``aabb_min_x`` ... ``aabb_max_z``, ``(N,)`` metres) and obstacle
    boxes ``(B, 6)`` on a coarse 0.25 m lattice, so faces often touch exactly."""
    lattice = st.integers(0, 24).map(lambda v: v * 0.25)
    size = st.integers(1, 8).map(lambda v: v * 0.25)

    def box():
        return st.tuples(lattice, lattice, lattice, size, size, size).map(
            lambda t: [t[0], t[1], t[2], t[0] + t[3], t[1] + t[4], t[2] + t[5]])

    rows = np.array(draw(st.lists(box(), min_size=1, max_size=max_rows)), dtype=np.float64)
    boxes = np.array(draw(st.lists(box(), max_size=max_boxes)), dtype=np.float64).reshape(-1, 6)
    cols = {f"aabb_min_{a}": rows[:, i] for i, a in enumerate("xyz")}
    cols.update({f"aabb_max_{a}": rows[:, 3 + i] for i, a in enumerate("xyz")})
    return cols, boxes


# graph build
@st.composite
def window_clouds(draw: st.DrawFn, max_frames: int = 14, max_joints: int = 5):
    """A short take's joint positions ``(F, J, 3)`` metres (a body-sized cloud drifting on
    the ground) and a window length ``K`` (at most ``F``)."""
    n_frames = draw(st.integers(3, max_frames))
    n_joints = draw(st.integers(1, max_joints))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    body = rng.normal(scale=0.3, size=(1, n_joints, 3)) + np.array([0.0, 1.0, 0.0])
    drift = np.cumsum(rng.normal(scale=0.05, size=(n_frames, 1, 3)), axis=0)
    drift[..., 1] *= 0.2
    wobble = rng.normal(scale=0.02, size=(n_frames, n_joints, 3))
    return body + drift + wobble, draw(st.integers(1, n_frames))


def ground_motions() -> st.SearchStrategy[tuple[float, float, float]]:
    """A rigid motion on the ground ``(theta, tx, tz)``: radians, metres."""
    return st.tuples(
        st.floats(-math.pi, math.pi, allow_nan=False),
        st.floats(-20.0, 20.0, allow_nan=False),
        st.floats(-20.0, 20.0, allow_nan=False),
    )


# viewer
def core_points(bound: float = 50.0) -> st.SearchStrategy[np.ndarray]:
    """A point ``(3,)`` float64 in core axes (+Y up), metres."""
    f = st.floats(-bound, bound, allow_nan=False, allow_infinity=False)
    return st.tuples(f, f, f).map(lambda p: np.array(p, dtype=np.float64))


@st.composite
def boxes_and_segments(draw: st.DrawFn):
    """An axis-aligned box ``(6,)`` at least 0.2 m on a side and a segment ``(eye, point)``
    (two ``(3,)`` points), all within 10 m of the origin."""
    lo = np.array(draw(st.tuples(*[st.floats(-8.0, 8.0, allow_nan=False)] * 3)))
    size = np.array(draw(st.tuples(*[st.floats(0.2, 4.0, allow_nan=False)] * 3)))
    eye = draw(core_points(10.0))
    point = draw(core_points(10.0))
    return np.concatenate((lo, lo + size)), eye, point


# experiments
@st.composite
def frame_budget_args(draw: st.DrawFn) -> tuple[float, float, float]:
    """``(interval_ms, render_ms, tests_per_ms)`` of a valid experiment frame budget: the
    render cost below the interval, up to the experiments' 100 ms frames."""
    interval = draw(st.floats(1.0, 100.0, allow_nan=False))
    render = draw(st.floats(0.0, interval, allow_nan=False, exclude_max=True))
    rate = draw(st.floats(0.01, 5000.0, allow_nan=False))
    return interval, render, rate



# moving obstacles
@st.composite
def moving_paths(
    draw: st.DrawFn, half_extent_m: float = 4.0, max_boxes: int = 6, max_keys: int = 4,
    lattice: bool | None = None, max_step_s: float = 2.0,
):
    """``MovingBoxes`` near the origin: one to ``max_keys`` keys per box (one key is a still
    box), loop or ping-pong, sizes and corners on a 1/8 m lattice and key times on a 1/30 s
    lattice (exact touching in space and time, when ``lattice`` is True), free (False) or
    either (None). Key times start within 3 s of time 0 and are 0.1 to ``max_step_s`` apart."""
    if lattice is None:
        lattice = draw(st.booleans())
    if lattice:
        coord = st.integers(-8 * int(half_extent_m), 8 * int(half_extent_m)).map(lambda v: v / 8)
        side = st.integers(1, 16).map(lambda v: v / 8)
        first = st.integers(-90, 90).map(lambda v: v / 30)
        step = st.integers(3, max(3, int(30 * max_step_s))).map(lambda v: v / 30)
        lift = st.sampled_from([0.0, 0.5, 1.25, 2.5])
    else:
        coord = st.floats(-half_extent_m, half_extent_m, allow_nan=False)
        side = st.floats(0.05, 2.0, allow_nan=False)
        first = st.floats(-3.0, 3.0, allow_nan=False)
        step = st.floats(0.1, max(0.1, max_step_s), allow_nan=False)
        lift = st.floats(0.0, 2.5, allow_nan=False)
    paths = []
    for _ in range(draw(st.integers(0, max_boxes))):
        n_keys = draw(st.integers(1, max_keys))
        times = np.cumsum([draw(first)] + [draw(step) for _ in range(n_keys - 1)])
        y = draw(lift)
        mins = [(draw(coord), y, draw(coord)) for _ in range(n_keys)]
        size = (draw(side), draw(st.sampled_from([0.5, 1.0, 2.0])), draw(side))
        paths.append((size, times, mins, draw(st.sampled_from(MODES))))
    return MovingBoxes.from_paths(paths)


@st.composite
def timed_box_sets(draw: st.DrawFn, half_extent_m: float = 4.0, max_boxes: int = 8):
    """``TimedBoxes`` near the origin: ground boxes valid over intervals starting within
    -2 to 5 s and lasting up to 3 s, on a 1/8 m and 1/30 s lattice (exact touching in space
    and time)."""
    coord = st.integers(-8 * int(half_extent_m), 8 * int(half_extent_m)).map(lambda v: v / 8)
    side = st.integers(1, 16).map(lambda v: v / 8)
    rows, t0, t1 = [], [], []
    for _ in range(draw(st.integers(0, max_boxes))):
        x, z = draw(coord), draw(coord)
        rows.append((x, 0.0, z, x + draw(side), draw(st.sampled_from([1.0, 2.0])), z + draw(side)))
        a = draw(st.integers(-60, 150)) / 30
        t0.append(a)
        t1.append(a + draw(st.integers(0, 90)) / 30)
    return TimedBoxes(np.array(rows).reshape(-1, 6), np.array(t0), np.array(t1))


# sweep


def sweep_budgets() -> st.SearchStrategy[tuple[int | None, float | None]]:
    """A planner budget per frame as ``(tests, None)`` or ``(None, ms)``, over the range
    ``motiontree sweep --budgets`` accepts."""
    return st.one_of(
        st.tuples(st.integers(1, 10**7), st.none()),
        st.tuples(st.none(), st.floats(1e-3, 1e3, allow_nan=False)),
    )


def table_texts() -> st.SearchStrategy[str]:
    """CSV field values as a results table may hold them: text with commas, quotes and line
    breaks included."""
    return st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12)
