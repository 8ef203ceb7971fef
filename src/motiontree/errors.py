"""The one exception type a user may see, turned into ``error: ...`` and exit code 2 by the CLI."""

from __future__ import annotations

_MAX_PATH_SHOWN = 240


class InputError(Exception):
    """Bad user input: a malformed file, an unknown name, an invalid scene or graph.

    The message is one line that names the file (and line, where known) and the problem,
    e.g. ``walk.bvh:12: expected 6 numbers, got 5``.
    """

    def __init__(self, message: str, path: str | None = None, line: int | None = None) -> None:
        where = ""
        if path is not None and len(path) > _MAX_PATH_SHOWN:
            # A path can come from a file's contents (a clip's 'file'): never echo it whole.
            path = f"{path[: _MAX_PATH_SHOWN // 2]}...({len(path)} characters)"
        if path is not None:
            where = f"{path}:{line}: " if line is not None else f"{path}: "
        super().__init__(where + message)
        self.problem = message
        self.path = path
        self.line = line
