"""Reading and writing the program's files: the stated limits, the one reader, the one writer.

Glossary:
- Regular file: what ``stat`` calls a regular file; not a folder, FIFO, device or socket.
  Only regular files are read (a FIFO blocks forever, ``/dev/zero`` never ends) and only
  regular files are replaced (``--force`` never turns a device node into a file).
- Limit: a size or range a file or option may not exceed (``LIMITS``); checked where the
  value is read, before anything is allocated from it, and named in the message.
- Atomic write: the data goes to a temporary file beside the target (same folder, so the
  rename stays on one file system), is flushed to disk, and is then renamed over the target.
  A failed write (a full disk, a folder where a file should go) leaves the old file or
  nothing, never a half-written one.

Every failure is an ``InputError``: one line naming the file (and line, where known).
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tempfile
import tomllib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motiontree.errors import InputError


@dataclass(frozen=True)
class Limits:
    """Every limit on what a file or option may ask for (see docs/LIMITS.md)."""

    # Any file read: a BVH take of an hour at 120 fps is about 60 MB; two million lines.
    max_file_bytes: int = 64 * 2**20
    max_lines: int = 2_000_000
    # TOML and JSON documents (scenes, graph specs, statistics) are read whole into Python
    # objects, which take some 50 times their text, and TOML is read at about 1 MB/s: a
    # smaller limit (a scene of 40,000 boxes).
    max_document_bytes: int = 4 * 2**20
    # BVH: frames, joints (End Sites included) and frames x joints (the size of the pose
    # arrays: 5e6 joint poses are about 300 MB of rotations and translations).
    max_frames: int = 1_000_000
    max_joints: int = 1_000
    max_joint_frames: int = 5_000_000
    # BVH OFFSETs and channel values (file units or degrees).
    max_bvh_value: float = 1e7
    # BVH Frame Time range, seconds (10,000 fps down to 1 fps).
    min_frame_time_s: float = 1e-4
    max_frame_time_s: float = 1.0
    # A graph's frame rate, its blend lengths and its metres per BVH unit.
    min_fps: float = 1.0
    max_fps: float = 1000.0
    max_blend_s: float = 10.0
    min_scale: float = 1e-6
    max_scale: float = 1e3
    # Scenes: every coordinate, and the side of the floor (a 512-cell Moving AI map at 1.5 m
    # cells is 768 m wide).
    max_coordinate_m: float = 1e4
    max_floor_m: float = 2000.0
    # Grids: cells of a maze, a Moving AI map, a statistics grid or a top view.
    max_grid_cells: int = 4_000_000
    # Choice statistics: grid cells x clips (float64 each: 160 MB).
    max_table_entries: int = 20_000_000
    min_cell_m: float = 0.01
    max_cell_m: float = 100.0
    # Command logs and runs: simulated time and frame count.
    max_sim_s: float = 86_400.0
    max_run_frames: int = 10_000_000
    min_interval_ms: float = 1.0
    # Integers written as decimal digits (Python refuses more than 4300 digits).
    max_digits: int = 18
    # Quoted tokens in messages are cut to this many characters.
    max_quoted: int = 40


LIMITS = Limits()

_KIND = {
    stat.S_IFDIR: "a directory",
    stat.S_IFIFO: "a FIFO",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def quote(token: object, limit: int = LIMITS.max_quoted) -> str:
    """``repr(token)`` cut to about ``limit`` characters (``'abc...'`` with the length), so a
    50 MB token in a file is not echoed back whole."""
    text = str(token)
    if len(text) <= limit:
        return repr(text) if isinstance(token, str) else text
    return repr(text[:limit]) + f"... ({len(text)} characters)"


def _mib(n: int) -> str:
    return f"{n / 2**20:.4g} MiB" if n >= 2**20 else f"{n} bytes"


def check_regular_file(path: str | Path, what: str = "file",
                       max_bytes: int = LIMITS.max_file_bytes) -> int:
    """The size in bytes of the regular file at ``path``; ``InputError`` naming it when it is
    missing, not a regular file (a folder, FIFO, device, socket) or larger than ``max_bytes``.
    ``what`` names the expected kind in messages (``"BVH file"``)."""
    shown = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"no such {what}", path=shown) from None
    except NotADirectoryError:
        raise InputError(f"no such {what} (a folder on the way is a file)", path=shown) from None
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read: {getattr(exc, 'strerror', None) or exc}",
                         path=shown) from None
    if not stat.S_ISREG(st.st_mode):
        kind = _KIND.get(stat.S_IFMT(st.st_mode), "not a regular file")
        raise InputError(f"is {kind}, not a {what}", path=shown)
    if st.st_size > max_bytes:
        raise InputError(f"is {_mib(st.st_size)}, larger than the limit of {_mib(max_bytes)} "
                         f"for a {what}", path=shown)
    return st.st_size


def read_bytes(path: str | Path, what: str = "file",
               max_bytes: int = LIMITS.max_file_bytes) -> bytes:
    """The bytes of the regular file at ``path`` (see ``check_regular_file``)."""
    check_regular_file(path, what, max_bytes)
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=str(path)) from None
    if len(data) > max_bytes:  # grew while being read
        raise InputError(f"is larger than the limit of {_mib(max_bytes)} for a {what}",
                         path=str(path))
    return data


def decode_text(data: bytes, source: str, what: str = "text file") -> str:
    """``data`` as UTF-8 (a byte order mark is dropped); ``InputError`` naming the line of the
    first byte that is not UTF-8. A NUL byte is refused too: no text format holds one."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(f"not a UTF-8 text file (byte 0x{data[exc.start]:02x})", path=source,
                         line=line) from None
    nul = text.find("\0")
    if nul >= 0:
        raise InputError(f"not a {what} (a NUL byte)", path=source,
                         line=text.count("\n", 0, nul) + 1)
    return text


