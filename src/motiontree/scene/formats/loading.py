"""``load_scene``: a scene from a built-in name or a file, by the file's suffix."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_float
from motiontree.scene.formats.ascii import parse_ascii_maze
from motiontree.scene.formats.files import read_text
from motiontree.scene.formats.movingai import read_movingai_map
from motiontree.scene.formats.toml import parse_toml_scene
from motiontree.scene.model import (
    DEFAULTS,
    Scene,
    SceneDefaults,
    check_scene,
)

_SUFFIXES: Mapping[str, str] = {".toml": "toml", ".txt": "ascii", ".maze": "ascii",
                                ".map": "movingai"}


def load_scene(
    spec: str,
    cell_m: float | None = None,
    wall_height_m: float | None = None,
    *,
    check: bool = True,
    defaults: SceneDefaults = DEFAULTS,
) -> Scene:
    """Load ``builtin:NAME``, a ``.toml`` scene, a ``.txt``/``.maze`` ASCII maze or a ``.map``.

    ``cell_m`` (grid cell, metres) and ``wall_height_m`` apply to the grid formats and the
    built-ins; ``None`` means the file's header or ``defaults`` (1.5 m cells, 2.5 m walls).
    With ``check`` the scene is validated and its first problem raised as ``InputError``.
    """
    if cell_m is not None:
        check_float(cell_m, "the cell size", LIMITS.min_cell_m, LIMITS.max_cell_m, unit="m",
                    source=spec)
    if wall_height_m is not None:
        check_float(wall_height_m, "the wall height", 0.0, LIMITS.max_cell_m, lo_open=True,
                    unit="m", source=spec)
    if spec.startswith("builtin:"):
        from motiontree.scene.builtin import builtin_scene

        scene = builtin_scene(spec.removeprefix("builtin:"), cell_m, wall_height_m, defaults)
    else:
        path = Path(spec)
        fmt = _SUFFIXES.get(path.suffix.lower())
        if fmt is None:
            raise InputError("unknown scene format (expected builtin:NAME, .toml, .txt, .maze "
                             "or .map)", path=spec)
        readers: dict[str, Callable[[], Scene]] = {
            "toml": lambda: parse_toml_scene(read_text(path, max_bytes=LIMITS.max_document_bytes),
                                             spec, defaults),
            "ascii": lambda: parse_ascii_maze(read_text(path), spec, cell_m, wall_height_m,
                                              defaults),
            "movingai": lambda: read_movingai_map(path, cell_m, wall_height_m, defaults),
        }
        scene = readers[fmt]()
    return check_scene(scene, defaults) if check else scene
