"""The hostile-input corpus: every reader's files mutated, and malformed options, as command
lines of the real program.

A ``Case`` is a command line with the files it needs; ``{d}`` in an argument is the case's
own folder. ``expect`` says what the program must do: ``"error"`` (exit code 2 and one
``error:`` line, or the usual usage message for a malformed option) or ``"any"`` (that, or
exit 0 for an input the mutation left valid). Every case is deterministic.

Bases: the shared CMU BVH takes and Moving AI maps and scenarios (``shared/data``, when
present) and the project's own formats (TOML scenes, ASCII mazes, graph specs, command logs,
choice statistics) written here.
"""

from __future__ import annotations

import json
import os
import random
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from fuzz.mutations import GENERIC, Mutation, mutate_all, replace_number, sub

#: Special files a case may ask for (created by ``materialize``), by kind.
SPECIAL_KINDS = ("fifo", "dir", "devnull", "devzero", "devfull", "regular_parent")


@dataclass(frozen=True)
class Case:
    """One command line of the corpus (see the module docstring)."""

    name: str  # reader/what was done/base
    reader: str
    argv: tuple[str, ...]
    files: dict[str, bytes] = field(default_factory=dict)
    expect: str = "any"
    special: tuple[tuple[str, str], ...] = ()  # (kind, relative path)

    def materialize(self, folder: Path) -> list[str]:
        """Write the case's files into ``folder`` and return its command line."""
        for rel, data in self.files.items():
            p = folder / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        for kind, rel in self.special:
            p = folder / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            if kind == "fifo":
                os.mkfifo(p)
            elif kind == "dir":
                p.mkdir(exist_ok=True)
            elif kind == "regular_parent":
                p.write_bytes(b"a file, not a folder\n")
            else:
                p.symlink_to({"devnull": "/dev/null", "devzero": "/dev/zero",
                              "devfull": "/dev/full"}[kind])
        return [a.replace("{d}", str(folder)) for a in self.argv]


# ---------------------------------------------------------------------------- bases

TINY_BVH = b"""HIERARCHY
ROOT hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 10 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 0 5 0 0 1 0
2 90 0 0 10 0 0 2 0
"""

SPEC_BUILTIN = b"""[graph]
name = "fuzz"
fps = 30
blend_s = 0.2

[[clip]]
builtin = "idle"

[[clip]]
builtin = "walk"
tags = ["walk"]

[[clip]]
name = "walk_again"
builtin = "walk"
heading_offset_deg = 10.0

[[transition]]
from = ["idle", "walk"]
to = ["walk", "idle", "walk_again"]
blend_s = 0.1

[[transition]]
from = "walk_again"
to = "idle"
"""

SPEC_FILE = b"""[graph]
name = "takes"
fps = 30
scale = "auto"

[[clip]]
name = "a"
file = "take.bvh"
frames = [0, 20]

[[clip]]
name = "b"
file = "take.bvh"
frames = [20, 39]

[[transition]]
from = "a"
to = "b"

[transitions]
auto = true
threshold = 0.5
velocity_weight_s = 0.05
"""

SCENE_TOML = b"""[scene]
name = "two rooms"
bounds = [0.0, 0.0, 12.0, 8.0]

[start]
x = 1.5
z = 1.5
heading_deg = 90

[goal]
x = 10.5
z = 6.5
radius = 1.0

[[box]]
min = [6.0, 0.0, 0.0]
max = [6.5, 2.5, 5.0]
kind = "wall"

[[box]]
min = [8.0, 1.25, 5.0]
max = [8.3, 1.45, 8.0]
kind = "beam"

[[camera]]
name = "left room"
region = [0.0, 0.0, 6.0, 8.0]
position = [-2.0, 6.0, 4.0]
target = [3.0, 0.0, 4.0]
fov_deg = 60

[[camera]]
name = "right room"
region = [6.0, 0.0, 12.0, 8.0]
view_heading_deg = -90
"""

MAZE = b"""# name: fuzz maze
# cell: 1.5
# wall_height: 2.5
# heading: 90
# goal_radius: 0.6
##########
#S...#...#
#.##.#.#.#
#..b.t.#G#
##########
"""

MAZE_PLAIN = b"""#######
#S  lp#
# ### #
#    G#
#######
"""


def command_log(n: int = 10, dt: float = 1.0 / 30.0) -> bytes:
    """A valid command log of ``n`` records."""
    out = []
    for i in range(n):
        rec = {"frame": i, "t": i * dt, "command": [0.0, 1.0 if i > 2 else 0.0],
               "keys": ["up"] if i > 2 else [], "camera": "cam_0"}
        out.append(json.dumps(rec))
    return ("\n".join(out) + "\n").encode()


def stats_file() -> bytes:
    """A valid choice statistics file for the built-in graph."""
    from motiontree.graph import load_graph
    from motiontree.planner import ChoiceStats

    names = load_graph("builtin:default").names
    records = [(1.0, 1.0, names[0], names[5]), (3.0, 2.0, names[5], names[5]),
               (5.0, 4.0, names[5], names[1])]
    stats = ChoiceStats.from_choices(records, names, (-10.0, -10.0, 10.0, 10.0), 2.0)
    doc = {
        "format": "motiontree-choice-stats", "version": 1, "clips": list(names),
        "origin": stats.origin.tolist(), "cell_m": stats.cell_m, "shape": stats.shape.tolist(),
        "smoothing": stats.smoothing,
        "cells": {str(i): {names[j]: float(v) for j, v in enumerate(row) if v}
                  for i, row in enumerate(stats.cell_counts) if row.any()},
        "transitions": {names[i]: {names[j]: float(v) for j, v in enumerate(row) if v}
                        for i, row in enumerate(stats.trans_counts) if row.any()},
    }
    return json.dumps(doc, indent=1).encode()


def deep(open_: str, close: str, depth: int, inner: str = "1") -> str:
    return open_ * depth + inner + close * depth


def nested_joints(depth: int) -> bytes:
    """A BVH of ``depth`` joints, each inside the one before."""
    head = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for i in range(1, depth):
        head += [f"JOINT j{i}", "{", "OFFSET 0 1 0", "CHANNELS 1 Zrotation"]
    head += ["}"] * depth
    values = " ".join(["0"] * (3 + depth - 1))
    return ("\n".join(head + ["MOTION", "Frames: 2", "Frame Time: 0.1", values, values])
            + "\n").encode()


