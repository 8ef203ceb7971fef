"""BVH motion capture files: read them into a ``Motion`` and write a ``Motion`` back.

Glossary:
- A BVH file has a ``HIERARCHY`` (nested ``ROOT``/``JOINT``/``End Site`` blocks, each with an
  ``OFFSET`` and, except End Sites, ``CHANNELS``) and a ``MOTION`` block (``Frames: N``,
  ``Frame Time: T`` seconds, then ``N`` lines with one number per declared channel).
- Joint order is the file's, depth first, so every parent comes before its children.
- End Sites become joints named ``<Parent>_End`` (``<Parent>_End2``, ... when a joint has
  several, and a ``_`` is appended while the name is taken). They have no channels and
  ``is_end_site`` True. They are written back as ``End Site`` blocks, so names are not kept.
- Rotation channels are degrees in the file and become one local unit quaternion (w, x, y, z)
  per joint and frame: the channels are applied in the order they are listed
  (``R = R_first @ R_second @ R_third``, see ``quat.quat_from_euler``).
- Position channels REPLACE the matching component of the joint's OFFSET; they are not added
  to it. That is the reading of every common tool, and the data agrees: converters that put
  the first frame's root position into the root OFFSET (the CMU conversion of IMUSim) would
  place the body twice as far away if the two were added, and files that give every joint
  position channels (Bandai Namco) repeat the OFFSET in them, so adding would double every
  bone. Translations are in the file's units (see ``units`` for metres).
- ``fps`` is ``1 / Frame Time``, snapped to the nearest whole number when within 0.01 % of it
  (files print 1/120 s as ``.0083333``, which would otherwise make 120.0005 fps).
- Axes are the file's own; the CMU conversions read here are all +Y up.

Malformed files raise ``InputError`` with the file, the line and one line of explanation.
Sizes and values are checked against ``motiontree.io.LIMITS`` before anything is allocated
from them: frames (at most the lines present, and ``max_frames``), joints, frames x joints,
OFFSETs and channel values (``max_bvh_value``) and the Frame Time.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_lines, parse_whole, quote, read_bytes, write_atomic
from motiontree.motion.quat import (
    quat_about_axis,
    quat_conj,
    quat_identity,
    quat_mul,
    quat_rotate,
    quat_to_euler,
)
from motiontree.motion.skeleton import Motion

END_SITE_SUFFIX = "_End"
CHANNEL_NAMES = (
    "Xposition",
    "Yposition",
    "Zposition",
    "Xrotation",
    "Yrotation",
    "Zrotation",
)
_CANONICAL = {name.lower(): name for name in CHANNEL_NAMES}
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
# Same grammar as the numbers BVH writers print; stricter than float(), which also takes
# "1_000", "nan" and "infinity".
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_WHOLE = re.compile(r"\d+", re.ASCII)
_FPS_SNAP_REL = 1e-4
# Frames compared with frame 0 when looking for a synthetic T-pose (about a second at 120 fps).
_TPOSE_WINDOW = 120


@dataclass
class _Node:
    name: str
    parent: int
    line: int
    is_end_site: bool = False
    offset: tuple[float, float, float] | None = None
    channels: tuple[str, ...] | None = None
    n_end_sites: int = 0
    children: list[int] = field(default_factory=list)


class _Parser:
    """One file's text turned into a ``Motion``; every error names ``source`` and a line."""

    def __init__(self, text: str, source: str) -> None:
        if "\n" not in text and "\r" in text:
            text = text.replace("\r", "\n")  # classic Mac line ends
        self.text = text
        self.source = source
        check_lines(text, source, "BVH file")
        self.lines = text.split("\n")

    def fail(self, message: str, line: int | None) -> InputError:
        return InputError(message, path=self.source, line=line)

    # -- HIERARCHY -------------------------------------------------------------------------

    def parse_hierarchy(self) -> tuple[list[_Node], int]:
        """The joints, and the index of the line holding ``MOTION``."""
        nodes: list[_Node] = []
        names: set[str] = set()
        stack: list[int] = []
        pending: int | None = None
        seen_header = False
        for i, raw in enumerate(self.lines):
            lineno = i + 1
            toks = raw.split()
            k = 0
            while k < len(toks):
                tok = toks[k]
                if not seen_header:
                    if tok != "HIERARCHY":
                        raise self.fail(f"missing HIERARCHY: the file starts with {quote(tok)}",
                                        lineno)
                    seen_header = True
                    k += 1
                    continue
                if tok in ("ROOT", "JOINT"):
                    if pending is not None:
                        raise self.fail(f"{quote(nodes[pending].name)} has no '{{'", lineno)
                    if tok == "ROOT":
                        if nodes:
                            raise self.fail("a second ROOT (one skeleton per file)", lineno)
                    elif not stack:
                        raise self.fail(
                            "JOINT outside the ROOT's braces (unbalanced braces)", lineno
                        )
                    elif nodes[stack[-1]].is_end_site:
                        raise self.fail("JOINT inside an End Site", lineno)
                    if k + 1 >= len(toks) or toks[k + 1] == "{":
                        raise self.fail(f"{tok} without a name", lineno)
                    name = toks[k + 1]
                    if name in names:
                        raise self.fail(f"joint name {quote(name)} is used twice", lineno)
                    self._check_joint_count(nodes, lineno)
                    names.add(name)
                    pending = len(nodes)
                    nodes.append(_Node(name, stack[-1] if stack else -1, lineno))
                    k += 2
                elif tok == "End":
                    if k + 1 >= len(toks) or toks[k + 1] != "Site":
                        raise self.fail("expected 'End Site'", lineno)
                    if pending is not None:
                        raise self.fail(f"{quote(nodes[pending].name)} has no '{{'", lineno)
                    if not stack:
                        raise self.fail("End Site outside the ROOT's braces", lineno)
                    parent = nodes[stack[-1]]
                    if parent.is_end_site:
                        raise self.fail("End Site inside an End Site", lineno)
                    parent.n_end_sites += 1
                    base = parent.name + END_SITE_SUFFIX
                    name = base if parent.n_end_sites == 1 else f"{base}{parent.n_end_sites}"
                    while name in names:
                        name += "_"
                    names.add(name)
                    self._check_joint_count(nodes, lineno)
                    pending = len(nodes)
                    nodes.append(_Node(name, stack[-1], lineno, is_end_site=True, channels=()))
                    k += 2
                elif tok == "{":
                    if pending is None:
                        raise self.fail("'{' without a ROOT, JOINT or End Site before it", lineno)
                    if nodes[pending].parent >= 0:
                        nodes[nodes[pending].parent].children.append(pending)
                    stack.append(pending)
                    pending = None
                    k += 1
                elif tok == "}":
                    if pending is not None:
                        raise self.fail(f"{quote(nodes[pending].name)} has no '{{'", lineno)
                    if not stack:
                        raise self.fail("unbalanced braces: '}' with no open block", lineno)
                    node = nodes[stack.pop()]
                    if node.offset is None:
                        raise self.fail(f"{quote(node.name)} has no OFFSET", lineno)
                    if node.channels is None:
                        node.channels = ()
                    k += 1
                elif tok == "OFFSET":
                    node = self._open_node(nodes, stack, pending, tok, lineno)
                    if node.offset is not None:
                        raise self.fail(f"a second OFFSET for {quote(node.name)}", lineno)
                    vals = toks[k + 1 : k + 4]
                    if len(vals) < 3 or not all(_NUMBER.fullmatch(v) for v in vals):
                        raise self.fail("OFFSET needs three numbers", lineno)
                    node.offset = (float(vals[0]), float(vals[1]), float(vals[2]))
                    if not all(abs(v) <= LIMITS.max_bvh_value for v in node.offset):
                        raise self.fail(f"OFFSET values must be within +-{LIMITS.max_bvh_value:g}"
                                        " (file units)", lineno)
                    k += 4
                elif tok == "CHANNELS":
                    node = self._open_node(nodes, stack, pending, tok, lineno)
                    if node.is_end_site:
                        raise self.fail("an End Site has no CHANNELS", lineno)
                    if node.channels is not None:
                        raise self.fail(f"a second CHANNELS for {quote(node.name)}", lineno)
                    node.channels = self._channels(toks[k + 1 :], lineno)
                    k += 2 + len(node.channels)
                elif tok == "MOTION":
                    if pending is not None or stack:
                        open_count = len(stack) + (pending is not None)
                        raise self.fail(
                            f"unbalanced braces: {open_count} block(s) still open at MOTION", lineno
                        )
                    if not nodes:
                        raise self.fail("no ROOT before MOTION", lineno)
                    if k + 1 < len(toks):
                        raise self.fail(f"unexpected {quote(toks[k + 1])} after MOTION", lineno)
                    return nodes, i
                else:
                    after_root = nodes and not stack
                    where = "after the ROOT's closing '}'" if after_root else "in HIERARCHY"
                    raise self.fail(f"unexpected {quote(tok)} {where}", lineno)
        last = self._last_line()
        if not seen_header:
            raise self.fail("missing HIERARCHY: the file is empty", last)
        if stack or pending is not None:
            raise self.fail("file ends inside HIERARCHY (truncated? unbalanced braces?)", last)
        raise self.fail("missing MOTION section", last)

    def _open_node(
        self, nodes: list[_Node], stack: list[int], pending: int | None, tok: str, lineno: int
    ) -> _Node:
        if pending is not None:
            raise self.fail(f"{tok} before the '{{' of {quote(nodes[pending].name)}", lineno)
        if not stack:
            raise self.fail(f"{tok} outside any joint block", lineno)
        return nodes[stack[-1]]

    def _check_joint_count(self, nodes: list[_Node], lineno: int) -> None:
        if len(nodes) >= LIMITS.max_joints:
            raise self.fail(f"more than the limit of {LIMITS.max_joints} joints and End Sites",
                            lineno)

    def _channels(self, rest: list[str], lineno: int) -> tuple[str, ...]:
        if not rest or not _WHOLE.fullmatch(rest[0]):
            got = quote(rest[0]) if rest else "nothing"
            raise self.fail(f"CHANNELS needs a count, got {got}", lineno)
        n = parse_whole(rest[0], "the CHANNELS count", len(CHANNEL_NAMES), source=self.source,
                        line=lineno)
        listed = rest[1 : 1 + n]
        if len(listed) < n:
            raise self.fail(f"CHANNELS says {n} but lists {len(listed)}", lineno)
        out = []
        for name in listed:
            canon = _CANONICAL.get(name.lower())
            if canon is None:
                raise self.fail(
                    f"unknown channel {quote(name)} (expected X/Y/Z + position/rotation)", lineno
                )
            if canon in out:
                raise self.fail(f"channel {canon} listed twice", lineno)
            out.append(canon)
        return tuple(out)

    def _last_line(self) -> int:
        n = len(self.lines)
        while n > 1 and not self.lines[n - 1].strip():
            n -= 1
        return n

    # -- MOTION ----------------------------------------------------------------------------

    def parse_header(self, motion_line: int) -> tuple[int, float, int]:
        """``(frames, frame_time_s, index of the first data line)`` from the lines after MOTION."""
        i = self._next_nonblank(motion_line + 1)
        if i is None:
            raise self.fail("file ends after MOTION (no 'Frames:' line)", self._last_line())
        line = self.lines[i].strip()
        if not line.startswith("Frames:"):
            raise self.fail(f"expected 'Frames: N' after MOTION, got {quote(line)}", i + 1)
        value = line[len("Frames:") :].strip()
        if not _WHOLE.fullmatch(value):
            raise self.fail(f"bad Frames: line: {quote(value)} is not a whole number", i + 1)
        n_frames = parse_whole(value, "Frames:", LIMITS.max_frames, source=self.source,
                               line=i + 1)
        # Each frame is a line of its own, so the lines left bound the frames before any
        # array is sized from the header.
        if n_frames > len(self.lines) - (i + 2):
            raise self.fail(f"'Frames: {n_frames}' but the file has only "
                            f"{max(len(self.lines) - (i + 2), 0)} lines after it (truncated?)",
                            i + 1)
        j = self._next_nonblank(i + 1)
        if j is None:
            raise self.fail("file ends after Frames: (no 'Frame Time:' line)", self._last_line())
        parts = self.lines[j].split()
        if len(parts) < 2 or parts[0] != "Frame" or not parts[1].startswith("Time:"):
            got = quote(self.lines[j].strip())
            raise self.fail(f"expected 'Frame Time: seconds', got {got}", j + 1)
        value = " ".join([parts[1][len("Time:") :]] + parts[2:]).strip()
        seconds = float(value) if _NUMBER.fullmatch(value) else 0.0
        lo, hi = LIMITS.min_frame_time_s, LIMITS.max_frame_time_s
        if not (lo <= seconds <= hi):
            raise self.fail(f"bad Frame Time: {quote(value)} (need {lo:g} to {hi:g} seconds)",
                            j + 1)
        return n_frames, seconds, j + 1

    def _next_nonblank(self, i: int) -> int | None:
        while i < len(self.lines):
            if self.lines[i].strip():
                return i
            i += 1
        return None

    def parse_values(self, first: int, n_frames: int, n_channels: int) -> np.ndarray:
        """The motion lines from line index ``first`` as ``(n_frames, n_channels)`` float64."""
        if n_channels == 0:
            # A skeleton without channels has empty motion lines, which cannot be counted.
            n_frames = 0
        values = self._values_fast(first, n_frames, n_channels)
        if values is None:
            values = self._values_checked(first, n_frames, n_channels)
        return values

    def _values_fast(self, first: int, n_frames: int, n_channels: int) -> np.ndarray | None:
        """All numbers in one numpy call; ``None`` when anything looks off (then the slow path
        finds and reports it)."""
        if n_frames == 0 or n_channels == 0:
            return None
        start = sum(len(line) + 1 for line in self.lines[:first])
        data = self.text[start:].encode("utf-8")
        b = np.frombuffer(data, dtype=np.uint8)
        space = (b == 32) | ((b >= 9) & (b <= 13))
        token_start = ~space
        token_start[1:] &= space[:-1]
        # Tokens on each line: differences of the token count before each newline.
        before_nl = np.searchsorted(np.flatnonzero(token_start), np.flatnonzero(b == 10))
        counts = np.diff(before_nl, prepend=0, append=int(token_start.sum()))
        filled = counts[counts > 0]
        if len(filled) != n_frames or np.any(filled != n_channels):
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                flat = np.fromstring(data, dtype=np.float64, sep=" ")
            except (ValueError, DeprecationWarning):
                return None
        if flat.size != n_frames * n_channels or not np.all(np.abs(flat) <= LIMITS.max_bvh_value):
            return None
        return flat.reshape(n_frames, n_channels)

    def _values_checked(self, first: int, n_frames: int, n_channels: int) -> np.ndarray:
        out = np.empty((n_frames, n_channels), dtype=np.float64)
        row = 0
        for i in range(first, len(self.lines)):
            toks = self.lines[i].split()
            if not toks:
                continue
            lineno = i + 1
            if row == n_frames:
                raise self.fail(f"more motion lines than 'Frames: {n_frames}'", lineno)
            if len(toks) != n_channels:
                hint = " (file truncated?)" if i == self._last_line() - 1 else ""
                raise self.fail(
                    f"expected {n_channels} numbers (one per channel), got {len(toks)}{hint}",
                    lineno,
                )
            for col, tok in enumerate(toks):
                if not _NUMBER.fullmatch(tok):
                    raise self.fail(f"{quote(tok, 20)} is not a number (value {col + 1})", lineno)
            out[row] = [float(t) for t in toks]
            if not np.all(np.abs(out[row]) <= LIMITS.max_bvh_value):
                raise self.fail(f"a value is out of range (not within "
                                f"+-{LIMITS.max_bvh_value:g})", lineno)
            row += 1
        if row < n_frames:
            raise self.fail(
                f"file ends after {row} of {n_frames} frames (truncated?)", self._last_line()
            )
        return out


