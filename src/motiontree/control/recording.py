"""Command logs: one JSON object per frame, written while running and read for replay.

Glossary:
- A record is ``{"frame": int, "t": seconds, "command": [x, y], "keys": [names],
  "camera": name}``: the frame index, the simulation time the command was read, the command in
  camera space (``x`` right, ``y`` up the screen; ``[0, 0]`` = no key), the keys held (empty for
  a stick) and the camera the command was given in.
- Replay looks commands up by time (the last record at or before ``t``), so a log recorded at
  one frame interval can drive a run at another; at the interval it was recorded at, replay
  feeds every frame exactly the command it had.
- Floats are written with ``repr`` precision, so a log read back gives the same bits.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_float, parse_json, quote, read_text, replacing


@dataclass(frozen=True)
class CommandRecord:
    """One frame of a command log (see the module glossary)."""

    frame: int
    t: float  # seconds
    command: tuple[float, float]  # camera space
    keys: tuple[str, ...] = ()
    camera: str = ""

    def to_json(self) -> str:
        return json.dumps(
            {
                "frame": self.frame,
                "t": self.t,
                "command": [self.command[0], self.command[1]],
                "keys": list(self.keys),
                "camera": self.camera,
            }
        )


def write_commands(path: str | Path, records: Iterable[CommandRecord]) -> None:
    """Write ``records`` to ``path`` as JSON lines (the file is created or truncated; see
    ``save_commands`` for an atomic write)."""
    with open(path, "w", encoding="utf-8") as f:
        for r in records:
            f.write(r.to_json() + "\n")


def save_commands(path: str | Path, records: Iterable[CommandRecord],
                  force: bool = False) -> None:
    """Write ``records`` to ``path`` atomically (``motiontree.io.replacing``)."""
    with replacing([path], force) as (tmp,):
        write_commands(tmp, records)


def _parse_record(text: str, path: str, line: int) -> CommandRecord:
    obj = parse_json(text, path, line)
    if not isinstance(obj, dict):
        raise InputError("a command record must be a JSON object", path, line)
    for key in ("frame", "t", "command"):
        if key not in obj:
            raise InputError(f"missing field {key!r}", path, line)
    frame = obj["frame"]
    if (isinstance(frame, bool) or not isinstance(frame, int) or frame < 0
            or frame > LIMITS.max_run_frames):
        raise InputError(f"'frame' must be an integer in [0, {LIMITS.max_run_frames}], got "
                         f"{quote(frame)}", path, line)
    t = check_float(obj["t"], "'t'", 0.0, LIMITS.max_sim_s, unit="s", source=path, line=line)
    cmd = obj["command"]
    if (
        not isinstance(cmd, list)
        or len(cmd) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in cmd)
        # Comparisons, not float(): a 400-digit integer would overflow a conversion.
        or not all(-1e6 <= v <= 1e6 for v in cmd)
    ):
        raise InputError(f"'command' must be two finite numbers [x, y], got {quote(cmd)}",
                         path, line)
    if math.hypot(cmd[0], cmd[1]) > 1.0 + 1e-6:
        raise InputError(f"'command' {quote(cmd)} is longer than 1", path, line)
    keys = obj.get("keys", [])
    if not isinstance(keys, list) or not all(isinstance(k, str) for k in keys):
        raise InputError(f"'keys' must be a list of key names, got {quote(keys)}", path, line)
    camera = obj.get("camera", "")
    if not isinstance(camera, str):
        raise InputError(f"'camera' must be a camera name, got {quote(camera)}", path, line)
    return CommandRecord(int(frame), float(t), (float(cmd[0]), float(cmd[1])), tuple(keys), camera)


def read_commands(path: str | Path) -> list[CommandRecord]:
    """Records of the log at ``path``; ``InputError`` naming the file and line for a bad one.

    Blank lines are skipped. Frames and times must increase strictly from record to record.
    """
    p = str(path)
    text = read_text(path, "command log")
    out: list[CommandRecord] = []
    for i, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        rec = _parse_record(raw, p, i)
        if out and rec.frame <= out[-1].frame:
            raise InputError(f"frame {rec.frame} does not follow frame {out[-1].frame}", p, i)
        if out and rec.t <= out[-1].t:
            raise InputError(f"time {rec.t} s does not follow {out[-1].t} s", p, i)
        out.append(rec)
    if not out:
        raise InputError("the command log has no records", p)
    return out


class CommandLog:
    """Commands of a log looked up by time (sample and hold, see the module glossary)."""

    def __init__(self, records: Iterable[CommandRecord]) -> None:
        self.records = list(records)
        if not self.records:
            raise ValueError("a command log needs at least one record")
        self.times = np.array([r.t for r in self.records], dtype=np.float64)
        self.commands = np.array([r.command for r in self.records], dtype=np.float64)

    @property
    def end_s(self) -> float:
        """Time of the last record, seconds."""
        return float(self.times[-1])

    def index_at(self, t: float) -> int:
        """Index of the record in force at ``t`` seconds (the first one before it starts)."""
        # A hair of tolerance: the same frame time computed twice may differ in the last bit.
        i = int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1
        return max(i, 0)

    def at(self, t: float) -> CommandRecord:
        """The record in force at ``t`` seconds."""
        return self.records[self.index_at(t)]