def read_text(path: str | Path, what: str = "text file",
              max_bytes: int = LIMITS.max_file_bytes) -> str:
    """The UTF-8 text of the regular file at ``path`` (see ``read_bytes``, ``decode_text``),
    of at most ``LIMITS.max_lines`` lines."""
    data = read_bytes(path, what, max_bytes)
    check_lines(data, str(path), what)
    return decode_text(data, str(path), what)


def check_lines(data: bytes | str, source: str, what: str = "text file",
                max_lines: int = LIMITS.max_lines) -> None:
    """``InputError`` when ``data`` has more than ``max_lines`` lines (each line becomes a
    Python string of some 50 bytes more than its text)."""
    n = data.count(b"\n") if isinstance(data, bytes) else data.count("\n")
    if n > max_lines:
        raise InputError(f"has {n} lines, more than the limit of {max_lines} for a {what}",
                         path=source)


def check_float(value: Any, name: str, lo: float = -math.inf, hi: float = math.inf, *,
                lo_open: bool = False, source: str | None = None, line: int | None = None,
                unit: str = "") -> float:
    """``value`` as a float if it is a finite number (not a boolean) within ``[lo, hi]``
    (``(lo, hi]`` with ``lo_open``); else ``InputError`` stating the range.

    The one check every float read from a file or an option goes through."""
    suffix = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{name} must be a number{suffix}, got {quote(value)}", source, line)
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    below = v <= lo if lo_open else v < lo
    if not math.isfinite(v) or below or v > hi:
        left = "(" if lo_open else "["
        raise InputError(f"{name} must be a finite number in {left}{lo:g}, {hi:g}]{suffix}, "
                         f"got {quote(value)}", source, line)
    return v