def parse_bvh(data: bytes | str, source: str = "<bvh>", drop_tpose: bool = False) -> Motion:
    """A ``Motion`` from the bytes (UTF-8) or text of a BVH file; ``source`` names it in errors.

    See ``read_bvh``. Raises ``InputError`` for anything malformed.
    """
    if isinstance(data, bytes):
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            line = data.count(b"\n", 0, exc.start) + 1
            raise InputError(
                f"not UTF-8 text (byte 0x{data[exc.start]:02x})", path=source, line=line
            ) from None
    else:
        text = data.removeprefix("\ufeff")
    parser = _Parser(text, source)
    nodes, motion_line = parser.parse_hierarchy()
    n_frames, frame_time, first = parser.parse_header(motion_line)
    n_channels = sum(len(n.channels or ()) for n in nodes)
    if n_frames * len(nodes) > LIMITS.max_joint_frames:
        raise InputError(f"{n_frames} frames of {len(nodes)} joints are more than the limit of "
                         f"{LIMITS.max_joint_frames} joint poses", path=source, line=first)
    values = parser.parse_values(first, n_frames, n_channels)
    if n_channels == 0:
        values = np.zeros((n_frames, 0))
    stem = Path(source).stem if source != "<bvh>" else ""
    motion = _motion_from_values(nodes, values, frame_time, stem)
    if drop_tpose and detect_tpose(motion):
        motion = motion.frames(1, motion.n_frames)
    return motion


