"""TOML scenes: boxes, start, goal and cameras, read with line numbers and written back.

Glossary:
- Axes: +Y up, ground y = 0, metres; heading 0 faces +Z, positive toward +X.
- Degrees appear only in the file (``heading_deg``, ``fov_deg``); scenes hold radians.
- ``[[moving_box]]``: a box of fixed ``size`` whose minimum corner is ``min[k]`` at time
  ``times[k]`` (seconds), linear between keys, repeated by ``mode`` (see ``scene.moving``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_float, parse_toml, quote
from motiontree.scene.cameras import auto_cameras, camera_for_region, fov_to_cover
from motiontree.scene.model import (
    DEFAULTS,
    Camera,
    Scene,
    SceneDefaults,
    SourceLines,
)
from motiontree.scene.moving import MODES, MovingBoxes
from motiontree.toml_writer import toml_float, toml_floats, toml_str

_TOML_TABLES = {"scene": ("name", "bounds"), "box": ("min", "max", "kind"),
                "start": ("x", "z", "heading_deg"), "goal": ("x", "z", "radius"),
                "camera": ("name", "region", "position", "target", "fov_deg",
                           "view_heading_deg"),
                "moving_box": ("kind", "size", "mode", "times", "min")}


def _header_lines(text: str, table: str, array: bool) -> list[int]:
    pat = (rf"^\s*\[\[\s*{table}\s*\]\]" if array else rf"^\s*\[\s*{table}\s*\]")
    rx = re.compile(pat)
    return [k for k, line in enumerate(text.splitlines(), start=1) if rx.match(line)]


class _Toml:
    """Typed access to one TOML table, raising ``InputError`` at the table's line."""

    def __init__(self, data: Any, what: str, source: str, line: int | None) -> None:
        self.source, self.line, self.what = source, line, what
        if not isinstance(data, dict):
            self.fail(f"[{what}] must be a table")
        self.data: dict[str, Any] = data
        allowed = _TOML_TABLES[what]
        for key in data:
            if key not in allowed:
                self.fail(f"[{what}]: unknown key {quote(key)} (known: {', '.join(allowed)})")

    def fail(self, message: str) -> None:
        raise InputError(message, self.source, self.line)

    def number(self, key: str, default: float | None = None,
               lo: float = -LIMITS.max_coordinate_m, hi: float = LIMITS.max_coordinate_m,
               unit: str = "m") -> float:
        if key not in self.data:
            if default is None:
                self.fail(f"[{self.what}]: missing {key!r}")
            return float(default)  # type: ignore[arg-type]
        return check_float(self.data[key], f"[{self.what}]: {key}", lo, hi, unit=unit,
                           source=self.source, line=self.line)

    def vector(self, key: str, n: int, required: bool = True) -> np.ndarray | None:
        if key not in self.data:
            if required:
                self.fail(f"[{self.what}]: missing {key!r}")
            return None
        v = self.data[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(e, bool) or not isinstance(e, int | float) for e in v)):
            self.fail(f"[{self.what}]: {key} must be a list of {n} numbers, got {quote(v)}")
        lim = LIMITS.max_coordinate_m
        return np.array([check_float(e, f"[{self.what}]: {key}", -lim, lim, unit="m",
                                     source=self.source, line=self.line) for e in v],
                        dtype=np.float64)

    def times(self, key: str) -> np.ndarray:
        v = self.data.get(key)
        if v is None:
            self.fail(f"[{self.what}]: missing {key!r}")
        if (not isinstance(v, list) or not v
                or any(isinstance(e, bool) or not isinstance(e, int | float) for e in v)):
            self.fail(f"[{self.what}]: {key} must be a non-empty list of numbers, got {v!r}")
        return np.array(v, dtype=np.float64)

    def points(self, key: str, n: int) -> np.ndarray:
        v = self.data.get(key)
        if v is None:
            self.fail(f"[{self.what}]: missing {key!r}")
        ok = isinstance(v, list) and len(v) == n and all(
            isinstance(p, list) and len(p) == 3
            and not any(isinstance(e, bool) or not isinstance(e, int | float) for e in p)
            for p in v)
        if not ok:
            self.fail(f"[{self.what}]: {key} must be a list of {n} [x, y, z] points (one per "
                      f"time), got {v!r}")
        return np.array(v, dtype=np.float64).reshape(n, 3)

    def string(self, key: str, default: str) -> str:
        v = self.data.get(key, default)
        if not isinstance(v, str) or not v:
            self.fail(f"[{self.what}]: {key} must be a non-empty string, got {quote(v)}")
        return v


