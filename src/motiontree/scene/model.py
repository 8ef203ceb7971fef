"""The scene: obstacle boxes, start pose, goal, designer cameras, floor bounds; validation.

Glossary:
- Axes: +Y up, ground y = 0, metres, radians. Heading 0 faces +Z, positive heading turns
  toward +X. A ground pose is ``(x, z, heading)``.
- Box: one row ``[minx, miny, minz, maxx, maxy, maxz]`` float64, metres, axis-aligned, world
  frame. ``Scene.boxes`` is ``(B, 6)``; ``Scene.kinds[i]`` names what box ``i`` is
  (``wall``, ``beam``, ``table``, ``leg``, ``low``, ``pillar``, ``tree``, ``water`` or a user's
  word), used for drawing and nothing else.
- Duck under: a box whose bottom is at least ``SceneDefaults.duck_under_min_y_m`` (1.0 m)
  above the ground; a person would expect to pass it by crouching. ``Scene.duck_under`` is
  ``(B,)`` bool, computed from the geometry, never from the kind.
- Footprint: a box's ground rectangle ``(minx, minz, maxx, maxz)``.
- Bounds: the floor ``(minx, minz, maxx, maxz)``; the avatar must stay on it.
- Goal: ``(x, z, radius)``; reached when the root's ground point is within ``radius``.
- Camera region: the ground rectangle ``(minx, minz, maxx, maxz)`` a designer camera covers;
  neighbouring regions share their borders (a point on a border is covered by both).
- Moving box: a box of fixed size following a scripted periodic path (``scene.moving``);
  ``Scene.moving`` holds them as a struct of arrays (``MovingBoxes``), empty for static
  scenes. Validation places them at time 0 for the start check.
- Standing person: the validation stand-in for the avatar, a vertical cylinder of radius
  ``person_radius_m`` (0.3 m) from the ground to ``person_height_m`` (1.8 m). It collides with
  a box when the box's y range overlaps ``(0, height)`` and the footprint comes closer than the
  radius to the cylinder's axis (touching is free, like the collision query).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.scene.moving import NO_MOVING, MovingBoxes, moving_boxes_at, moving_problems


@dataclass(frozen=True)
class SceneDefaults:
    """Every default of the scene layer (formats, built-ins, validation, cameras)."""

    # Validation's standing person (see the glossary).
    person_radius_m: float = 0.3
    person_height_m: float = 1.8
    # A crouched avatar's head stays below about 1.2 m; anything this high can be ducked under.
    duck_under_min_y_m: float = 1.0
    # Grid formats: one cell is one corridor width in most mazes, so it must fit a walking
    # person and a 90 degree walking turn (about 1 m radius).
    grid_cell_m: float = 1.5
    wall_height_m: float = 2.5
    goal_radius_m: float = 1.0
    # ASCII obstacle letters. A standing avatar (head about 1.75 m) hits the beam and the
    # table top; a crouched one (head below 1.2 m) passes under both.
    beam_y_m: tuple[float, float] = (1.25, 1.45)
    table_top_y_m: tuple[float, float] = (1.25, 1.33)  # a high counter-like table
    table_leg_m: float = 0.08  # square legs at the corners of each merged table top
    low_height_m: float = 0.5  # knee high: too low to crouch under, walked around
    pillar_side_m: float = 0.5  # square column centred in its cell (clipped to the cell)
    water_height_m: float = 0.3  # Moving AI 'W': a blocked but low surface
    # Automatic cameras: the floor is tiled into regions no longer than this on a side.
    camera_region_max_m: float = 12.0
    camera_height_m: float = 7.0
    camera_pitch_deg: float = 50.0  # downward angle of the view axis below the horizon
    camera_view_heading_deg: float = 0.0  # every automatic camera looks toward +Z
    camera_aspect: float = 4.0 / 3.0  # narrowest window the region must fit in
    camera_fov_margin_deg: float = 6.0
    camera_fov_range_deg: tuple[float, float] = (35.0, 100.0)
    # Text top view (``scene show``).
    top_view_max_cols: int = 100


DEFAULTS = SceneDefaults()

#: Characters of the text top view and of ASCII export, by box kind.
KIND_CHARS: dict[str, str] = {
    "wall": "#",
    "tree": "T",
    "water": "W",
    "pillar": "p",
    "low": "l",
    "beam": "b",
    "table": "t",
    "leg": "t",
}


def _frozen(values: Any, shape: tuple[int, ...] | None, what: str) -> np.ndarray:
    arr = np.array(values, dtype=np.float64)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Camera:
    """A designer camera: where it is, what it looks at, and the ground region it covers.

    ``fov_deg`` is the vertical field of view in degrees (a window at least
    ``SceneDefaults.camera_aspect`` wide sees the whole region).
    """

    name: str
    position: np.ndarray  # (3,) float64, metres, world
    target: np.ndarray  # (3,) float64, metres, world
    fov_deg: float
    region: np.ndarray  # (4,) float64 (minx, minz, maxx, maxz), metres

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen(self.position, (3,), "camera position"))
        object.__setattr__(self, "target", _frozen(self.target, (3,), "camera target"))
        object.__setattr__(self, "region", _frozen(self.region, (4,), "camera region"))
        object.__setattr__(self, "fov_deg", float(self.fov_deg))

    @property
    def view_heading_rad(self) -> float:
        """Heading of the view direction projected on the ground (0 looks toward +Z)."""
        d = self.target - self.position
        return math.atan2(float(d[0]), float(d[2]))

    def covers(self, x: float, z: float) -> bool:
        """True when ground point ``(x, z)`` lies in the region (borders included)."""
        r = self.region
        return bool(r[0] <= x <= r[2] and r[1] <= z <= r[3])

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "position": self.position.tolist(),
            "target": self.target.tolist(),
            "fov_deg": self.fov_deg,
            "region": self.region.tolist(),
        }


@dataclass(frozen=True)
class SourceLines:
    """1-based line numbers where a scene's parts were written (``None``: not from a file line).

    Only used to point validation messages at the right place.
    """

    boxes: tuple[int | None, ...] = ()
    start: int | None = None
    goal: int | None = None
    cameras: tuple[int | None, ...] = ()
    bounds: int | None = None
    moving: tuple[int | None, ...] = ()


@dataclass(frozen=True, eq=False)
class Scene:
    """Obstacles, start, goal, cameras and floor of one level (see the module glossary).

    Arrays are read-only. ``duck_under`` is derived from ``boxes``.
    """

    name: str
    boxes: np.ndarray  # (B, 6) float64 [minx, miny, minz, maxx, maxy, maxz], metres
    kinds: tuple[str, ...]  # (B,) what each box is, for drawing
    start: np.ndarray  # (3,) float64 (x, z, heading_rad)
    goal: np.ndarray  # (3,) float64 (x, z, radius_m)
    cameras: tuple[Camera, ...]
    bounds: np.ndarray  # (4,) float64 (minx, minz, maxx, maxz), metres
    source: str = ""  # the file path or ``builtin:NAME`` it came from
    cell_m: float | None = None  # grid cell of ASCII and Moving AI scenes
    lines: SourceLines = SourceLines()
    moving: MovingBoxes = NO_MOVING
    duck_under: np.ndarray = field(init=False)  # (B,) bool

    def __post_init__(self) -> None:
        boxes = np.array(self.boxes, dtype=np.float64)
        if boxes.size == 0:
            boxes = np.zeros((0, 6), dtype=np.float64)
        if boxes.ndim != 2 or boxes.shape[1] != 6:
            raise ValueError(f"boxes must have shape (B, 6), got {boxes.shape}")
        boxes.setflags(write=False)
        object.__setattr__(self, "boxes", boxes)
        kinds = tuple(str(k) for k in self.kinds)
        if len(kinds) != len(boxes):
            raise ValueError(f"{len(kinds)} kinds for {len(boxes)} boxes")
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "start", _frozen(self.start, (3,), "start"))
        object.__setattr__(self, "goal", _frozen(self.goal, (3,), "goal"))
        object.__setattr__(self, "bounds", _frozen(self.bounds, (4,), "bounds"))
        object.__setattr__(self, "cameras", tuple(self.cameras))
        duck = boxes[:, 1] >= DEFAULTS.duck_under_min_y_m
        duck.setflags(write=False)
        object.__setattr__(self, "duck_under", duck)

    @property
    def n_boxes(self) -> int:
        return int(self.boxes.shape[0])

    @property
    def size_m(self) -> tuple[float, float]:
        """Floor extent ``(width along x, depth along z)`` in metres."""
        b = self.bounds
        return float(b[2] - b[0]), float(b[3] - b[1])

    def passable_by_crouching(self, i: int) -> bool:
        """True when a person could crouch under box ``i`` (its bottom is at least 1.0 m up)."""
        return bool(self.duck_under[i])

    def goal_reached(self, x: Any, z: Any) -> Any:
        """Whether ground point(s) ``(x, z)`` (floats or same-shape arrays, metres) are in the goal.

        Returns a bool for scalars, a bool array otherwise. The goal's circle includes its rim.
        """
        if isinstance(x, float | int) and isinstance(z, float | int):
            # One point (every avatar, every frame): scalars, not arrays.
            g = self.goal
            return math.hypot(float(x) - float(g[0]), float(z) - float(g[1])) <= float(g[2])
        d = np.hypot(np.asarray(x, dtype=np.float64) - self.goal[0],
                     np.asarray(z, dtype=np.float64) - self.goal[1])
        inside = d <= self.goal[2]
        return bool(inside) if np.ndim(inside) == 0 else inside

    def kind_counts(self) -> dict[str, int]:
        """Number of boxes per kind, in first-seen order."""
        out: dict[str, int] = {}
        for k in self.kinds:
            out[k] = out.get(k, 0) + 1
        return out

    def with_start_goal(self, start: Sequence[float], goal: Sequence[float]) -> Scene:
        """A copy with a new start ``(x, z, heading_rad)`` and goal ``(x, z, radius_m)``."""
        lines = replace(self.lines, start=None, goal=None)
        return replace(self, start=np.asarray(start, dtype=np.float64),
                       goal=np.asarray(goal, dtype=np.float64), lines=lines)

    def with_cameras(self, cameras: Sequence[Camera]) -> Scene:
        """A copy with other cameras."""
        return replace(self, cameras=tuple(cameras), lines=replace(self.lines, cameras=()))

    def to_json_dict(self) -> dict[str, Any]:
        """Plain data, metres and degrees: boxes, kinds, start, goal, cameras, bounds."""
        return {
            "name": self.name,
            "source": self.source,
            "bounds": self.bounds.tolist(),
            "boxes": self.boxes.tolist(),
            "kinds": list(self.kinds),
            "duck_under": self.duck_under.tolist(),
            "start": {
                "x": float(self.start[0]),
                "z": float(self.start[1]),
                "heading_deg": math.degrees(float(self.start[2])),
            },
            "goal": {"x": float(self.goal[0]), "z": float(self.goal[1]),
                     "radius": float(self.goal[2])},
            "cameras": [c.to_json_dict() for c in self.cameras],
            "moving": self.moving.to_json_dict(),
        }


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scene, with the source line it comes from (if known)."""

    message: str
    line: int | None = None

    def format(self, source: str) -> str:
        if not source:
            return self.message
        where = f"{source}:{self.line}" if self.line is not None else source
        return f"{where}: {self.message}"