def read_bvh(path: str | Path, drop_tpose: bool = False) -> Motion:
    """Read a BVH file (see the module glossary for conventions).

    ``drop_tpose``: drop frame 0 when it is a converter's synthetic T-pose (``detect_tpose``);
    a file without one is returned whole. Raises ``InputError`` for a missing, unreadable or
    malformed file (message names the file and line).
    """
    path = Path(path)
    data = read_bytes(path)
    return parse_bvh(data, source=str(path), drop_tpose=drop_tpose)


def _motion_from_values(
    nodes: list[_Node], values: np.ndarray, frame_time: float, name: str
) -> Motion:
    n_frames = values.shape[0]
    n_joints = len(nodes)
    offsets = np.array([n.offset for n in nodes], dtype=np.float64)
    translations = np.repeat(offsets[None], n_frames, axis=0)
    rotations = quat_identity((n_frames, n_joints))
    # Joints sharing a rotation order are converted in one call.
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    col = 0
    for j, node in enumerate(nodes):
        rot_cols: list[int] = []
        order = ""
        for ch in node.channels or ():
            axis = _AXIS_INDEX[ch[0]]
            if ch.endswith("position"):
                translations[:, j, axis] = values[:, col]
            else:
                rot_cols.append(col)
                order += ch[0]
            col += 1
        if len(order) == 3:
            joints, cols = by_order.setdefault(order, ([], []))
            joints.append(j)
            cols.append(rot_cols)
        elif order:
            q = quat_about_axis(order[0], np.deg2rad(values[:, rot_cols[0]]))
            for axis_name, c in zip(order[1:], rot_cols[1:], strict=True):
                q = quat_mul(q, quat_about_axis(axis_name, np.deg2rad(values[:, c])))
            rotations[:, j] = q
    for order, (joints, cols) in by_order.items():
        rotations[:, joints] = _euler_deg_to_quat(values, np.array(cols), order)
    fps = 1.0 / frame_time
    if abs(fps - round(fps)) <= _FPS_SNAP_REL * fps:
        fps = float(round(fps))
    return Motion(
        joint_names=[n.name for n in nodes],
        parents=np.array([n.parent for n in nodes], dtype=np.int64),
        offsets=offsets,
        channels=[tuple(n.channels or ()) for n in nodes],
        fps=fps,
        rotations=rotations,
        translations=translations,
        is_end_site=np.array([n.is_end_site for n in nodes], dtype=bool),
        name=name,
    )


