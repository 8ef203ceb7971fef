"""The disk cache of the built-in graphs: what it gives back is what a build gives, a damaged
entry is rebuilt, the cache can be turned off, and any change to the code makes a new key."""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import pytest

from motiontree.graph import cache as graph_cache
from motiontree.graph.builtin import _build


@pytest.fixture
def folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv(graph_cache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_an_entry_gives_back_the_graph_a_build_gives(folder: Path) -> None:
    built = []

    def build():
        built.append(1)
        return _build("default")

    first = graph_cache.cached_graph("default", build)
    (entry,) = folder.iterdir()
    assert entry.name == f"builtin-default-{graph_cache.code_key()}.pickle"
    again = graph_cache.cached_graph("default", build)
    assert len(built) == 1 and again is not first
    assert pickle.dumps(again) == pickle.dumps(first) == pickle.dumps(_build("default"))
    assert again.clipset.names == first.clipset.names
    assert (again.edges() == first.edges()).all()


def test_a_damaged_entry_is_built_again_and_replaced(folder: Path) -> None:
    graph_cache.cached_graph("default", lambda: _build("default"))
    (entry,) = folder.iterdir()
    entry.write_bytes(b"not a pickle")
    built = []
    g = graph_cache.cached_graph("default", lambda: built.append(1) or _build("default"))
    assert built == [1] and g.clipset.names == _build("default").clipset.names
    assert pickle.loads(entry.read_bytes()).clipset.names == g.clipset.names


def test_off_writes_nothing_and_an_unwritable_folder_is_skipped(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(graph_cache.CACHE_ENV, "off")
    assert graph_cache.cache_dir() is None
    names = _build("default").clipset.names
    g = graph_cache.cached_graph("default", lambda: _build("default"))
    assert g.clipset.names == names
    blocker = tmp_path / "a file"
    blocker.write_text("x")
    monkeypatch.setenv(graph_cache.CACHE_ENV, str(blocker / "cache"))
    g = graph_cache.cached_graph("default", lambda: _build("default"))
    assert g.clipset.names == names and blocker.read_text() == "x"


def test_the_key_follows_every_source_file_that_builds_a_graph(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "motiontree"
    for sub in graph_cache._KEYED_FOLDERS:
        shutil.copytree(graph_cache._PACKAGE / sub, package / sub,
                        ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(graph_cache, "_PACKAGE", package)
    keys = []
    for edit in (None, package / "motion" / "library.py", package / "graph" / "segments.py"):
        if edit is not None:
            edit.write_text(edit.read_text() + "\n# changed\n")
        graph_cache.code_key.cache_clear()
        keys.append(graph_cache.code_key())
    graph_cache.code_key.cache_clear()
    assert len(set(keys)) == 3
