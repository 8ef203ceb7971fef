"""Graph spec files (TOML): parsing, and building a ``MotionGraph`` from them.

Glossary:
- A spec names clips (built-in clips by name, or frame ranges of BVH files given relative to
  the spec file) and transitions (listed, or found automatically by boundary pose distance).
  The format is described in docs/GRAPH_FORMAT.md.
- ``frames = [a, b]`` counts the BVH file's own frames: frames ``a .. b-1`` play and frame
  ``b`` gives the end pose (where a successor starts), so ``b`` must be a frame of the file.
  After resampling to the graph's fps the range is mapped by time.
- Distances are metres, times seconds, angles degrees in the file and radians inside.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from motiontree.errors import InputError
from motiontree.graph.model import (
    Boundary,
    MotionGraph,
    Problem,
    boundary_distances,
    boundary_from_motion,
)
from motiontree.io import LIMITS, check_float, check_regular_file, parse_toml, quote, read_text
from motiontree.motion import detect_tpose, read_bvh, units
from motiontree.motion.clip import Clip, ClipSet, clip_from_motion
from motiontree.motion.skeleton import Motion


@dataclass(frozen=True)
class GraphDefaults:
    """Every default of the graph layer."""

    fps: float = 30.0  # frames per second every clip is resampled to
    scale: str | float = "auto"  # BVH length unit to metres: "auto" or a factor
    blend_s: float = 0.2  # blend length recorded on spec transitions, seconds
    auto: bool = False  # find transitions by boundary pose distance
    # Auto transitions: largest mean joint distance, metres. Within one recorded walk, frames
    # half a gait cycle apart are about 0.25 m apart, frames 1/30 s apart about 0.02 m.
    threshold_m: float = 0.05
    # Auto transitions also weigh how differently the joints move at the boundary: the mean
    # joint velocity difference (m/s) times this many seconds is added to the pose distance.
    # Without it a mid-stride walking pose passes for a standing one (built-in walk and stand
    # boundaries are 0.04 m apart in pose but 1.3 m/s apart in root speed).
    velocity_weight_s: float = 0.05
    # Built-in clips are authored to share boundary poses exactly; this absorbs float error.
    builtin_match_m: float = 0.01


DEFAULTS = GraphDefaults()


@dataclass(frozen=True)
class ClipSpec:
    """One ``[[clip]]`` table. ``number`` is its 1-based position in the file."""

    number: int
    name: str
    builtin: str | None = None
    file: str | None = None
    frames: tuple[int, int] | None = None
    tags: tuple[str, ...] | None = None
    heading_offset_deg: float = 0.0


@dataclass(frozen=True)
class TransitionSpec:
    """One ``[[transition]]`` table: each clip of ``sources`` may go to each of ``targets``."""

    number: int
    sources: tuple[str, ...]
    targets: tuple[str, ...]
    blend_s: float | None = None


@dataclass(frozen=True)
class GraphSpec:
    """A parsed spec file; ``path`` is the file as the user named it (used in messages)."""

    path: str
    base_dir: Path
    name: str
    fps: float
    scale: str | float
    blend_s: float
    clips: tuple[ClipSpec, ...]
    transitions: tuple[TransitionSpec, ...]
    auto: bool
    threshold_m: float
    velocity_weight_s: float


# ---------------------------------------------------------------------------- parsing

_GRAPH_KEYS = {"name", "fps", "scale", "blend_s"}
_CLIP_KEYS = {"name", "builtin", "file", "frames", "tags", "heading_offset_deg"}
_TRANSITION_KEYS = {"from", "to", "blend_s"}
_AUTO_KEYS = {"auto", "threshold", "velocity_weight_s"}
_TOP_KEYS = {"graph", "clip", "transition", "transitions"}


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return f"the number {value}"
    if isinstance(value, str):
        return f"the string {quote(value)}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


class _Reader:
    """Typed access to one TOML table, raising one-line ``InputError``s that name the file."""

    def __init__(self, path: str, where: str, table: Any, allowed: set[str],
                 line: int | None = None) -> None:
        self.path = path
        self.where = where
        self.line = line
        if not isinstance(table, dict):
            self.fail(f"must be a table, got {_type_name(table)}")
        self.table: dict[str, Any] = table
        unknown = sorted(set(table) - allowed)
        if unknown:
            self.fail(f"unknown key {quote(unknown[0])} (expected one of: "
                      f"{', '.join(sorted(allowed))})")

    def fail(self, message: str) -> None:
        raise InputError(f"{self.where}: {message}", path=self.path, line=self.line)

    def has(self, key: str) -> bool:
        return key in self.table

    def string(self, key: str, default: str | None = None, required: bool = False) -> str | None:
        if key not in self.table:
            if required:
                self.fail(f"missing key {key!r}")
            return default
        value = self.table[key]
        if not isinstance(value, str) or not value.strip():
            self.fail(f"{key!r} must be a non-empty string, got {_type_name(value)}")
        return value

    def number(self, key: str, default: float, minimum: float = 0.0, strict: bool = False,
               maximum: float = 1e6) -> float:
        """The number at ``key``, finite and in ``[minimum, maximum]`` (``(minimum, maximum]``
        with ``strict``)."""
        if key not in self.table:
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(f"{key!r} must be a number, got {_type_name(value)}")
        try:
            return check_float(value, repr(key), minimum, maximum, lo_open=strict)
        except InputError as exc:
            self.fail(str(exc))
            raise

    def boolean(self, key: str, default: bool) -> bool:
        if key not in self.table:
            return default
        value = self.table[key]
        if not isinstance(value, bool):
            self.fail(f"{key!r} must be true or false, got {_type_name(value)}")
        return value

    def names(self, key: str) -> tuple[str, ...]:
        """A required clip name or list of clip names."""
        if key not in self.table:
            self.fail(f"missing key {key!r}")
        value = self.table[key]
        items = [value] if isinstance(value, str) else value
        if (
            not isinstance(items, list)
            or not items
            or not all(isinstance(v, str) and v.strip() for v in items)
        ):
            self.fail(
                f"{key!r} must be a clip name or a list of clip names, got {_type_name(value)}"
            )
        return tuple(items)


def _header_lines(text: str, table: str, array: bool) -> list[int]:
    """1-based lines of the ``[table]`` (``[[table]]`` with ``array``) headers of ``text``."""
    pat = rf"^\s*\[\[\s*{table}\s*\]\]" if array else rf"^\s*\[\s*{table}\s*\]"
    rx = re.compile(pat)
    return [k for k, line in enumerate(text.splitlines(), start=1) if rx.match(line)]


def _nth_line(lines: list[int], n: int, count: int) -> int | None:
    """The line of the ``n``-th (0-based) of ``count`` tables, when the headers found agree."""
    return lines[n] if len(lines) == count else None


def parse_spec(path: str | Path, defaults: GraphDefaults = DEFAULTS) -> GraphSpec:
    """Read and check the structure of a spec file (keys, types, ranges).

    Raises ``InputError`` (one line naming the file) for an unreadable file, bad TOML, an
    unknown or missing key or a value of the wrong type. Whether the named clips and files
    exist is checked when the graph is built.
    """
    shown = str(path)
    p = Path(path)
    text = read_text(p, "graph spec file", LIMITS.max_document_bytes)
    doc = parse_toml(text, shown)

    def line_of(table: str) -> int | None:
        found = _header_lines(text, table, False)
        return found[0] if len(found) == 1 else None

    top = _Reader(shown, "spec", doc, _TOP_KEYS)
    graph = _Reader(shown, "[graph]", doc.get("graph", {}), _GRAPH_KEYS, line_of("graph"))
    name = graph.string("name", default=p.stem) or p.stem
    fps = graph.number("fps", defaults.fps, LIMITS.min_fps, maximum=LIMITS.max_fps)
    scale: str | float = defaults.scale
    if graph.has("scale"):
        value = graph.table["scale"]
        if value == "auto":
            scale = "auto"
        elif isinstance(value, str):
            graph.fail(f"'scale' must be \"auto\" or a number (metres per unit), "
                       f"got {quote(value)}")
        else:
            scale = graph.number("scale", 1.0, LIMITS.min_scale, maximum=LIMITS.max_scale)
    blend_s = graph.number("blend_s", defaults.blend_s, maximum=LIMITS.max_blend_s)

    raw_clips = doc.get("clip", [])
    if not isinstance(raw_clips, list):
        top.fail("'clip' must be an array of tables written [[clip]]")
    if not raw_clips:
        top.fail("no clips: add at least one [[clip]] table")
    clip_lines = _header_lines(text, "clip", True)
    clips = tuple(_parse_clip(shown, i + 1, t, _nth_line(clip_lines, i, len(raw_clips)))
                  for i, t in enumerate(raw_clips))

    raw_trans = doc.get("transition", [])
    if not isinstance(raw_trans, list):
        top.fail("'transition' must be an array of tables written [[transition]]")
    transitions = []
    trans_lines = _header_lines(text, "transition", True)
    for i, t in enumerate(raw_trans):
        r = _Reader(shown, f"[[transition]] #{i + 1}", t, _TRANSITION_KEYS,
                    _nth_line(trans_lines, i, len(raw_trans)))
        blend = (r.number("blend_s", -1.0, maximum=LIMITS.max_blend_s) if r.has("blend_s")
                 else None)
        transitions.append(TransitionSpec(i + 1, r.names("from"), r.names("to"), blend))

    auto = _Reader(shown, "[transitions]", doc.get("transitions", {}), _AUTO_KEYS,
                   line_of("transitions"))
    return GraphSpec(
        path=shown,
        base_dir=p.resolve().parent,
        name=name,
        fps=fps,
        scale=scale,
        blend_s=blend_s,
        clips=clips,
        transitions=tuple(transitions),
        auto=auto.boolean("auto", defaults.auto),
        threshold_m=auto.number("threshold", defaults.threshold_m, strict=True, maximum=100.0),
        velocity_weight_s=auto.number("velocity_weight_s", defaults.velocity_weight_s,
                                      maximum=100.0),
    )


def _parse_clip(path: str, number: int, table: Any, line: int | None = None) -> ClipSpec:
    label = table.get("name", table.get("builtin")) if isinstance(table, dict) else None
    where = f"[[clip]] #{number}" + (f" ({quote(label)})" if isinstance(label, str) else "")
    r = _Reader(path, where, table, _CLIP_KEYS, line)
    builtin = r.string("builtin")
    file = r.string("file")
    if builtin is not None and file is not None:
        r.fail("give either 'builtin' or 'file', not both")
    if builtin is None and file is None:
        r.fail("missing key 'builtin' or 'file' (where the clip's frames come from)")
    name = r.string("name", default=builtin, required=builtin is None)
    assert name is not None
    frames = None
    if r.has("frames"):
        if builtin is not None:
            r.fail("'frames' applies to file clips only (a built-in clip is used whole)")
        v = r.table["frames"]
        if (
            not isinstance(v, list)
            or len(v) != 2
            or not all(isinstance(x, int) and not isinstance(x, bool) for x in v)
        ):
            r.fail(f"'frames' must be two integers [first, end], got {_type_name(v)}")
        frames = (int(v[0]), int(v[1]))
        if not all(abs(x) <= LIMITS.max_frames for x in frames):
            r.fail(f"'frames' must be within +-{LIMITS.max_frames}, got {quote(v)}")
    tags = None
    if r.has("tags"):
        v = r.table["tags"]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            r.fail(f"'tags' must be a list of strings, got {_type_name(v)}")
        tags = tuple(v)
    heading = r.number("heading_offset_deg", 0.0, minimum=-3600.0, maximum=3600.0)
    return ClipSpec(number, name, builtin, file, frames, tags, heading)


# ---------------------------------------------------------------------------- building


@dataclass(frozen=True, eq=False)
class Take:
    """A BVH take ready to cut: metres, +Y up, at the graph's fps; ``file_frames`` and
    ``file_fps`` are the file's own (frame numbers in a spec count the file's frames)."""

    motion: Motion
    file_frames: int
    file_fps: float
    tpose: bool = False  # frame 0 is a converter's synthetic T-pose, not part of the take


def read_take(path: Path, scale: str | float, fps: float) -> Take:
    """Read a BVH file, convert it to metres (``scale``: metres per file unit, or
    ``"auto"`` to detect it from the performer's height) and resample it to ``fps``.

    Raises ``InputError`` for a file that cannot be read.
    """
    motion = read_bvh(path)
    if motion.n_frames < 2:
        raise InputError(f"has {motion.n_frames} frame(s); a take needs at least 2",
                         path=str(path))
    file_frames, file_fps = motion.n_frames, float(motion.fps)
    tpose = detect_tpose(motion)
    factor = units.detect_scale(motion) if scale == "auto" else float(scale)
    motion = units.to_metres(motion, factor)
    if abs(motion.fps - fps) > 1e-6:
        motion = _resample_covering(motion, fps)
    return Take(motion, file_frames, file_fps, tpose)


def _resample_covering(motion: Motion, fps: float) -> Motion:
    """``units.resample`` that keeps every result frame up to the source's last frame time.

    Resampling keeps the duration ``n / fps``, which can drop the frame at the last source
    frame's time; that frame may be a clip's end frame, so hold the last frame a little
    longer before resampling and cut the result at the last source time.
    """
    ratio = fps / motion.fps
    n_keep = int(math.floor((motion.n_frames - 1) * ratio + 1e-9)) + 1
    pad = [motion.n_frames - 1] * (math.ceil(1.0 / ratio) + 1)
    idx = np.concatenate((np.arange(motion.n_frames), pad))
    held = replace(motion, rotations=motion.rotations[idx], translations=motion.translations[idx])
    return units.resample(held, fps).frames(0, n_keep)


def build_graph(
    spec: GraphSpec, read: Callable[[Path, str | float, float], Take] | None = None
) -> tuple[MotionGraph | None, list[Problem]]:
    """Build the graph a spec describes, collecting every problem found on the way.

    Clips that fail to load are left out (and transitions naming them dropped), so one run
    reports as much as it can. Returns ``None`` for the graph when no clip loaded.
    ``read`` loads a BVH take (default ``read_take``); each file is read once per build.
    """
    read = read_take if read is None else read
    problems: list[Problem] = []

    def add(kind: str, message: str, *clips: str) -> None:
        problems.append(Problem(kind, message, "error", spec.path, tuple(clips)))

    declared: set[str] = set()
    clips: list[Clip] = []
    boundaries: list[Boundary] = []
    takes: dict[Path, Take | InputError] = {}
    for cs in spec.clips:
        if cs.name in declared:
            add("duplicate-name", f"clip name {quote(cs.name)} is used more than once", cs.name)
            continue
        declared.add(cs.name)
        try:
            if cs.builtin is not None:
                clip, bnd = _builtin_clip(cs, spec.fps)
            else:
                clip, bnd = _file_clip(cs, spec, takes, read)
        except _ClipProblem as exc:
            add(exc.kind, exc.message, cs.name)
            continue
        clips.append(clip)
        boundaries.append(bnd)
    if not clips:
        return None, problems

    clipset = ClipSet.from_clips(clips)
    loaded = {c.name: i for i, c in enumerate(clips)}
    edges: list[tuple[int, int]] = []
    blends: list[int] = []
    default_blend = round(spec.blend_s * spec.fps)
    for t in spec.transitions:
        blend = default_blend if t.blend_s is None else round(t.blend_s * spec.fps)
        ends: list[list[int]] = [[], []]
        for side, names in enumerate((t.sources, t.targets)):
            for n in names:
                if n not in declared:
                    key = "from" if side == 0 else "to"
                    add(
                        "unknown-clip",
                        f"[[transition]] #{t.number}: {key!r} names unknown clip {quote(n)}"
                        f"{_suggest(n, declared)}",
                        n,
                    )
                elif n in loaded:
                    ends[side].append(loaded[n])
        for a in ends[0]:
            for b in ends[1]:
                edges.append((a, b))
                blends.append(blend)
    if spec.auto:
        dist = boundary_distances(boundaries, spec.velocity_weight_s)
        for a, b in np.argwhere(dist < spec.threshold_m):
            edges.append((int(a), int(b)))
            blends.append(default_blend)
    graph = MotionGraph.from_edges(clipset, edges, blends, name=spec.name, source=spec.path)
    return graph, problems


class _ClipProblem(Exception):
    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind
        self.message = message


def _suggest(name: str, known: set[str] | list[str]) -> str:
    close = difflib.get_close_matches(name, sorted(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _builtin_clip(cs: ClipSpec, fps: float) -> tuple[Clip, Boundary]:
    # The procedural library (about 0.1 s to import) loads only when a built-in clip is built.
    from motiontree.motion import library

    motions = library.builtin_motions(full=True, segment_turns=True)
    if cs.builtin not in motions:
        known = sorted(motions)
        raise _ClipProblem(
            "unknown-builtin",
            f"clip {quote(cs.name)}: no built-in clip named {quote(cs.builtin)}"
            f"{_suggest(str(cs.builtin), known)}; built-in clips are: {', '.join(known)}",
        )
    motion = motions[cs.builtin]
    every = library.builtin_clips(full=True, segment_turns=True)
    base = next(c for c in every if c.name == cs.builtin)
    tags = base.tags if cs.tags is None else frozenset(cs.tags)
    heading = math.radians(cs.heading_offset_deg)
    if abs(motion.fps - fps) > 1e-6:
        motion = _resample_covering(motion, fps)
        clip = clip_from_motion(
            motion,
            0,
            motion.n_frames - 1,
            cs.name,
            sorted(tags),
            heading_offset_rad=heading,
            source=f"builtin:{cs.builtin}",
        )
    elif heading == 0.0:
        clip = replace(base, name=cs.name, tags=tags)
    else:
        clip = clip_from_motion(
            motion,
            0,
            motion.n_frames - 1,
            cs.name,
            sorted(tags),
            heading_offset_rad=heading,
            source=f"builtin:{cs.builtin}",
        )
    return clip, boundary_from_motion(motion, 0, motion.n_frames - 1, clip, heading)


def _file_clip(
    cs: ClipSpec,
    spec: GraphSpec,
    takes: dict[Path, Take | InputError],
    read: Callable[[Path, str | float, float], Take],
) -> tuple[Clip, Boundary]:
    assert cs.file is not None
    if "\0" in cs.file:
        raise _ClipProblem("bvh-read", f"clip {quote(cs.name)}: 'file' holds a NUL character")
    path = (spec.base_dir / cs.file).resolve()
    if path not in takes:
        try:
            check_regular_file(path, "BVH file")
        except InputError as exc:
            takes[path] = InputError(exc.problem, path=cs.file)
        else:
            try:
                takes[path] = read(path, spec.scale, spec.fps)
            except InputError as exc:
                takes[path] = exc
    take = takes[path]
    if isinstance(take, InputError):
        raise _ClipProblem("bvh-read", f"clip {quote(cs.name)}: {take}")
    n = take.file_frames
    # A whole take leaves out a synthetic T-pose frame; an explicit range is taken as written.
    a, b = cs.frames if cs.frames is not None else (1 if take.tpose else 0, n - 1)
    if a < 0 or b <= a:
        raise _ClipProblem(
            "empty-range",
            f"clip {quote(cs.name)}: frames [{a}, {b}] are empty: need 0 <= first < end",
        )
    if b >= n:
        raise _ClipProblem(
            "range-past-end",
            f"clip {quote(cs.name)}: frames [{a}, {b}] go past the end of {cs.file} ({n} frames, "
            f"so the end frame can be at most {n - 1})",
        )
    ratio = take.motion.fps / take.file_fps
    m = take.motion.n_frames
    start = min(round(a * ratio), m - 1)
    stop = min(round(b * ratio), m - 1)
    if stop <= start:
        raise _ClipProblem(
            "empty-range",
            f"clip {quote(cs.name)}: frames [{a}, {b}] are shorter than one frame at "
            f"{spec.fps:g} fps",
        )
    heading = math.radians(cs.heading_offset_deg)
    clip = clip_from_motion(
        take.motion,
        start,
        stop,
        cs.name,
        cs.tags or (),
        heading_offset_rad=heading,
        source=f"{cs.file}:{a}-{b}",
    )
    return clip, boundary_from_motion(take.motion, start, stop, clip, heading)


def load_graph(spec: str | Path) -> MotionGraph:
    """The graph named by ``spec``: ``"builtin:NAME"`` or the path of a TOML spec file.

    Raises ``InputError`` (one line: the file and its first hard problem) when the spec
    cannot be read or a graph cannot be built as written. Structural weaknesses (dead ends,
    clips outside the largest strongly connected component) do not stop loading; see
    ``validate_graph``.
    """
    text = str(spec)
    if text.startswith("builtin:"):
        from motiontree.graph.builtin import builtin_graph  # builtin imports this module

        return builtin_graph(text.removeprefix("builtin:"))
    graph, problems = build_graph(parse_spec(spec))
    errors = [p for p in problems if p.severity == "error"]
    if errors:
        more = (
            f" (and {len(errors) - 1} more; see 'motiontree graph check')"
            if len(errors) > 1
            else ""
        )
        raise InputError(errors[0].message + more, path=text)
    assert graph is not None
    return graph