def _euler_deg_to_quat(values: np.ndarray, cols: np.ndarray, order: str) -> np.ndarray:
    """Quaternions ``(F, G, 4)`` for the angle columns ``cols (G, 3)`` (degrees) of ``values``.

    Same result as ``quat_from_euler`` (its test oracle), but works on contiguous per-component
    arrays, which is several times faster on long takes.
    """
    half = np.deg2rad(0.5 * np.moveaxis(values[:, cols], -1, 0))  # (3, F, G)
    c, s = np.cos(half), np.sin(half)
    zero = np.zeros_like(c[0])
    q = [c[0], zero, zero, zero]
    q[1 + _AXIS_INDEX[order[0]]] = s[0]
    for k in (1, 2):
        # Right-multiply by the rotation about one axis: r = (c, s e_axis).
        a = _AXIS_INDEX[order[k]]
        w, v = q[0], q[1:]
        ck, sk = c[k], s[k]
        b, d = (a + 1) % 3, (a + 2) % 3
        new_v = [vi * ck for vi in v]
        new_v[a] = new_v[a] + w * sk
        # v x (s e_a): component b gets +v_d s, component d gets -v_b s.
        new_v[b] = new_v[b] + v[d] * sk
        new_v[d] = new_v[d] - v[b] * sk
        q = [w * ck - v[a] * sk, *new_v]
    return np.stack(q, axis=-1)