# ---------------------------------------------------------------------------- readers


def _mutated(reader: str, base_name: str, data: bytes, rel: str, argv: tuple[str, ...],
             specific: dict[str, tuple[Mutation, str]], seed: int, repeats: int = 2,
             extra_files: dict[str, bytes] | None = None) -> Iterator[Case]:
    """The generic mutations (expect ``any``) and ``specific`` ones (name: (mutation,
    expect)) of ``data``, written at ``rel``, with command line ``argv``."""
    files = dict(extra_files or {})
    yield Case(f"{reader}/valid/{base_name}", reader, argv, {**files, rel: data}, "ok")
    for name, out in mutate_all(data, GENERIC, seed, repeats):
        yield Case(f"{reader}/{name}/{base_name}", reader, argv, {**files, rel: out}, "any")
    for name, (m, expect) in specific.items():
        out = m(data, random.Random(f"{seed}:{name}"))
        if out is None:
            continue
        yield Case(f"{reader}/{name}/{base_name}", reader, argv, {**files, rel: out}, expect)


def _special_cases(reader: str, argv_of: str, rel: str, argv: tuple[str, ...],
                   files: dict[str, bytes] | None = None) -> Iterator[Case]:
    """The file at ``rel`` replaced by a FIFO, a folder, /dev/null, /dev/zero, a path below a
    regular file, and a missing file."""
    for kind in ("fifo", "dir", "devnull", "devzero"):
        yield Case(f"{reader}/{kind}/{argv_of}", reader, argv, dict(files or {}), "error",
                   ((kind, rel),))
    yield Case(f"{reader}/below_a_file/{argv_of}", reader,
               tuple(a.replace(f"{{d}}/{rel}", f"{{d}}/plain/{rel}") for a in argv),
               dict(files or {}), "error", (("regular_parent", "plain"),))
    yield Case(f"{reader}/missing/{argv_of}", reader, argv, dict(files or {}), "error")


def bvh_cases(data_dir: Path | None) -> Iterator[Case]:
    bases = {"tiny": TINY_BVH}
    if data_dir is not None:
        for n in ("16_35_run_jog_snu30", "16_41_run_jog_90deg_left_turn_snu30",
                  "16_08_run_jog_sudden_stop_snu30"):
            p = data_dir / "cmu_bvh" / f"{n}.bvh"
            if p.is_file():
                bases[n] = p.read_bytes()
    frames = rb"^(Frames:)\s*\d+"
    specific: dict[str, tuple[Mutation, str]] = {
        "frames_huge": (sub(frames, rb"\1 10000000"), "error"),
        "frames_googol": (sub(frames, rb"\1 1" + b"0" * 100), "error"),
        "frames_5000_digits": (sub(frames, rb"\1 " + b"9" * 5000), "error"),
        "frames_zero": (sub(frames, rb"\1 0"), "error"),
        "frames_negative": (sub(frames, rb"\1 -1"), "error"),
        "frames_float": (sub(frames, rb"\1 1e3"), "error"),
        "frames_one_more": (sub(rb"^(Frames:)\s*(\d+)", rb"\1 \g<2>0"), "error"),
        "frame_time_zero": (sub(rb"^(Frame Time:).*$", rb"\1 0"), "error"),
        "frame_time_negative": (sub(rb"^(Frame Time:).*$", rb"\1 -0.03"), "error"),
        "frame_time_nan": (sub(rb"^(Frame Time:).*$", rb"\1 nan"), "error"),
        "frame_time_huge": (sub(rb"^(Frame Time:).*$", rb"\1 1e300"), "error"),
        "frame_time_tiny": (sub(rb"^(Frame Time:).*$", rb"\1 1e-300"), "error"),
        "frame_time_word": (sub(rb"^(Frame Time:).*$", rb"\1 fast"), "error"),
        "offset_huge": (sub(rb"OFFSET\s+\S+", b"OFFSET 1e300"), "error"),
        "offset_every_huge": (sub(rb"OFFSET\s+\S+", b"OFFSET 1e300", 0), "error"),
        "offset_nan": (sub(rb"OFFSET\s+\S+", b"OFFSET nan"), "error"),
        "offset_short": (sub(rb"(OFFSET\s+\S+\s+\S+)\s+\S+", rb"\1"), "error"),
        "channels_6_to_5": (sub(rb"CHANNELS 6", b"CHANNELS 5"), "error"),
        "channels_3_to_2": (sub(rb"CHANNELS 3", b"CHANNELS 2"), "error"),
        "channels_3_to_4": (sub(rb"CHANNELS 3", b"CHANNELS 4"), "error"),
        "channels_99": (sub(rb"CHANNELS 3", b"CHANNELS 99"), "error"),
        "channels_30_digits": (sub(rb"CHANNELS 3", b"CHANNELS " + b"9" * 30), "error"),
        "channels_5000_digits": (sub(rb"CHANNELS 3", b"CHANNELS " + b"9" * 5000), "error"),
        "channel_unknown": (sub(rb"Zrotation", b"Wrotation"), "error"),
        "channel_twice": (sub(rb"Xrotation", b"Zrotation"), "error"),
        "root_twice": (sub(rb"^MOTION", b"ROOT again\n{\nOFFSET 0 0 0\n}\nMOTION"), "error"),
        "no_motion": (sub(rb"^MOTION", b"MOTON"), "error"),
        "no_hierarchy": (sub(rb"^HIERARCHY", b"HIERARCHIE"), "error"),
        "brace_missing": (sub(rb"^\s*\}\s*$", b""), "error"),
        "brace_extra": (sub(rb"^(\s*)\{", rb"\1{\n{"), "error"),
        "value_nan": (sub(rb"(Frame Time:.*\n\S+)", rb"\1 nan"), "error"),
        "value_huge": (sub(rb"(Frame Time:.*\n)\S+", rb"\g<1>1e308"), "error"),
        "value_every_huge": (lambda d, r: _every_value(d, b"1e308"), "error"),
        "value_every_1e300": (lambda d, r: _every_value(d, b"1e300"), "error"),
        "value_word": (sub(rb"(Frame Time:.*\n)\S+", rb"\g<1>1.2.3"), "error"),
        "value_hex": (sub(rb"(Frame Time:.*\n)\S+", rb"\g<1>0x10"), "error"),
        "value_missing": (sub(rb"(Frame Time:.*\n.*)\s\S+$", rb"\1"), "error"),
        "value_extra_line": (lambda d, r: d.rstrip(b"\n") + b"\n" + d.rstrip(b"\n")
                             .rsplit(b"\n", 1)[-1] + b"\n", "error"),
        "all_numbers_nan": (replace_number(b"nan", every=True), "error"),
        "joint_name_huge": (sub(rb"JOINT \S+", b"JOINT " + b"n" * 1_000_000), "any"),
        "joint_name_twice": (sub(rb"(JOINT )\S+", rb"\1hips", 0), "error"),
        "blank_lines_many": (sub(rb"^MOTION", b"\n" * 200_000 + b"MOTION"), "any"),
    }
    for i, (name, data) in enumerate(bases.items()):
        yield from _mutated("bvh", name, data, "take.bvh", ("bvh", "info", "{d}/take.bvh"),
                            specific, seed=100 + i, repeats=2 if name == "tiny" else 1)
    yield Case("bvh/deep_nesting_900", "bvh", ("bvh", "info", "{d}/take.bvh"),
               {"take.bvh": nested_joints(900)}, "ok")
    yield Case("bvh/deep_nesting_5000", "bvh", ("bvh", "info", "{d}/take.bvh"),
               {"take.bvh": nested_joints(5000)}, "error")
    yield Case("bvh/end_sites_5000", "bvh", ("bvh", "info", "{d}/take.bvh"),
               {"take.bvh": TINY_BVH.replace(b"\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 10 0\n\t\t}\n",
                                             b"End Site\n{\nOFFSET 0 1 0\n}\n" * 5000)},
               "error")
    yield Case("bvh/frames_10M_40_lines", "bvh", ("bvh", "info", "{d}/take.bvh"),
               {"take.bvh": TINY_BVH.replace(b"Frames: 3", b"Frames: 10000000")}, "error")
    yield Case("bvh/frames_1M_of_nothing", "bvh", ("bvh", "info", "{d}/take.bvh"),
               {"take.bvh": TINY_BVH.replace(b"Frames: 3", b"Frames: 1000000")
                + b"\n" * 1_000_000}, "error")
    yield from _special_cases("bvh", "info", "take.bvh", ("bvh", "info", "{d}/take.bvh"))
    # Takes read by graph build.
    build = ("graph", "build", "{d}/take.bvh", "--out", "{d}/graph.toml")
    for name, data in (("zero_frames", TINY_BVH.replace(b"Frames: 3", b"Frames: 0")
                        .split(b"0 90 0")[0]),
                       ("one_frame", TINY_BVH.replace(b"Frames: 3", b"Frames: 1")
                        .rsplit(b"\n1 90", 1)[0] + b"\n"),
                       ("truncated", TINY_BVH[:200]),
                       ("frames_huge", TINY_BVH.replace(b"Frames: 3", b"Frames: 10000000")),
                       ("frame_time_huge", TINY_BVH.replace(b"0.0333333", b"1e300")),
                       ("offset_huge", TINY_BVH.replace(b"OFFSET 0 10 0", b"OFFSET 0 1e300 0")),
                       ("root_1e308", _every_value(TINY_BVH, b"1e308") or b"")):
        yield Case(f"bvh/build_{name}", "bvh", build, {"take.bvh": data}, "error")
    yield from _special_cases("bvh", "build", "take.bvh", build)