def person_hits(boxes: np.ndarray, x: float, z: float,
                defaults: SceneDefaults = DEFAULTS) -> np.ndarray:
    """Indices ``(n,)`` int64 of the boxes a standing person at ``(x, z)`` would touch.

    ``boxes``: ``(B, 6)`` float64, metres. The person is the glossary's cylinder.
    """
    if len(boxes) == 0:
        return np.zeros(0, dtype=np.int64)
    dx = np.maximum(np.maximum(boxes[:, 0] - x, x - boxes[:, 3]), 0.0)
    dz = np.maximum(np.maximum(boxes[:, 2] - z, z - boxes[:, 5]), 0.0)
    # Touching is free; the nanometre of slack keeps decimal coordinates (2.3 - 2.0) touching.
    near = dx * dx + dz * dz < (defaults.person_radius_m - 1e-9) ** 2
    tall = (boxes[:, 1] < defaults.person_height_m) & (boxes[:, 4] > 0.0)
    return np.flatnonzero(near & tall)


def _box_name(scene: Scene, i: int) -> str:
    line = scene.lines.boxes[i] if i < len(scene.lines.boxes) else None
    at = f", line {line}" if line is not None else ""
    return f"box {i} ({scene.kinds[i]}{at})"


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def scene_problems(scene: Scene, defaults: SceneDefaults = DEFAULTS) -> list[Problem]:
    """Everything wrong with ``scene``, in a fixed order: bounds, boxes, start, goal, cameras."""
    out: list[Problem] = []
    lines = scene.lines
    b = scene.bounds
    bounds_ok = bool(np.all(np.isfinite(b)) and b[0] < b[2] and b[1] < b[3])
    if not bounds_ok:
        out.append(Problem(f"bounds {b.tolist()} must be finite with min < max on x and z",
                           lines.bounds))
    boxes = scene.boxes
    finite = np.all(np.isfinite(boxes), axis=1)
    with np.errstate(invalid="ignore"):
        empty = boxes[:, :3] >= boxes[:, 3:]  # (B, 3)
    valid = finite & ~empty.any(axis=1)
    sunk = valid & (boxes[:, 4] <= 0.0)
    # Scenes can hold tens of thousands of boxes; only the bad ones are visited one by one.
    for i in np.flatnonzero(~valid | sunk).tolist():
        line = lines.boxes[i] if i < len(lines.boxes) else None
        if not finite[i]:
            out.append(Problem(f"box {i} ({scene.kinds[i]}) has a coordinate that is not a "
                               "finite number", line))
            continue
        for axis, name in enumerate("xyz"):
            if empty[i, axis]:
                out.append(Problem(f"box {i} ({scene.kinds[i]}) is empty: min {name} "
                                   f"{_fmt(boxes[i, axis])} >= max {name} "
                                   f"{_fmt(boxes[i, axis + 3])}", line))
        if sunk[i]:
            out.append(Problem(f"box {i} ({scene.kinds[i]}) is below the ground "
                               f"(max y {_fmt(boxes[i, 4])} <= 0)", line))
    good = boxes[valid]
    good_idx = np.flatnonzero(valid)
    mv = scene.moving
    bad_moving = set()
    for m, message in moving_problems(mv):
        bad_moving.add(m)
        out.append(Problem(message, lines.moving[m] if m < len(lines.moving) else None))

    sx, sz, sh = (float(v) for v in scene.start)
    if not (math.isfinite(sx) and math.isfinite(sz) and math.isfinite(sh)):
        out.append(Problem("start x, z and heading must be finite numbers", lines.start))
    else:
        if bounds_ok and not (b[0] <= sx <= b[2] and b[1] <= sz <= b[3]):
            out.append(Problem(f"start ({_fmt(sx)}, {_fmt(sz)}) is outside the scene bounds "
                               f"{_fmt_rect(b)}", lines.start))
        hits = good_idx[person_hits(good, sx, sz, defaults)]
        if len(hits):
            more = f" and {len(hits) - 1} more" if len(hits) > 1 else ""
            out.append(Problem(
                f"start ({_fmt(sx)}, {_fmt(sz)}) collides with {_box_name(scene, int(hits[0]))}"
                f"{more} for a standing person (radius {defaults.person_radius_m} m, height "
                f"{defaults.person_height_m} m)", lines.start))
        ok_moving = [m for m in range(mv.n_boxes) if m not in bad_moving]
        if ok_moving:
            at0 = moving_boxes_at(mv, 0.0)[ok_moving]
            hits_m = person_hits(at0, sx, sz, defaults)
            if len(hits_m):
                m = ok_moving[int(hits_m[0])]
                line = lines.moving[m] if m < len(lines.moving) else None
                at = f", line {line}" if line is not None else ""
                out.append(Problem(
                    f"start ({_fmt(sx)}, {_fmt(sz)}) collides at time 0 with moving box {m} "
                    f"({mv.kinds[m]}{at}) for a standing person", lines.start))

    gx, gz, gr = (float(v) for v in scene.goal)
    if not (math.isfinite(gx) and math.isfinite(gz) and math.isfinite(gr)):
        out.append(Problem("goal x, z and radius must be finite numbers", lines.goal))
    else:
        if gr <= 0.0:
            out.append(Problem(f"goal radius {_fmt(gr)} must be > 0", lines.goal))
        if bounds_ok and not (b[0] <= gx <= b[2] and b[1] <= gz <= b[3]):
            out.append(Problem(f"goal ({_fmt(gx)}, {_fmt(gz)}) is outside the scene bounds "
                               f"{_fmt_rect(b)}", lines.goal))
        blocking = (good[:, 1] < defaults.duck_under_min_y_m) & (good[:, 4] > 0.0)
        inside = (blocking & (good[:, 0] < gx) & (gx < good[:, 3])
                  & (good[:, 2] < gz) & (gz < good[:, 5]))
        if np.any(inside):
            i = int(good_idx[np.flatnonzero(inside)[0]])
            out.append(Problem(f"goal ({_fmt(gx)}, {_fmt(gz)}) is inside {_box_name(scene, i)}",
                               lines.goal))

    # Maps bring a camera per region (thousands on a large map): the checks run on arrays and
    # only the cameras with a problem are visited one by one, in order.
    cams = scene.cameras
    if cams:
        pos = np.array([c.position for c in cams], dtype=np.float64).reshape(-1, 3)
        tgt = np.array([c.target for c in cams], dtype=np.float64).reshape(-1, 3)
        reg = np.array([c.region for c in cams], dtype=np.float64).reshape(-1, 4)
        fov = np.array([c.fov_deg for c in cams], dtype=np.float64)
        finite = (np.all(np.isfinite(pos), axis=1) & np.all(np.isfinite(tgt), axis=1)
                  & np.all(np.isfinite(reg), axis=1) & np.isfinite(fov))
        with np.errstate(invalid="ignore"):
            bad_fov = ~((0.0 < fov) & (fov < 180.0))
            # np.allclose's test, camera by camera (rtol 1e-5, atol 1e-8).
            same = np.all(np.abs(pos - tgt) <= 1e-8 + 1e-5 * np.abs(tgt), axis=1)
            bad_region = ~((reg[:, 0] < reg[:, 2]) & (reg[:, 1] < reg[:, 3]))
        seen: set[str] = set()
        twice = np.zeros(len(cams), dtype=bool)
        for k, cam in enumerate(cams):
            twice[k] = cam.name in seen
            seen.add(cam.name)
        bad = twice | ~finite | bad_fov | same | bad_region
        for k in np.flatnonzero(bad).tolist():
            cam = cams[k]
            line = lines.cameras[k] if k < len(lines.cameras) else None
            label = f"camera {cam.name!r}"
            if twice[k]:
                out.append(Problem(f"{label}: the name is used twice", line))
            if not finite[k]:
                out.append(Problem(f"{label}: numbers must be finite", line))
                continue
            if bad_fov[k]:
                out.append(Problem(f"{label}: fov_deg {_fmt(cam.fov_deg)} must be in (0, 180)",
                                   line))
            if same[k]:
                out.append(Problem(f"{label}: position and target are the same point", line))
            if bad_region[k]:
                out.append(Problem(f"{label}: region {_fmt_rect(cam.region)} must have min < max",
                                   line))
    return out


