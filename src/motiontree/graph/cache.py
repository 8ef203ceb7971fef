"""A disk cache of the built-in graphs, so that a process does not rebuild them.

Building ``builtin:default-segments`` (cutting the clips into decision points and baking every
exit's transition with foot locking) takes several seconds of CPU, and every process that
plays the default strategy needs it: ``play``, ``run``, each worker of an evaluation. The
built graph depends only on this package's code (the procedural library, the graph and
segment builders) and on numpy, so it is kept on disk under a key made from those.

Glossary:
- Cache folder: ``$MOTIONTREE_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/motiontree``, else
  ``~/.cache/motiontree``. ``MOTIONTREE_CACHE_DIR=off`` turns the cache off.
- Code key: the SHA-256 of the source of every module under ``motiontree/motion`` and
  ``motiontree/graph`` (file names and contents), of the package version and of the Python
  and numpy versions. Any change to the code that builds a graph gives a new key, so a stale
  entry is never read; old entries are left for the user to remove (a few MB each).
- Entry: ``builtin-NAME-KEY.pickle``, written to a temporary file beside it and renamed into
  place, so a reader sees a whole entry or none. An entry that cannot be read is built again
  and replaced. The folder is the user's own: it is trusted as the user's other caches are
  (pickle runs what a file says, so a folder other users can write to must not be used).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np

from motiontree.graph.model import MotionGraph

CACHE_ENV = "MOTIONTREE_CACHE_DIR"
_PACKAGE = Path(__file__).resolve().parents[1]
_KEYED_FOLDERS = ("motion", "graph")


def cache_dir() -> Path | None:
    """The cache folder (see the glossary), or None when the cache is off."""
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "no") else Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "motiontree"


@cache
def code_key() -> str:
    """The code key (see the glossary), 16 hex digits."""
    from motiontree import __version__

    h = hashlib.sha256()
    h.update(f"{__version__}|{sys.version_info[:3]}|{np.__version__}".encode())
    for folder in _KEYED_FOLDERS:
        for path in sorted((_PACKAGE / folder).rglob("*.py")):
            h.update(str(path.relative_to(_PACKAGE)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cached_graph(name: str, build: Callable[[], MotionGraph]) -> MotionGraph:
    """The built-in graph ``name`` from the cache, or ``build()`` and keep it there. The cache
    never fails a caller: an unreadable entry is rebuilt, an unwritable folder skipped."""
    folder = cache_dir()
    if folder is None:
        return build()
    path = folder / f"builtin-{name}-{code_key()}.pickle"
    try:
        with open(path, "rb") as f:
            graph = pickle.load(f)
        if isinstance(graph, MotionGraph):
            return graph
    except Exception:  # none yet, or a damaged or foreign entry: build it (again)
        pass
    graph = build()
    _store(path, graph)
    return graph


def _store(path: Path, graph: MotionGraph) -> None:
    """Write ``graph`` to ``path`` through a temporary file and a rename; skip on any error
    (a read-only home, a full disk): the cache is only a shortcut."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            pickle.dump(graph, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