def parse_toml_scene(text: str, source: str = "<scene.toml>",
                     defaults: SceneDefaults = DEFAULTS) -> Scene:
    """Read a TOML scene (format in docs/FORMATS.md). The scene is not validated."""
    doc = parse_toml(text, source)
    for key in doc:
        if key not in _TOML_TABLES:
            raise InputError(f"unknown table or key {quote(key)} (known: "
                             f"{', '.join(_TOML_TABLES)})", source)

    def lines_for(table: str, array: bool, n: int) -> list[int | None]:
        found = _header_lines(text, table, array)
        return list(found) if len(found) == n else [None] * n

    def entries(table: str) -> list[Any]:
        v = doc.get(table, [])
        if not isinstance(v, list):
            found = _header_lines(text, table, False)
            raise InputError(f"{table} must be written as [[{table}]] tables", source,
                             found[0] if found else None)
        return v

    box_entries = entries("box")
    box_lines = lines_for("box", True, len(box_entries))
    boxes, kinds = [], []
    for entry, line in zip(box_entries, box_lines, strict=True):
        t = _Toml(entry, "box", source, line)
        lo, hi = t.vector("min", 3), t.vector("max", 3)
        assert lo is not None and hi is not None
        boxes.append([lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]])
        kinds.append(t.string("kind", "wall"))

    moving_entries = entries("moving_box")
    moving_lines = lines_for("moving_box", True, len(moving_entries))
    paths = []
    moving_kinds = []
    for entry, line in zip(moving_entries, moving_lines, strict=True):
        t = _Toml(entry, "moving_box", source, line)
        size = t.vector("size", 3)
        times = t.times("times")
        mins = t.points("min", len(times))
        mode = t.string("mode", MODES[0])
        if mode not in MODES:
            t.fail(f"[moving_box]: mode must be one of {', '.join(MODES)}, got {mode!r}")
        paths.append((size, times, mins, mode))
        moving_kinds.append(t.string("kind", "moving"))
    moving = MovingBoxes.from_paths(paths, tuple(moving_kinds))

    def single(table: str, required: bool) -> _Toml | None:
        if table not in doc:
            if required:
                raise InputError(f"missing [{table}] table", source)
            return None
        found = _header_lines(text, table, False)
        return _Toml(doc[table], table, source, found[0] if len(found) == 1 else None)

    st, gt = single("start", True), single("goal", True)
    assert st is not None and gt is not None
    start = (st.number("x"), st.number("z"),
             math.radians(st.number("heading_deg", 0.0, -3600.0, 3600.0, "degrees")))
    goal = (gt.number("x"), gt.number("z"),
            gt.number("radius", defaults.goal_radius_m, 0.0, LIMITS.max_floor_m))
    sc = single("scene", False)
    name = sc.string("name", Path(source).stem) if sc else Path(source).stem
    bounds = sc.vector("bounds", 4, required=False) if sc else None
    box_arr = np.array(boxes, dtype=np.float64).reshape(-1, 6)
    if bounds is None:
        bounds = _default_bounds(box_arr, start, goal)
    _check_floor(bounds, source, sc.line if sc is not None and "bounds" in sc.data else None)

    cam_entries = entries("camera")
    cam_lines = lines_for("camera", True, len(cam_entries))
    cameras: list[Camera] = []
    for k, (entry, line) in enumerate(zip(cam_entries, cam_lines, strict=True)):
        t = _Toml(entry, "camera", source, line)
        cname = t.string("name", f"camera_{k}")
        region = t.vector("region", 4)
        assert region is not None
        pos, tgt = t.vector("position", 3, False), t.vector("target", 3, False)
        if (pos is None) != (tgt is None):
            t.fail(f"[camera] {quote(cname)}: give both position and target, or neither")
        if pos is None:
            if "fov_deg" in t.data:
                t.fail(f"[camera] {quote(cname)}: fov_deg needs position and target")
            heading = math.radians(t.number("view_heading_deg",
                                            defaults.camera_view_heading_deg, -3600.0, 3600.0,
                                            "degrees"))
            cameras.append(camera_for_region(cname, region, heading, defaults))
            continue
        if "view_heading_deg" in t.data:
            t.fail(f"[camera] {quote(cname)}: view_heading_deg is for cameras without a position")
        assert tgt is not None
        fov = (t.number("fov_deg", None, 0.0, 180.0, "degrees") if "fov_deg" in t.data
               else fov_to_cover(pos, tgt, region, defaults))
        cameras.append(Camera(cname, pos, tgt, fov, region))
    if not cameras:
        cameras = list(auto_cameras(bounds, defaults))
        cam_lines = []
    scene_line = None
    if sc is not None:
        scene_line = sc.line
    return Scene(
        name=name, boxes=box_arr, kinds=tuple(kinds), start=np.array(start),
        goal=np.array(goal),
        cameras=tuple(cameras), bounds=bounds, source=source,
        lines=SourceLines(boxes=tuple(box_lines), start=st.line, goal=gt.line,
                          cameras=tuple(cam_lines), bounds=scene_line,
                          moving=tuple(moving_lines)),
        moving=moving,
    )