def _fmt_rect(r: np.ndarray) -> str:
    return "(" + ", ".join(_fmt(float(v)) for v in r) + ")"


def validate_scene(scene: Scene, defaults: SceneDefaults = DEFAULTS) -> list[str]:
    """Every problem of ``scene`` as a one-line message ``source:line: problem``; empty if fine."""
    return [p.format(scene.source) for p in scene_problems(scene, defaults)]


def check_scene(scene: Scene, defaults: SceneDefaults = DEFAULTS) -> Scene:
    """Return ``scene`` unchanged, or raise ``InputError`` for its first problem."""
    problems = scene_problems(scene, defaults)
    if problems:
        p = problems[0]
        raise InputError(p.message, path=scene.source or None, line=p.line)
    return scene


def raster_boxes(scene: Scene, cell_m: float, origin: tuple[float, float] | None = None,
                 shape: tuple[int, int] | None = None) -> np.ndarray:
    """Which box wins each ground cell: ``(rows along z, cols along x)`` int64, -1 for free.

    A cell is covered by a box whose footprint overlaps the cell's interior; where several
    overlap, a blocking box wins over one to duck under, and an earlier kind in ``KIND_CHARS``
    (walls first) over a later one, so thin walls stay visible. The grid starts at ``origin``
    (default the bounds' min corner) and has ``shape`` (default: enough cells to cover the
    bounds).
    """
    b = scene.bounds
    ox, oz = (float(b[0]), float(b[1])) if origin is None else origin
    if shape is None:
        w, d = scene.size_m
        shape = (max(1, math.ceil(d / cell_m - 1e-9)), max(1, math.ceil(w / cell_m - 1e-9)))
    out = np.full(shape, -1, dtype=np.int64)
    order = list(KIND_CHARS)
    rank = [order.index(k) if k in order else len(order) for k in scene.kinds]
    eps = 1e-9
    # Later boxes overwrite earlier ones: overhead boxes first, then blocking ones, walls last.
    paint = sorted(range(scene.n_boxes),
                   key=lambda j: (not scene.duck_under[j], -rank[j], j))
    for i in paint:
        bx = scene.boxes[i]
        if not np.all(np.isfinite(bx)):
            continue
        c0 = max(0, math.floor((bx[0] - ox) / cell_m + eps))
        c1 = min(shape[1], math.ceil((bx[3] - ox) / cell_m - eps))
        r0 = max(0, math.floor((bx[2] - oz) / cell_m + eps))
        r1 = min(shape[0], math.ceil((bx[5] - oz) / cell_m - eps))
        if c0 < c1 and r0 < r1:
            out[r0:r1, c0:c1] = i
    return out


