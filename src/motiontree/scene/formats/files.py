"""Reading a scene file's text, with the one-line error a user sees when it cannot be read."""

from __future__ import annotations

from pathlib import Path

from motiontree.io import LIMITS
from motiontree.io import read_text as _read_text


def read_text(path: Path, what: str = "file",
              max_bytes: int = LIMITS.max_file_bytes) -> str:
    """The UTF-8 text of the scene file at ``path``; ``InputError`` naming the file when it is
    missing, not a regular file, too large, not UTF-8 or unreadable (see ``motiontree.io``)."""
    return _read_text(path, what, max_bytes)