def _check_floor(bounds: np.ndarray, source: str, line: int | None) -> None:
    """``InputError`` when the floor is wider or deeper than ``LIMITS.max_floor_m``: the
    planner and the autopilot lay grids over it."""
    size = max(float(bounds[2] - bounds[0]), float(bounds[3] - bounds[1]))
    if size > LIMITS.max_floor_m:
        raise InputError(f"the floor is {size:g} m across, more than the limit of "
                         f"{LIMITS.max_floor_m:g} m", source, line)


def _default_bounds(boxes: np.ndarray, start: tuple[float, float, float],
                    goal: tuple[float, float, float]) -> np.ndarray:
    """The union of box footprints, the start and the goal circle, grown by 1 m."""
    xs = [start[0], goal[0] - goal[2], goal[0] + goal[2]]
    zs = [start[1], goal[1] - goal[2], goal[1] + goal[2]]
    ok = boxes[np.all(np.isfinite(boxes), axis=1)]
    if len(ok):
        xs += [float(ok[:, 0].min()), float(ok[:, 3].max())]
        zs += [float(ok[:, 2].min()), float(ok[:, 5].max())]
    return np.array([min(xs) - 1.0, min(zs) - 1.0, max(xs) + 1.0, max(zs) + 1.0])


def scene_to_toml(scene: Scene) -> str:
    """The scene in the TOML scene format; reading it back gives the same scene."""
    out = ["[scene]", f"name = {toml_str(scene.name)}",
           f"bounds = {toml_floats(scene.bounds)}", "",
           "[start]", f"x = {toml_float(scene.start[0])}", f"z = {toml_float(scene.start[1])}",
           f"heading_deg = {toml_float(math.degrees(float(scene.start[2])))}", "",
           "[goal]", f"x = {toml_float(scene.goal[0])}", f"z = {toml_float(scene.goal[1])}",
           f"radius = {toml_float(scene.goal[2])}", ""]
    for cam in scene.cameras:
        out += ["[[camera]]", f"name = {toml_str(cam.name)}",
                f"region = {toml_floats(cam.region)}",
                f"position = {toml_floats(cam.position)}",
                f"target = {toml_floats(cam.target)}",
                f"fov_deg = {toml_float(cam.fov_deg)}", ""]
    for box, kind in zip(scene.boxes, scene.kinds, strict=True):
        out += ["[[box]]", f"min = {toml_floats(box[:3])}", f"max = {toml_floats(box[3:])}",
                f"kind = {toml_str(kind)}", ""]
    mv = scene.moving
    for m in range(mv.n_boxes):
        times, mins = mv.keys(m)
        out += ["[[moving_box]]", f"kind = {toml_str(mv.kinds[m])}",
                f"size = {toml_floats(mv.size[m])}", f"mode = {toml_str(MODES[int(mv.mode[m])])}",
                f"times = {toml_floats(times)}",
                "min = [" + ", ".join(toml_floats(p) for p in mins) + "]", ""]
    return "\n".join(out)