def occupancy_grid(scene: Scene, cell_m: float, include_duck_under: bool = False) -> np.ndarray:
    """Cells ``(rows along z, cols along x)`` bool a standing person cannot enter.

    Conservative: a cell is blocked when any blocking box's footprint overlaps it. Boxes one can
    duck under count only with ``include_duck_under``. Row ``r``, column ``c`` is the square
    ``[bx0 + c cell, bx0 + (c + 1) cell) x [bz0 + r cell, ...)`` from the bounds' min corner.
    """
    keep = np.ones(scene.n_boxes, dtype=bool) if include_duck_under else ~scene.duck_under
    keep &= scene.boxes[:, 4] > 0.0
    sub = replace(scene, boxes=scene.boxes[keep],
                  kinds=tuple(k for k, m in zip(scene.kinds, keep, strict=True) if m))
    return raster_boxes(sub, cell_m) >= 0


def scene_chars(scene: Scene, cell_m: float) -> np.ndarray:
    """The top view as characters ``(rows along z, cols along x)`` ``<U1`` (see ``top_view``)."""
    owner = raster_boxes(scene, cell_m)
    n_rows, n_cols = owner.shape
    chars = np.full((n_rows, n_cols), ".", dtype="<U1")
    for i in np.unique(owner[owner >= 0]).tolist():
        other = "^" if scene.duck_under[i] else "%"
        chars[owner == i] = KIND_CHARS.get(scene.kinds[i], other)
    b = scene.bounds
    for px, pz, ch in ((scene.start[0], scene.start[1], "S"), (scene.goal[0], scene.goal[1], "G")):
        if not (math.isfinite(px) and math.isfinite(pz)):
            continue
        # A point on a cell border marks the cells on both sides, as a maze's block of S does.
        cols = _cells_at(px - b[0], cell_m, n_cols)
        rows = _cells_at(pz - b[1], cell_m, n_rows)
        if cols and rows:
            chars[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] = ch
    return chars


