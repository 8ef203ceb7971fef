"""The disk cache of the built-in graphs: what it gives back is what a build gives, a damaged
entry is rebuilt, the cache can be turned off, and any change to the code makes a new key."""

from __future__ import annotations

import dataclasses
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from motiontree.graph import cache as graph_cache
from motiontree.graph.builtin import _build


def _assert_same(a: object, b: object, where: str = "graph") -> None:
    """``a`` and ``b`` hold the same values: dataclass fields, sequences, dicts and arrays
    compared one by one (pickled bytes can differ for equal objects)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, list | tuple):
        assert isinstance(b, type(a)) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif hasattr(a, "toarray"):  # a scipy sparse matrix
        np.testing.assert_array_equal(a.toarray(), b.toarray(), err_msg=where)
    else:
        assert a == b, where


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
    _assert_same(again, first)
    _assert_same(again, _build("default"))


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
