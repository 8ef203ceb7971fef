"""Hypothesis fuzz targets, one per reader: whatever the bytes, a reader returns its value or
raises ``InputError`` with one short line; no other exception escapes.

Inputs are drawn two ways: arbitrary bytes, and a valid file of the format with one of the
corpus mutations (tests/fuzz) and hostile tokens spliced in, which reaches deeper into the
parser than random bytes do.
"""

from __future__ import annotations

import random
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from fuzz.corpus import (
    MAZE,
    SCENE_TOML,
    SPEC_BUILTIN,
    TINY_BVH,
    command_log,
    stats_file,
)
from fuzz.mutations import GENERIC
from motiontree.control.recording import read_commands
from motiontree.errors import InputError
from motiontree.graph.spec import parse_spec
from motiontree.motion.bvh import parse_bvh
from motiontree.planner import ChoiceStats
from motiontree.scene.formats import parse_ascii_maze, parse_toml_scene, read_movingai_map
from motiontree.scene.formats.movingai import read_scen

HOSTILE_TOKENS = [b"nan", b"inf", b"-inf", b"1e308", b"1e-308", b"-1", b"0", b"9" * 400,
                  b"[[[[[[", b"]]]", b"{", b"}", b"\x00", b"\xff", b"\"", b"'", b"=", b"\t",
                  b"NaN", b"Infinity", b"4294967296", b"1e999", b"-0", b"true", b"\r"]

MAP = b"type octile\nheight 3\nwidth 4\nmap\n@..@\n....\n@.T.\n"
SCEN = b"version 1\n0\tm.map\t4\t3\t1\t1\t2\t1\t1.0\n"
_STATS = stats_file()


@st.composite
def hostile_bytes(draw: st.DrawFn, base: bytes) -> bytes:
    """``base`` with a corpus mutation and a few hostile tokens spliced in, or raw bytes."""
    if draw(st.integers(0, 4)) == 0:
        return draw(st.binary(max_size=400))
    data = base
    name = draw(st.sampled_from(sorted(n for n in GENERIC if not n.startswith("huge"))))
    out = GENERIC[name](data, random.Random(draw(st.integers(0, 2**16))))
    data = out if out is not None else data
    for _ in range(draw(st.integers(0, 3))):
        token = draw(st.sampled_from(HOSTILE_TOKENS))
        k = draw(st.integers(0, len(data)))
        data = data[:k] + token + data[k + draw(st.integers(0, 3)) :]
    return data


def _check_one_line(read: Callable[[], Any]) -> None:
    try:
        read()
    except InputError as exc:
        text = str(exc)
        assert text and "\n" not in text and len(text) < 1000, text[:300]


def _with_file(data: bytes, name: str, read: Callable[[Path], Any]) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        _check_one_line(lambda: read(p))


def _text(data: bytes) -> str:
    return data.decode("utf-8", "replace")


@given(hostile_bytes(TINY_BVH))
@settings(max_examples=200)
def test_bvh_reader(data: bytes) -> None:
    """parse_bvh: a Motion or one InputError line."""
    _check_one_line(lambda: parse_bvh(data, "f.bvh"))


@given(hostile_bytes(SPEC_BUILTIN))
@settings(max_examples=100)
def test_graph_spec_reader(data: bytes) -> None:
    """parse_spec: a GraphSpec or one InputError line."""
    _with_file(data, "g.toml", parse_spec)


@given(hostile_bytes(SCENE_TOML))
@settings(max_examples=200)
def test_toml_scene_reader(data: bytes) -> None:
    """parse_toml_scene: a Scene or one InputError line."""
    _check_one_line(lambda: parse_toml_scene(_text(data), "s.toml"))


@given(hostile_bytes(MAZE))
@settings(max_examples=200)
def test_ascii_maze_reader(data: bytes) -> None:
    """parse_ascii_maze: a Scene or one InputError line."""
    _check_one_line(lambda: parse_ascii_maze(_text(data), "m.txt"))


@given(hostile_bytes(MAP))
@settings(max_examples=150)
def test_movingai_map_reader(data: bytes) -> None:
    """read_movingai_map: a Scene or one InputError line."""
    _with_file(data, "m.map", read_movingai_map)


@given(hostile_bytes(SCEN))
@settings(max_examples=150)
def test_movingai_scenario_reader(data: bytes) -> None:
    """read_scen: problems or one InputError line."""
    _with_file(data, "m.scen", read_scen)


@given(hostile_bytes(command_log(4)))
@settings(max_examples=200)
def test_command_log_reader(data: bytes) -> None:
    """read_commands: records or one InputError line."""
    _with_file(data, "c.jsonl", read_commands)


@given(hostile_bytes(_STATS))
@settings(max_examples=150)
def test_choice_statistics_reader(data: bytes) -> None:
    """ChoiceStats.load: statistics or one InputError line."""
    _with_file(data, "s.json", ChoiceStats.load)
