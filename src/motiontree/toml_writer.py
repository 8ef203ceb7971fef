"""TOML values as text, for the files the program writes (graph specs, scenes).

Python's ``tomllib`` only reads; these few writers are the other half, shared by every
writer so that each value is spelled one way. Reading their output with ``tomllib`` gives the
value back exactly.
"""

from __future__ import annotations

from collections.abc import Iterable


def toml_str(text: str) -> str:
    """``text`` as a TOML basic string: quotes and backslashes escaped, and every character
    that is not printable (control characters, line breaks, format characters) as a
    ``\\uXXXX`` or ``\\UXXXXXXXX`` escape, so the result is one line.

    ``text`` holds no surrogate code points (they cannot be written as UTF-8 or TOML)."""
    out = text.replace("\\", "\\\\").replace('"', '\\"')
    return '"' + "".join(c if c.isprintable() else _escape(c) for c in out) + '"'


def _escape(c: str) -> str:
    code = ord(c)
    return f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}"


def toml_float(x: float) -> str:
    """``x`` as a TOML float (shortest exact decimal; ``inf``, ``-inf`` and ``nan`` as TOML
    spells them)."""
    return repr(float(x))


def toml_floats(values: Iterable[float]) -> str:
    """An inline TOML array of floats: ``[1.0, 2.5]``."""
    return "[" + ", ".join(toml_float(v) for v in values) + "]"
