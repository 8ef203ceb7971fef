"""Reading a scene file's text, with the one-line error a user sees when it cannot be read."""

from __future__ import annotations

from pathlib import Path

from motiontree.errors import InputError


def read_text(path: Path) -> str:
    """The UTF-8 text of the file at ``path``; ``InputError`` naming the file when it is
    missing, a folder, not UTF-8 or unreadable."""
    if not path.exists():
        raise InputError("no such file", path=str(path))
    if not path.is_file():
        raise InputError("not a file", path=str(path))
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not a UTF-8 text file ({exc.reason} at byte {exc.start})",
                         path=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", path=str(path)) from None