def check_int(value: Any, name: str, lo: int, hi: int, *, source: str | None = None,
              line: int | None = None) -> int:
    """``value`` if it is an integer (not a boolean) in ``[lo, hi]``; else ``InputError``."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise InputError(f"{name} must be an integer in [{lo}, {hi}], got {quote(value)}",
                         source, line)
    return value


def parse_whole(text: str, name: str, hi: int, *, source: str | None = None,
                line: int | None = None) -> int:
    """The decimal digits ``text`` as an int in ``[0, hi]``; ``InputError`` otherwise (checked
    on the digits, so ``10**100`` or 5,000 digits are refused without converting them)."""
    digits = text.strip()
    if not re.fullmatch(r"\d+", digits, re.ASCII):
        raise InputError(f"{name} must be a whole number, got {quote(text)}", source, line)
    stripped = digits.lstrip("0") or "0"
    if len(stripped) > LIMITS.max_digits or int(stripped) > hi:
        raise InputError(f"{name} is {quote(digits)}, more than the limit of {hi}", source, line)
    return int(stripped)


def check_grid(width: int, height: int, what: str, *, source: str | None = None,
               line: int | None = None, max_cells: int = LIMITS.max_grid_cells) -> None:
    """``InputError`` when a grid of ``width x height`` cells exceeds ``max_cells``."""
    if width * height > max_cells:
        raise InputError(f"{what} of {width} x {height} cells is more than the limit of "
                         f"{max_cells} cells", source, line)


_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)")


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The TOML document ``text``; ``InputError`` with the line for a syntax error (the last
    line for one at the end of the document) and for nesting too deep to read."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _TOML_AT.search(msg)
        if m:
            where = msg[: m.start()].strip() or msg
            raise InputError(f"TOML syntax: {where} (column {m.group(2)})", source,
                             int(m.group(1))) from None
        msg = msg.replace("(at end of document)", "at the end of the document").strip()
        raise InputError(f"TOML syntax: {msg}", source, text.count("\n") + 1) from None
    except RecursionError:
        raise InputError("TOML nested too deeply (arrays or tables inside each other)",
                         source) from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise InputError(f"TOML value out of range ({str(exc)[:60]})", source) from None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text: str, source: str, line: int | None = None) -> Any:
    """The JSON value ``text``; ``InputError`` for bad JSON, ``NaN``/``Infinity`` (not JSON),
    integers of more than 4300 digits and nesting too deep to read."""
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        at = line if line is not None else exc.lineno
        raise InputError(f"not valid JSON ({exc.msg})", source, at) from None
    except RecursionError:
        raise InputError("JSON nested too deeply (arrays or objects inside each other)",
                         source, line) from None
    except ValueError as exc:
        raise InputError(f"not valid JSON ({str(exc)[:80]})", source, line) from None


# ---------------------------------------------------------------------------- writing


def check_target(path: str | Path, force: bool) -> Path:
    """``path`` if a file may be written there: its folder exists, and it is absent or (with
    ``force``) a regular file. ``InputError`` otherwise."""
    p = Path(path)
    shown = str(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise InputError("cannot write: a folder on the way is a file", path=shown) from None
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", path=shown) from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            kind = _KIND.get(stat.S_IFMT(st.st_mode), "not a regular file")
            if stat.S_ISLNK(st.st_mode):
                kind = "a symbolic link"
            raise InputError(f"is {kind}; only a regular file is ever replaced", path=shown)
        if not force:
            raise InputError("exists; pass --force to overwrite it", path=shown)
    parent = p.parent
    if not parent.is_dir():
        why = "is not a folder" if parent.exists() else "does not exist"
        raise InputError(f"cannot write: the folder {parent} {why}", path=shown)
    return p


def check_targets(paths: Sequence[str | Path], force: bool) -> list[Path]:
    """``check_target`` for each of ``paths`` (before any is written: a command with several
    outputs refuses at once rather than after writing the first ones)."""
    return [check_target(p, force) for p in paths]


@contextmanager
def replacing(paths: Sequence[str | Path], force: bool,
              keep_suffix: bool = False) -> Iterator[list[Path]]:
    """Temporary paths, one beside each of ``paths``, to write in the ``with`` block; when the
    block ends they are all renamed into place, after every one was written completely.

    Each target is checked first (``check_target``), so nothing is written when one of them
    may not be replaced. On any failure the temporary files are removed and the targets are
    left as they were; an ``OSError`` becomes ``InputError("cannot write: ...")``.
    ``keep_suffix``: the temporary names end like their targets (``.png``), for writers that
    choose the format by the name.
    """
    targets = check_targets(paths, force)
    temps: list[Path] = []
    try:
        for t in targets:
            suffix = t.suffix if keep_suffix else ".part"
            fd, name = tempfile.mkstemp(prefix=f".{t.name}.", suffix=suffix, dir=t.parent)
            os.close(fd)
            temps.append(Path(name))
        yield temps
        for tmp in temps:
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        for tmp, t in zip(temps, targets, strict=True):
            os.replace(tmp, t)
    except OSError as exc:
        failed = targets[0]
        for tmp, t in zip(temps, targets, strict=False):
            if exc.filename is not None and Path(exc.filename) in (tmp, t):
                failed = t
        raise InputError(f"cannot write: {exc.strerror or exc}", path=str(failed)) from None
    finally:
        for tmp in temps:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass


def write_atomic(path: str | Path, data: str | bytes, force: bool = False) -> Path:
    """Write ``data`` (text is UTF-8 with ``\\n`` line ends) to ``path`` atomically.

    An existing regular file is replaced only with ``force``; anything else (a folder, a
    device, a FIFO, a symbolic link) never is. Raises ``InputError`` naming ``path``.
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with replacing([path], force) as (tmp,):
        with open(tmp, "wb") as f:
            f.write(raw)
    return Path(path)


def copy_atomic(src: str | Path, dst: str | Path, force: bool = False) -> Path:
    """Copy the regular file ``src`` to ``dst`` as ``write_atomic`` writes (a figure copied
    into a documentation folder is complete or absent, and replaces only a regular file)."""
    return write_atomic(dst, read_bytes(src, "file to copy"), force)