def detect_tpose(motion: Motion) -> bool:
    """Whether frame 0 is a converter's synthetic T-pose rather than captured motion.

    What is detected: most joints that are rotated in frame 1 have exactly the identity
    rotation in frame 0 (all their channels are 0), and frame 0 differs from frame 1 far more
    than neighbouring frames differ from each other. The CMU MotionBuilder conversion adds
    such a frame (legs and arms a few whole degrees off, everything else zero).
    """
    if motion.n_frames < 3:
        return False
    animated = np.array([any(c.endswith("rotation") for c in ch) for ch in motion.channels])
    if not np.any(animated):
        return False
    q = motion.rotations[: _TPOSE_WINDOW + 2, animated]
    angle = 2.0 * np.arccos(np.clip(np.abs(q[..., 0]), 0.0, 1.0))  # (F', Ja)
    moved = angle[1] > 1e-6
    if moved.sum() < 3:
        return False
    reset = moved & (angle[0] < 1e-9)
    if reset.sum() < 0.5 * moved.sum():
        return False
    step = 2.0 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=-1)), 0.0, 1.0))
    jump = step.mean(axis=1)  # (F'-1,) mean joint rotation change between frames
    return bool(jump[0] > 5.0 * np.median(jump[1:]) + 1e-9)


def format_bvh(motion: Motion) -> str:
    """The BVH text of ``motion``: joints depth first, each joint's channels in its own order.

    Values are printed with 10 significant digits, enough for rotations and positions to read
    back within 1e-6. Only what the channels can express is written: a joint's translation
    comes from its position channels (else its OFFSET), and a joint with fewer than three
    rotation channels keeps only the part of its rotation about those axes. Raises
    ``ValueError`` for a motion that is not one skeleton tree.
    """
    parents = np.asarray(motion.parents)
    n_joints = motion.n_joints
    if len(motion.channels) != n_joints or motion.offsets.shape != (n_joints, 3):
        raise ValueError("motion channels/offsets do not match its joints")
    roots = np.flatnonzero(parents < 0)
    if len(roots) != 1:
        raise ValueError(f"a BVH file holds one skeleton; this motion has {len(roots)} roots")
    children: list[list[int]] = [[] for _ in range(n_joints)]
    for j in range(n_joints):
        if parents[j] >= 0:
            if parents[j] >= j:
                raise ValueError("parents must come before their children")
            children[int(parents[j])].append(j)
    out: list[str] = ["HIERARCHY"]
    order: list[int] = []

    def num(x: float) -> str:
        return repr(float(x))

    def emit(j: int, depth: int) -> None:
        pad = "\t" * depth
        off = " ".join(num(v) for v in motion.offsets[j])
        if motion.is_end_site[j]:
            if children[j]:
                raise ValueError(f"End Site {motion.joint_names[j]!r} has children")
            out.extend([f"{pad}End Site", f"{pad}{{", f"{pad}\tOFFSET {off}", f"{pad}}}"])
            return
        kind = "ROOT" if parents[j] < 0 else "JOINT"
        chans = motion.channels[j]
        out.extend([f"{pad}{kind} {motion.joint_names[j]}", f"{pad}{{", f"{pad}\tOFFSET {off}"])
        out.append(f"{pad}\tCHANNELS {len(chans)}" + "".join(" " + c for c in chans))
        order.append(j)
        for c in children[j]:
            emit(c, depth + 1)
        out.append(f"{pad}}}")

    emit(int(roots[0]), 0)
    columns = [_channel_values(motion, j) for j in order]
    table = np.concatenate(columns, axis=1) if columns else np.zeros((motion.n_frames, 0))
    out.extend(["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {1.0 / motion.fps:.10g}"])
    if table.shape[1]:
        row = " ".join(["%.10g"] * table.shape[1])
        out.extend(row % tuple(r) for r in table.tolist())
    else:
        out.extend("" for _ in range(motion.n_frames))
    return "\n".join(out) + "\n"