def _every_value(data: bytes, value: bytes) -> bytes | None:
    """Every number after the Frame Time line replaced by ``value``."""
    head, sep, rest = data.partition(b"Frame Time:")
    if not sep:
        return None
    line, nl, values = rest.partition(b"\n")
    replaced = replace_number(value, every=True)(values, random.Random(0))
    return None if replaced is None else head + sep + line + nl + replaced


def spec_cases(data_dir: Path | None) -> Iterator[Case]:
    check = ("graph", "check", "{d}/graph.toml")

    def graph_key(key: str, value: str) -> Mutation:
        return sub(rb"^\[graph\]$", b"[graph]\n" + f"{key} = {value}".encode())

    specific: dict[str, tuple[Mutation, str]] = {}
    for key, values in (("fps", ("0", "-1", "1e9", "1e-9", "nan", "inf", "'fast'", "true",
                                 "1e300")),
                        ("blend_s", ("1e300", "nan", "-1", "-inf", "1e9")),
                        ("scale", ("1e300", "0", "-1", "'big'", "nan", "1e-300"))):
        for v in values:
            specific[f"{key}_{v.strip(chr(39))}"] = (
                sub(rb"^" + key.encode() + rb" = .*$", f"{key} = {v}".encode())
                if key != "scale" else graph_key(key, v), "error")
    specific.update({
        "unknown_graph_key": (graph_key("speed", "3"), "error"),
        "transition_blend_huge": (sub(rb"blend_s = 0.1", b"blend_s = 1e300"), "error"),
        "transition_blend_nan": (sub(rb"blend_s = 0.1", b"blend_s = nan"), "error"),
        "heading_nan": (sub(rb"heading_offset_deg = .*", b"heading_offset_deg = nan"), "error"),
        "heading_huge": (sub(rb"heading_offset_deg = .*", b"heading_offset_deg = 1e300"),
                         "error"),
        "deep_array_10000": (sub(rb"tags = .*", b"tags = " + deep("[", "]", 10000).encode()),
                             "error"),
        "deep_array_500": (sub(rb"tags = .*", b"tags = " + deep("[", "]", 500).encode()),
                           "error"),
        "deep_inline_table": (sub(rb"tags = .*", b"tags = " + deep("{a=", "}", 3000).encode()),
                              "error"),
        "name_huge": (sub(rb'name = "fuzz"', b'name = "' + b"n" * 2_000_000 + b'"'), "any"),
        "unknown_clip": (sub(rb'to = "idle"', b'to = "idel"'), "error"),
        "clip_as_table": (sub(rb"\[\[clip\]\]", b"[clip]"), "error"),
        "unclosed_string_at_end": (lambda d, r: d + b'\nname2 = "open', "error"),
        "unclosed_array_at_end": (lambda d, r: d + b"\nx = [1, 2", "error"),
    })
    yield from _mutated("spec", "builtin", SPEC_BUILTIN, "graph.toml", check, specific, 200)
    take = TINY_BVH
    if data_dir is not None and (data_dir / "cmu_bvh" / "16_35_run_jog_snu30.bvh").is_file():
        take = (data_dir / "cmu_bvh" / "16_35_run_jog_snu30.bvh").read_bytes()
    file_specific: dict[str, tuple[Mutation, str]] = {
        "frames_huge": (sub(rb"frames = \[0, 20\]", b"frames = [0, 10000000000]"), "error"),
        "frames_googol": (sub(rb"frames = \[0, 20\]", b"frames = [0, " + b"9" * 400 + b"]"),
                          "error"),
        "frames_negative": (sub(rb"frames = \[0, 20\]", b"frames = [-5, 20]"), "error"),
        "frames_float": (sub(rb"frames = \[0, 20\]", b"frames = [0.5, 20]"), "error"),
        "frames_nan": (sub(rb"frames = \[0, 20\]", b"frames = [nan, 20]"), "error"),
        "threshold_nan": (sub(rb"threshold = 0.5", b"threshold = nan"), "error"),
        "threshold_huge": (sub(rb"threshold = 0.5", b"threshold = 1e300"), "error"),
        "velocity_weight_inf": (sub(rb"velocity_weight_s = 0.05", b"velocity_weight_s = inf"),
                                "error"),
        "file_nul": (sub(rb'file = "take.bvh"', b'file = "take\\\\u0000.bvh"'), "error"),
        "file_absolute_dev_null": (sub(rb'file = "take.bvh"', b'file = "/dev/null"', 0),
                                   "error"),
        "file_dev_zero": (sub(rb'file = "take.bvh"', b'file = "/dev/zero"', 0), "error"),
        "file_folder": (sub(rb'file = "take.bvh"', b'file = "."', 0), "error"),
        "file_missing": (sub(rb'file = "take.bvh"', b'file = "gone.bvh"', 0), "error"),
    }
    yield from _mutated("spec", "file", SPEC_FILE, "graph.toml", check, file_specific, 201,
                        repeats=1, extra_files={"take.bvh": take})
    yield Case("spec/take_truncated", "spec", check,
               {"graph.toml": SPEC_FILE, "take.bvh": take[: len(take) // 2]}, "error")
    yield Case("spec/take_frames_huge", "spec", check,
               {"graph.toml": SPEC_FILE,
                "take.bvh": TINY_BVH.replace(b"Frames: 3", b"Frames: 10000000")}, "error")
    for kind in ("fifo", "dir", "devnull", "devzero"):
        yield Case(f"spec/take_{kind}", "spec", check, {"graph.toml": SPEC_FILE}, "error",
                   ((kind, "take.bvh"),))
    yield from _special_cases("spec", "check", "graph.toml", check)
    yield from _special_cases("spec", "show", "graph.toml", ("graph", "show", "{d}/graph.toml"))


def scene_cases(data_dir: Path | None) -> Iterator[Case]:
    check = ("scene", "check", "{d}/scene.toml")
    show = ("scene", "show", "{d}/scene.toml")
    bounds = rb"^bounds = .*$"
    specific: dict[str, tuple[Mutation, str]] = {}
    for name, v in (("inf", b"[0.0, 0.0, inf, 8.0]"), ("nan", b"[nan, 0.0, 12.0, 8.0]"),
                    ("1e9", b"[0.0, 0.0, 1e9, 1e9]"), ("neg_1e9", b"[-1e9, -1e9, 12.0, 8.0]"),
                    ("1e300", b"[0.0, 0.0, 1e300, 8.0]"), ("empty", b"[5.0, 5.0, 5.0, 5.0]"),
                    ("inverted", b"[12.0, 8.0, 0.0, 0.0]"), ("three", b"[0.0, 0.0, 12.0]"),
                    ("strings", b'["a", "b", "c", "d"]'), ("bools", b"[true, 0, 1, 2]"),
                    ("int_huge", b"[0, 0, " + b"9" * 400 + b", 8]"),
                    ("deep_10000", deep("[", "]", 10000).encode()),
                    ("deep_300", deep("[", "]", 300).encode())):
        # An empty or inverted floor is a validation problem: 'scene show' still shows it.
        expect = "any" if name in ("empty", "inverted") else "error"
        specific[f"bounds_{name}"] = (sub(bounds, b"bounds = " + v), expect)
    no_bounds = sub(bounds, b"")
    specific["no_bounds"] = (no_bounds, "ok")
    for name, v in (("1e12", b"1e12"), ("nan", b"nan"), ("neg", b"-1"), ("zero", b"0"),
                    ("inf", b"inf"), ("string", b'"big"')):
        expect = "any" if name in ("neg", "zero") else "error"  # validation problems
        specific[f"radius_{name}"] = (sub(rb"^radius = .*$", b"radius = " + v), expect)

        def both(d: bytes, r: random.Random, v: bytes = v) -> bytes | None:
            out = no_bounds(d, r)
            return None if out is None else sub(rb"^radius = .*$", b"radius = " + v)(out, r)

        specific[f"no_bounds_radius_{name}"] = (both, expect)
    for key, label in ((rb"^x = 1.5$", "start_x"), (rb"^z = 6.5$", "goal_z")):
        for name, v in (("1e308", b"1e308"), ("nan", b"nan"), ("inf", b"-inf"),
                        ("1e9", b"1e9")):
            specific[f"{label}_{name}"] = (sub(key, key.strip(b"^$").split(b" =")[0]
                                               + b" = " + v), "error")
    for name, v in (("nan", b"nan"), ("1e300", b"1e300"), ("neg", b"-1"), ("zero", b"0")):
        specific[f"fov_{name}"] = (sub(rb"^fov_deg = .*$", b"fov_deg = " + v),
                                   "error" if name in ("nan", "1e300") else "any")
        specific[f"heading_{name}"] = (sub(rb"^heading_deg = .*$", b"heading_deg = " + v),
                                       "error" if name in ("nan", "1e300") else "ok")
    specific.update({
        "box_deep_10000": (sub(rb"^min = \[6.0", b"min = [" + deep("[", "]", 10000, "6.0")
                               .encode()), "error"),
        "box_coord_1e300": (sub(rb"^min = \[6.0", b"min = [1e300"), "error"),
        "box_coord_nan": (sub(rb"^min = \[6.0", b"min = [nan"), "error"),
        "box_coords_many": (sub(rb"^min = \[6.0", b"min = [" + b"6.0, " * 100000 + b"6.0"),
                            "error"),
        "box_as_table": (sub(rb"\[\[box\]\]", b"[box]"), "error"),
        "boxes_100k": (lambda d, r: d + b"\n[[box]]\nmin = [1, 0, 1]\nmax = [1.1, 1, 1.1]\n"
                       * 100_000, "any"),
        "camera_region_inf": (sub(rb"^region = \[0.0", b"region = [-inf"), "error"),
        "camera_region_huge": (sub(rb"^region = \[0.0", b"region = [-1e9"), "error"),
        "camera_position_nan": (sub(rb"^position = \[-2.0", b"position = [nan"), "error"),
        "camera_heading_nan": (sub(rb"^view_heading_deg = .*$", b"view_heading_deg = nan"),
                               "error"),
        "unknown_table": (lambda d, r: d + b"\n[weather]\nrain = true\n", "error"),
        "unknown_key": (sub(rb"^\[goal\]$", b"[goal]\ncolour = 'red'"), "error"),
        "name_huge": (sub(rb'^name = "two rooms"$', b'name = "' + b"r" * 2_000_000 + b'"'),
                      "any"),
        "unclosed_at_end": (lambda d, r: d + b"\n[[box]]\nmin = [1, 2", "error"),
    })
    for label, argv, seed in (("check", check, 300), ("show", show, 301)):
        spec = specific if label == "show" else {
            k: v for k, v in specific.items() if not k.startswith(("fov_", "heading_"))}
        yield from _mutated("scene_toml", label, SCENE_TOML, "scene.toml", argv, spec, seed,
                            repeats=1)
    for kind_argv, argv in (("check", check), ("show", show)):
        yield from _special_cases("scene_toml", kind_argv, "scene.toml", argv)


def maze_cases() -> Iterator[Case]:
    show = ("scene", "show", "{d}/maze.txt")
    check = ("scene", "check", "{d}/maze.txt")
    specific: dict[str, tuple[Mutation, str]] = {}
    for key in ("cell", "wall_height", "goal_radius", "heading"):
        for v in ("1e6", "1e-9", "0", "-1", "nan", "inf", "1e300", "wide"):
            ok = (key == "heading" and v in ("1e-9", "0", "-1")) or (
                key in ("wall_height", "goal_radius") and v == "1e-9")
            specific[f"{key}_{v}"] = (sub(rb"^# " + key.encode() + rb": .*$",
                                          f"# {key}: {v}".encode()), "ok" if ok else "error")
    specific.update({
        "grid_3000_square": (lambda d, r: b"# cell: 0.5\n" + b"S" + b"." * 2999 + b"\n"
                             + (b"." * 3000 + b"\n") * 2998 + b"." * 2999 + b"G\n", "error"),
        "row_5M": (lambda d, r: b"SG" + b"." * 5_000_000 + b"\n", "error"),
        "wide_at_cell_100": (lambda d, r: b"# cell: 100\n#S" + b"." * 30 + b"G#\n", "error"),
        "no_start": (sub(rb"S", b"."), "error"),
        "no_goal": (sub(rb"G", b"."), "error"),
        "start_not_rectangle": (sub(rb"\.\.\.#\n", b"S..#\n"), "any"),
        "unknown_char": (sub(rb"#\.##", b"#?##"), "error"),
        "tab": (sub(rb"#\.##", b"#\t##"), "error"),
        "unknown_header": (lambda d, r: b"# colour: red\n" + d, "error"),
        "header_huge_value": (sub(rb"^# name: .*$", b"# name: " + b"n" * 2_000_000), "any"),
        "only_header": (lambda d, r: b"# cell: 1.5\n", "error"),
    })
    yield from _mutated("maze", "header", MAZE, "maze.txt", show, specific, 400, repeats=2)
    yield from _mutated("maze", "plain", MAZE_PLAIN, "maze.txt", check, {}, 401, repeats=2)
    yield from _special_cases("maze", "show", "maze.txt", show)


def movingai_cases(data_dir: Path | None) -> Iterator[Case]:
    bases: dict[str, bytes] = {"tiny": b"type octile\nheight 3\nwidth 4\nmap\n@..@\n....\n@.T.\n"}
    if data_dir is not None:
        for n in ("room-32-32-4", "maze-32-32-2", "random-32-32-10"):
            p = data_dir / "movingai" / f"{n}.map"
            if p.is_file():
                bases[n] = p.read_bytes()
    specific: dict[str, tuple[Mutation, str]] = {
        "width_2_32": (sub(rb"^width \d+", b"width 4294967296"), "error"),
        "height_2_32": (sub(rb"^height \d+", b"height 4294967296"), "error"),
        "width_googol": (sub(rb"^width \d+", b"width 1" + b"0" * 100), "error"),
        "width_5000_digits": (sub(rb"^width \d+", b"width " + b"9" * 5000), "error"),
        "width_zero": (sub(rb"^width \d+", b"width 0"), "error"),
        "width_negative": (sub(rb"^width \d+", b"width -4"), "error"),
        "width_float": (sub(rb"^width \d+", b"width 1e3"), "error"),
        "height_plus_one": (sub(rb"^height (\d+)", rb"height \g<1>1"), "error"),
        "type_misspelled": (sub(rb"^type", b"typo"), "error"),
        "map_line_missing": (sub(rb"^map\n", b""), "error"),
        "unknown_char": (sub(rb"\.", b"?"), "error"),
        "lowercase": (lambda d, r: d.lower(), "any"),
        "row_longer": (sub(rb"^([@.T]+)$", rb"\1."), "error"),
        "no_free_cell": (lambda d, r: d.split(b"map\n")[0] + b"map\n" + b"\n".join(
            b"@" * len(row) for row in d.split(b"map\n", 1)[-1].split(b"\n") if row) + b"\n",
                         "error"),
    }
    for i, (name, data) in enumerate(bases.items()):
        yield from _mutated("movingai", name, data, "m.map", ("scene", "check", "{d}/m.map"),
                            specific, 500 + i, repeats=1)
    big = b"type octile\nheight 1\nwidth 4294967296\nmap\n" + b"." * 64 + b"\n"
    yield Case("movingai/width_2_32_one_row", "movingai", ("scene", "check", "{d}/m.map"),
               {"m.map": big}, "error")
    yield Case("movingai/cell_option_1e6", "movingai",
               ("scene", "check", "{d}/m.map", "--cell", "1e6"),
               {"m.map": bases["tiny"]}, "error")
    yield from _special_cases("movingai", "check", "m.map", ("scene", "check", "{d}/m.map"))


def scen_cases(data_dir: Path | None) -> Iterator[Case]:
    if data_dir is None or not (data_dir / "movingai" / "room-32-32-4.map").is_file():
        return
    m = (data_dir / "movingai" / "room-32-32-4.map").read_bytes()
    scen = (data_dir / "movingai" / "room-32-32-4-random-1.scen").read_bytes()
    scen = b"\n".join(scen.split(b"\n")[:4]) + b"\n"
    argv = ("evaluate", "--map", "{d}/room-32-32-4.map", "--scen", "{d}/s.scen", "--problems",
            "1", "--planners", "greedy", "--cell", "0.5", "--time-limit", "40", "--budget-tests",
            "5", "--out", "{d}/ev")
    specific: dict[str, tuple[Mutation, str]] = {
        "width_mismatch": (sub(rb"\t32\t32\t", b"\t64\t32\t"), "error"),
        "start_outside": (sub(rb"(\t32\t32\t)\d+", rb"\g<1>99"), "error"),
        "coord_negative": (sub(rb"(\t32\t32\t)\d+", rb"\g<1>-1"), "error"),
        "coord_huge": (sub(rb"(\t32\t32\t)\d+", rb"\g<1>" + b"9" * 5000), "error"),
        "size_huge": (sub(rb"\t32\t32\t", b"\t4294967296\t4294967296\t", 0), "error"),
        "length_nan": (sub(rb"\t[\d.]+$", b"\tnan", 0), "error"),
        "length_inf": (sub(rb"\t[\d.]+$", b"\tinf", 0), "error"),
        "length_negative": (sub(rb"\t[\d.]+$", b"\t-3", 0), "error"),
        "fields_8": (sub(rb"\t[\d.]+$", b"", 0), "error"),
        "version_word": (sub(rb"^version 1", b"version one"), "any"),
        "no_problems": (lambda d, r: b"version 1\n", "error"),
        "map_name_huge": (sub(rb"room-32-32-4\.map", b"r" * 1_000_000 + b".map", 0), "any"),
    }
    yield from _mutated("scen", "room", scen, "s.scen", argv, specific, 600, repeats=1,
                        extra_files={"room-32-32-4.map": m})
    yield from _special_cases("scen", "evaluate", "s.scen", argv,
                              {"room-32-32-4.map": m})


def command_cases() -> Iterator[Case]:
    argv = ("run", "--scene", "builtin:open", "--commands", "{d}/log.jsonl", "--seconds",
            "0.2", "--budget-tests", "10", "--out", "{d}/out")
    log = command_log()
    first = rb'^\{"frame": 0, "t": 0.0, "command": \[0.0, 0.0\], "keys": \[\], "camera": "cam_0"\}$'

    def line0(text: bytes) -> Mutation:
        return sub(first, text)

    specific: dict[str, tuple[Mutation, str]] = {
        "t_1e308": (line0(b'{"frame": 0, "t": 1e308, "command": [0, 0]}'), "error"),
        "t_nan": (line0(b'{"frame": 0, "t": NaN, "command": [0, 0]}'), "error"),
        "t_infinity": (line0(b'{"frame": 0, "t": Infinity, "command": [0, 0]}'), "error"),
        "t_negative": (line0(b'{"frame": 0, "t": -1, "command": [0, 0]}'), "error"),
        "t_string": (line0(b'{"frame": 0, "t": "0", "command": [0, 0]}'), "error"),
        "t_int_huge": (line0(b'{"frame": 0, "t": ' + b"9" * 400 + b', "command": [0, 0]}'),
                       "error"),
        "frame_huge": (line0(b'{"frame": 1' + b"0" * 30 + b', "t": 0, "command": [0, 0]}'),
                       "error"),
        "frame_5000_digits": (line0(b'{"frame": ' + b"9" * 5000 + b', "t": 0, "command": [0, 0]}'),
                              "error"),
        "frame_negative": (line0(b'{"frame": -1, "t": 0, "command": [0, 0]}'), "error"),
        "frame_float": (line0(b'{"frame": 0.5, "t": 0, "command": [0, 0]}'), "error"),
        "command_nan": (line0(b'{"frame": 0, "t": 0, "command": [NaN, 0]}'), "error"),
        "command_long": (line0(b'{"frame": 0, "t": 0, "command": [3, 0]}'), "error"),
        "command_int_huge": (line0(b'{"frame": 0, "t": 0, "command": [' + b"9" * 400 + b', 0]}'),
                             "error"),
        "command_three": (line0(b'{"frame": 0, "t": 0, "command": [0, 0, 0]}'), "error"),
        "command_deep": (line0(b'{"frame": 0, "t": 0, "command": ' + deep("[", "]", 100000)
                               .encode() + b"}"), "error"),
        "deep_100000": (line0(deep("[", "]", 100000).encode()), "error"),
        "deep_objects": (line0(deep('{"a":', "}", 100000).encode()), "error"),
        "keys_not_list": (line0(b'{"frame": 0, "t": 0, "command": [0, 0], "keys": "up"}'),
                          "error"),
        "camera_int": (line0(b'{"frame": 0, "t": 0, "command": [0, 0], "camera": 3}'), "error"),
        "camera_huge": (line0(b'{"frame": 0, "t": 0, "command": [0, 0], "camera": "'
                              + b"c" * 2_000_000 + b'"}'), "any"),
        "missing_t": (line0(b'{"frame": 0, "command": [0, 0]}'), "error"),
        "not_object": (line0(b"[0, 0, 0]"), "error"),
        "frames_repeat": (lambda d, r: d.split(b"\n", 1)[0] + b"\n" + d, "error"),
        "unknown_key": (line0(b'{"frame": 0, "t": 0, "command": [0, 0], "speed": 3}'), "any"),
        "lines_3M": (lambda d, r: d + b"\n" * 3_000_000, "error"),
    }
    yield from _mutated("commands", "log", log, "log.jsonl", argv, specific, 700, repeats=2)
    yield from _special_cases("commands", "run", "log.jsonl", argv)


def stats_cases() -> Iterator[Case]:
    argv = ("run", "--scene", "builtin:open", "--autopilot", "--strategy", "3", "--stats",
            "{d}/stats.json", "--seconds", "0.2", "--budget-tests", "10", "--out", "{d}/out")
    data = stats_file()

    def key(name: str, value: bytes) -> Mutation:
        return sub(rb'^ "' + name.encode() + rb'": .*?(,?)$', b' "' + name.encode() + b'": '
                   + value + rb"\1")

    specific: dict[str, tuple[Mutation, str]] = {}
    for v in (b"-1", b"0", b"NaN", b"1e300", b"1e-9", b'"2"', b"Infinity"):
        specific[f"cell_m_{v.decode()}"] = (key("cell_m", v), "error")
    for v in (b"0", b"-1", b"NaN"):
        specific[f"smoothing_{v.decode()}"] = (key("smoothing", v), "error")
    specific.update({
        "shape_huge": (sub(rb'"shape": \[\s*\d+,\s*\d+\s*\]', b'"shape": [100000, 100000]'),
                       "error"),
        "shape_negative": (sub(rb'"shape": \[\s*\d+,', b'"shape": [-1,'), "error"),
        "shape_zero": (sub(rb'"shape": \[\s*\d+,', b'"shape": [0,'), "error"),
        "shape_float": (sub(rb'"shape": \[\s*\d+,', b'"shape": [1.5,'), "error"),
        "shape_digits": (sub(rb'"shape": \[\s*\d+,', b'"shape": [' + b"9" * 5000 + b","),
                         "error"),
        "origin_inf": (sub(rb'"origin": \[\s*\S+,', b'"origin": [Infinity,'), "error"),
        "origin_huge": (sub(rb'"origin": \[\s*\S+,', b'"origin": [1e300,'), "error"),
        "cell_index_out": (sub(rb'"cells": \{\s*"\d+"', b'"cells": {"99999999"'), "error"),
        "cell_index_negative": (sub(rb'"cells": \{\s*"\d+"', b'"cells": {"-1"'), "error"),
        "cell_index_word": (sub(rb'"cells": \{\s*"\d+"', b'"cells": {"abc"'), "error"),
        "count_negative": (sub(rb'": 1\.0', b'": -1.0'), "error"),
        "count_nan": (sub(rb'": 1\.0', b'": NaN'), "error"),
        "unknown_clip": (sub(rb'"transitions": \{\s*"\w+"', b'"transitions": {"nope"'), "error"),
        "format_missing": (sub(rb'"format": "motiontree-choice-stats",', b""), "error"),
        "clips_not_list": (sub(rb'"clips": \[', b'"clips": "idle", "x": ['), "error"),
        "deep_100000": (sub(rb'"cells": ', b'"cells": ' + deep("[", "]", 100000).encode()
                            + b', "y": '), "error"),
        "missing_cells": (sub(rb'"cells"', b'"cellz"'), "error"),
    })
    yield from _mutated("stats", "builtin", data, "stats.json", argv, specific, 800, repeats=1)
    yield from _special_cases("stats", "run", "stats.json", argv)


def option_cases() -> Iterator[Case]:
    maze = {"maze.txt": MAZE}
    show = ("scene", "show", "{d}/maze.txt", "--view-cell")
    out: list[Case] = []
    for v in ("0", "-1", "nan", "inf", "1e-6", "1e-300", "1e6", "wide", ""):
        out.append(Case(f"options/view_cell_{v}", "options", (*show, v), maze, "error"))
    out.append(Case("options/view_cell_0.25", "options", (*show, "0.25"), maze, "ok"))
    for v in ("0", "-1", "nan", "1e6", "1e-9"):
        out.append(Case(f"options/cell_{v}", "options",
                        ("scene", "check", "{d}/maze.txt", "--cell", v), maze, "error"))
        out.append(Case(f"options/wall_height_{v}", "options",
                        ("scene", "check", "{d}/maze.txt", "--wall-height", v), maze,
                        "ok" if v == "1e-9" else "error"))
    run = ("run", "--scene", "builtin:open", "--autopilot", "--budget-tests", "10", "--out",
           "{d}/out")
    for opt, values in (("--seed", ("-1", "2" + "0" * 30, "x", "1.5")),
                        ("--interval-ms", ("1e-9", "0", "-1", "nan", "inf", "1e9", "100")),
                        ("--seconds", ("0", "-1", "nan", "inf", "1e12", "1e300")),
                        ("--render-ms", ("nan", "-1", "1e300")),
                        ("--budget-tests", ("-1", "x"))):
        for v in values:
            out.append(Case(f"options/run{opt}_{v[:12]}", "options", (*run, opt, v), {}, "error"))
    out.append(Case("options/run_budget_ms_nan", "options",
                    ("run", "--scene", "builtin:open", "--autopilot", "--budget-ms", "nan",
                     "--out", "{d}/out"), {}, "error"))
    out.append(Case("options/run_interval_1_seconds_1e5", "options",
                    (*run, "--interval-ms", "1", "--seconds", "86400"), {}, "error"))
    out.append(Case("options/run_stats_dir", "options",
                    (*run, "--strategy", "3", "--stats", "{d}/stats"), {}, "error",
                    (("dir", "stats"),)))
    out.append(Case("options/run_out_below_file", "options",
                    ("run", "--scene", "builtin:open", "--autopilot", "--seconds", "0.2",
                     "--budget-tests", "10", "--out", "{d}/plain/out"), {}, "error",
                    (("regular_parent", "plain"),)))
    out.append(Case("options/run_out_is_file", "options",
                    ("run", "--scene", "builtin:open", "--autopilot", "--seconds", "0.2",
                     "--budget-tests", "10", "--out", "{d}/plain"), {}, "error",
                    (("regular_parent", "plain"),)))
    out.append(Case("options/run_force_summary_is_dir", "options",
                    ("run", "--scene", "builtin:open", "--autopilot", "--seconds", "0.2",
                     "--budget-tests", "10", "--out", "{d}/out", "--force"),
                    {"out/trajectory.csv": b"old\n", "out/commands.jsonl": b"old\n"}, "error",
                    (("dir", "out/summary.json"),)))
    out.append(Case("options/run_force_summary_is_device", "options",
                    ("run", "--scene", "builtin:open", "--autopilot", "--seconds", "0.2",
                     "--budget-tests", "10", "--out", "{d}/out", "--force"),
                    {"out/trajectory.csv": b"old\n"}, "error",
                    (("devfull", "out/summary.json"),)))
    out.append(Case("options/run_walled_in_goal", "options",
                    ("run", "--scene", "{d}/walled.txt", "--autopilot", "--seconds", "5",
                     "--budget-tests", "10", "--out", "{d}/out"),
                    {"walled.txt": b"#########\n#S......#\n#...###.#\n#...#G#.#\n#...###.#\n"
                                   b"#########\n"}, "any"))
    build = ("graph", "build", "{d}/take.bvh", "--out", "{d}/graph.toml")
    takes = {"take.bvh": TINY_BVH}
    for opt, values in (("--fps", ("1e9", "1e-9", "nan", "0", "-1", "inf")),
                        ("--blend-s", ("nan", "-1", "1e300", "inf")),
                        ("--scale", ("0", "nan", "1e300", "-1", "big")),
                        ("--threshold", ("nan", "-1", "0", "inf")),
                        ("--min-clip-s", ("nan", "-1", "0"))):
        for v in values:
            out.append(Case(f"options/build{opt}_{v}", "options", (*build, opt, v), takes,
                            "error"))
    out.append(Case("options/build_force_out_dev_full", "options",
                    (*build[:-1], "{d}/full", "--force"), takes, "error",
                    (("devfull", "full"),)))
    out.append(Case("options/build_out_dir", "options", (*build[:-1], "{d}/o", "--force"),
                    takes, "error", (("dir", "o"),)))
    out.append(Case("options/build_out_below_file", "options",
                    (*build[:-1], "{d}/plain/g.toml"), takes, "error",
                    (("regular_parent", "plain"),)))
    out.append(Case("options/build_out_fifo", "options", (*build[:-1], "{d}/p", "--force"),
                    takes, "error", (("fifo", "p"),)))
    export = ("scene", "export", "builtin:maze", "--toml", "-o")
    out.append(Case("options/export_existing", "options", (*export, "{d}/s.toml"),
                    {"s.toml": b"keep me\n"}, "error"))
    out.append(Case("options/export_existing_force", "options",
                    (*export, "{d}/s.toml", "--force"), {"s.toml": b"replace me\n"}, "ok"))
    out.append(Case("options/export_dev_full", "options", (*export, "{d}/full", "--force"),
                    {}, "error", (("devfull", "full"),)))
    out.append(Case("options/export_dir", "options", (*export, "{d}/o", "--force"), {},
                    "error", (("dir", "o"),)))
    out.append(Case("options/export_below_file", "options", (*export, "{d}/plain/s.toml"), {},
                    "error", (("regular_parent", "plain"),)))
    out.append(Case("options/export_two_formats", "options",
                    ("scene", "export", "builtin:maze", "--toml", "--json"), {}, "error"))
    out.append(Case("options/graph_export_dev_full", "options",
                    ("graph", "export", "builtin:default", "--dot", "--out", "{d}/full",
                     "--force"), {}, "error", (("devfull", "full"),)))
    out.append(Case("options/graph_export_below_file", "options",
                    ("graph", "export", "builtin:default", "--dot", "--out", "{d}/plain/g.dot"),
                    {}, "error", (("regular_parent", "plain"),)))
    out.append(Case("options/evaluate_seed_negative", "options",
                    ("evaluate", "--map", "{d}/m.map", "--scen", "{d}/m.scen", "--seed", "-1",
                     "--out", "{d}/ev"), {}, "error"))
    out.append(Case("options/evaluate_interval_tiny", "options",
                    ("evaluate", "--map", "{d}/m.map", "--scen", "{d}/m.scen",
                     "--interval-ms", "1e-9", "--out", "{d}/ev"), {}, "error"))
    yield from out


#: Size and hang hazards, run again in a child process under the memory and time limits:
#: each reader's worst sizes, deep nesting, FIFOs and /dev/zero, and the options that asked
#: for billions of frames or petabytes.
HAZARDS = (
    "bvh/frames_huge/tiny", "bvh/frames_googol/16_35_run_jog_snu30",
    "bvh/value_every_huge/16_35_run_jog_snu30", "bvh/offset_every_huge/tiny",
    "bvh/deep_nesting_5000", "bvh/end_sites_5000", "bvh/frames_10M_40_lines",
    "bvh/frames_1M_of_nothing", "bvh/fifo/info", "bvh/devzero/info", "bvh/fifo/build",
    "spec/fps_1e9/builtin", "spec/transition_blend_huge/builtin",
    "spec/deep_array_10000/builtin", "spec/take_frames_huge", "spec/take_fifo",
    "spec/fifo/check", "scene_toml/bounds_deep_10000/show", "scene_toml/bounds_1e9/show",
    "scene_toml/no_bounds_radius_1e12/show", "scene_toml/boxes_100k/check",
    "maze/cell_1e6/header", "maze/grid_3000_square/header", "maze/fifo/show",
    "movingai/width_2_32_one_row", "movingai/width_2_32/tiny", "movingai/cell_option_1e6",
    "scen/size_huge/room", "scen/fifo/evaluate", "commands/t_1e308/log",
    "commands/deep_100000/log", "commands/lines_3M/log", "commands/devzero/run",
    "commands/fifo/run", "stats/shape_huge/builtin", "stats/deep_100000/builtin",
    "options/view_cell_1e-6", "options/run--interval-ms_1e-9", "options/run_walled_in_goal",
    "options/build--fps_1e9", "options/build--fps_1e-9",
)


def all_cases(data_dir: Path | None) -> list[Case]:
    """The whole corpus; ``data_dir`` is ``shared/data`` (``None`` when absent)."""
    cases = [*bvh_cases(data_dir), *spec_cases(data_dir), *scene_cases(data_dir),
             *maze_cases(), *movingai_cases(data_dir), *scen_cases(data_dir),
             *command_cases(), *stats_cases(), *option_cases()]
    names = [c.name for c in cases]
    dup = {n for n in names if names.count(n) > 1}
    assert not dup, f"case names used twice: {sorted(dup)[:5]}"
    return cases
