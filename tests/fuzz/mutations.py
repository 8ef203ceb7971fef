"""Systematic mutations of a file's bytes: each returns new bytes (or None when it does not
apply to this input), named so a failing case says what was done to the file.

Mutations are deterministic: those that pick a position take it from a ``random.Random``
seeded by the caller, so a corpus is the same on every run.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Iterator

Mutation = Callable[[bytes, random.Random], bytes | None]

GARBAGE = bytes(range(256))


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _join(lines: list[bytes]) -> bytes:
    return b"\n".join(lines)


def truncate_at(fraction: float) -> Mutation:
    """The first ``fraction`` of the bytes."""

    def cut(data: bytes, rng: random.Random) -> bytes | None:
        return data[: int(len(data) * fraction)]

    return cut


def truncate_line(fraction: float) -> Mutation:
    """The lines before line ``fraction * n``, and half of that line."""

    def cut(data: bytes, rng: random.Random) -> bytes | None:
        lines = _lines(data)
        k = int(len(lines) * fraction)
        if k >= len(lines):
            return None
        return _join(lines[:k] + [lines[k][: len(lines[k]) // 2]])

    return cut


def drop_line(data: bytes, rng: random.Random) -> bytes | None:
    lines = _lines(data)
    if len(lines) < 2:
        return None
    del lines[rng.randrange(len(lines))]
    return _join(lines)


def duplicate_line(data: bytes, rng: random.Random) -> bytes | None:
    lines = _lines(data)
    k = rng.randrange(len(lines))
    lines.insert(k, lines[k])
    return _join(lines)


def swap_lines(data: bytes, rng: random.Random) -> bytes | None:
    lines = _lines(data)
    if len(lines) < 2:
        return None
    a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines[a], lines[b] = lines[b], lines[a]
    return _join(lines)


def break_line(data: bytes, rng: random.Random) -> bytes | None:
    """A line split in two at a random character."""
    lines = _lines(data)
    k = rng.randrange(len(lines))
    if len(lines[k]) < 2:
        return None
    c = rng.randrange(1, len(lines[k]))
    lines[k : k + 1] = [lines[k][:c], lines[k][c:]]
    return _join(lines)


def join_lines(data: bytes, rng: random.Random) -> bytes | None:
    lines = _lines(data)
    if len(lines) < 2:
        return None
    k = rng.randrange(len(lines) - 1)
    lines[k : k + 2] = [lines[k] + b" " + lines[k + 1]]
    return _join(lines)


def garbage_bytes(n: int) -> Mutation:
    """``n`` random bytes (all 256 values) written over a random place."""

    def spray(data: bytes, rng: random.Random) -> bytes | None:
        if not data:
            return bytes(rng.randrange(256) for _ in range(n))
        k = rng.randrange(len(data))
        junk = bytes(rng.randrange(256) for _ in range(n))
        return data[:k] + junk + data[k + n :]

    return spray


def insert_bytes(junk: bytes) -> Mutation:
    def put(data: bytes, rng: random.Random) -> bytes | None:
        k = rng.randrange(len(data) + 1)
        return data[:k] + junk + data[k:]

    return put


def flip_bits(n: int) -> Mutation:
    def flip(data: bytes, rng: random.Random) -> bytes | None:
        if not data:
            return None
        b = bytearray(data)
        for _ in range(n):
            k = rng.randrange(len(b))
            b[k] ^= 1 << rng.randrange(8)
        return bytes(b)

    return flip


def utf16(data: bytes, rng: random.Random) -> bytes | None:
    return data.decode("utf-8", "replace").encode("utf-16")


def latin1_name(data: bytes, rng: random.Random) -> bytes | None:
    """A word replaced by one with a Latin-1 (not UTF-8) byte."""
    words = list(re.finditer(rb"[A-Za-z]{3,}", data))
    if not words:
        return None
    m = words[rng.randrange(len(words))]
    return data[: m.start()] + b"caf\xe9" + data[m.end() :]


def crlf(data: bytes, rng: random.Random) -> bytes | None:
    return data.replace(b"\n", b"\r\n")


def cr_only(data: bytes, rng: random.Random) -> bytes | None:
    return data.replace(b"\n", b"\r")


def bom(data: bytes, rng: random.Random) -> bytes | None:
    return b"\xef\xbb\xbf" + data


def nul_bytes(data: bytes, rng: random.Random) -> bytes | None:
    k = rng.randrange(len(data) + 1)
    return data[:k] + b"\0" * 8 + data[k:]


def empty(data: bytes, rng: random.Random) -> bytes | None:
    return b""


def whitespace_only(data: bytes, rng: random.Random) -> bytes | None:
    return b" \n\t\n\n"


def repeat_file(data: bytes, rng: random.Random) -> bytes | None:
    return data + b"\n" + data


def huge_token(size: int) -> Mutation:
    """A word replaced by a ``size``-byte token (no spaces)."""

    def grow(data: bytes, rng: random.Random) -> bytes | None:
        words = list(re.finditer(rb"[A-Za-z]{3,}", data))
        if not words:
            return None
        m = words[rng.randrange(len(words))]
        return data[: m.start()] + b"x" * size + data[m.end() :]

    return grow


_NUMBER = re.compile(rb"(?<![\w.])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.])")


def replace_number(value: bytes, every: bool = False) -> Mutation:
    """One number (or every number) replaced by ``value``."""

    def put(data: bytes, rng: random.Random) -> bytes | None:
        found = list(_NUMBER.finditer(data))
        if not found:
            return None
        if every:
            return _NUMBER.sub(value, data)
        m = found[rng.randrange(len(found))]
        return data[: m.start()] + value + data[m.end() :]

    return put


def sub(pattern: bytes, replacement: bytes, count: int = 1) -> Mutation:
    """A regular-expression substitution; None when the pattern is absent."""
    rx = re.compile(pattern, re.MULTILINE)

    def apply(data: bytes, rng: random.Random) -> bytes | None:
        if not rx.search(data):
            return None
        return rx.sub(replacement, data, count=count)

    return apply


#: Mutations that apply to any text format, with their names.
GENERIC: dict[str, Mutation] = {
    **{f"truncate_{int(f * 100)}pct": truncate_at(f) for f in (0.0, 0.01, 0.1, 0.33, 0.5, 0.9,
                                                              0.99)},
    **{f"truncate_line_{int(f * 100)}pct": truncate_line(f) for f in (0.05, 0.5, 0.95)},
    "drop_line": drop_line,
    "duplicate_line": duplicate_line,
    "swap_lines": swap_lines,
    "break_line": break_line,
    "join_lines": join_lines,
    "garbage_1": garbage_bytes(1),
    "garbage_64": garbage_bytes(64),
    "insert_all_bytes": insert_bytes(GARBAGE),
    "flip_bits_3": flip_bits(3),
    "utf16": utf16,
    "latin1_name": latin1_name,
    "crlf": crlf,
    "cr_only": cr_only,
    "bom": bom,
    "nul_bytes": nul_bytes,
    "empty": empty,
    "whitespace_only": whitespace_only,
    "repeat_file": repeat_file,
    "huge_token": huge_token(2_000_000),
    "number_nan": replace_number(b"nan"),
    "number_inf": replace_number(b"inf"),
    "number_1e308": replace_number(b"1e308"),
    "number_neg": replace_number(b"-999999999"),
    "number_digits": replace_number(b"9" * 5000),
}


def mutate_all(data: bytes, mutations: dict[str, Mutation], seed: int,
               repeats: int = 1) -> Iterator[tuple[str, bytes]]:
    """``(name, mutated bytes)`` for each mutation that applies, ``repeats`` times for those
    that pick a random place (each with its own seed)."""
    for name, m in mutations.items():
        seen: set[bytes] = set()
        for r in range(repeats):
            out = m(data, random.Random(f"{seed}:{name}:{r}"))
            if out is None or out in seen:
                continue
            seen.add(out)
            yield (name if r == 0 else f"{name}#{r}"), out