def _channel_values(motion: Motion, j: int) -> np.ndarray:
    """Joint ``j``'s channel values ``(F, n_channels)`` in file units and degrees."""
    chans = motion.channels[j]
    cols = np.empty((motion.n_frames, len(chans)), dtype=np.float64)
    rot_order = "".join(c[0] for c in chans if c.endswith("rotation"))
    if rot_order:
        euler = np.rad2deg(_angles(motion.rotations[:, j], rot_order))
    k = 0
    for c, ch in enumerate(chans):
        if ch.endswith("position"):
            cols[:, c] = motion.translations[:, j, _AXIS_INDEX[ch[0]]]
        else:
            cols[:, c] = euler[:, k]
            k += 1
    return cols


def _angles(q: np.ndarray, order: str) -> np.ndarray:
    """Angles ``(F, len(order))`` radians about the axes of ``order`` composing to ``q (F, 4)``.

    Three axes: ``quat_to_euler``. Fewer: solved so that rotations the axes can express come
    back exactly; anything else is projected onto them.
    """
    if len(order) == 3:
        return quat_to_euler(q, order)
    a = _AXIS_INDEX[order[0]]
    first = 2.0 * np.arctan2(q[:, 1 + a], q[:, 0])
    if len(order) == 1:
        return first[:, None]
    # R = R_a(alpha) R_b(beta) leaves R e_b = cos(alpha) e_b + sin(alpha) (e_a x e_b).
    b = _AXIS_INDEX[order[1]]
    e_a, e_b = np.eye(3)[a], np.eye(3)[b]
    v = quat_rotate(q, e_b)
    alpha = np.arctan2(v @ np.cross(e_a, e_b), v @ e_b)
    rest = quat_mul(quat_conj(quat_about_axis(order[0], alpha)), q)
    beta = 2.0 * np.arctan2(rest[:, 1 + b], rest[:, 0])
    return np.stack((alpha, beta), axis=-1)


def write_bvh(motion: Motion, path: str | Path) -> None:
    """Write ``motion`` to ``path`` as BVH (see ``format_bvh``), atomically, replacing a
    regular file there; ``InputError`` if it cannot (see ``motiontree.io.write_atomic``)."""
    write_atomic(path, format_bvh(motion), force=True)