def _cells_at(v: float, cell_m: float, n: int) -> list[int]:
    """Indices of the cells (of ``n``) whose centre is at most half a cell from offset ``v``."""
    k = math.floor(v / cell_m)
    return [i for i in (k - 1, k, k + 1)
            if 0 <= i < n and abs((i + 0.5) * cell_m - v) <= 0.5 * cell_m + 1e-9]


def top_view(scene: Scene, cell_m: float | None = None,
             max_cols: int = DEFAULTS.top_view_max_cols) -> str:
    """The scene seen from above as text: one character per cell, rows along +Z going down.

    Columns run along +X to the right, so this is a true (unmirrored) view from above with
    +Y toward the reader. ``#`` wall, ``T`` tree, ``W`` water, ``p`` pillar, ``l`` low block,
    ``b`` beam, ``t`` table, ``^`` another box one can duck under, ``%`` another blocking box,
    ``.`` floor, ``S`` start, ``G`` goal, ``M`` a moving box where it is at time 0. The cell
    defaults to the scene's grid cell (0.5 m for other scenes), widened until the view is at
    most ``max_cols`` wide.
    """
    w, _ = scene.size_m
    cell = cell_m if cell_m is not None else (scene.cell_m or 0.5)
    if cell_m is None and w / cell > max_cols:
        cell = w / max_cols
    chars = scene_chars(scene, cell)
    if scene.moving.n_boxes:
        at0 = moving_boxes_at(scene.moving, 0.0)
        ok = np.all(np.isfinite(at0), axis=1)
        still = replace(scene, boxes=at0[ok], kinds=("moving",) * int(ok.sum()),
                        moving=NO_MOVING)
        owner = raster_boxes(still, cell, shape=chars.shape)
        chars[(owner >= 0) & (chars != "S") & (chars != "G")] = "M"
    return "\n".join("".join(row) for row in chars)
