"""Shared fixtures: the third-party data folder, the command line and the Hypothesis profile."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import pytest
from hypothesis import HealthCheck, settings

from motiontree.cli import main
from motiontree.graph.cache import CACHE_ENV

settings.register_profile(
    "motiontree",
    deadline=None,  # numba compiles on first use; a deadline would flag compilation, not bugs
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("motiontree")


def pytest_configure(config: pytest.Config) -> None:
    """Built graphs are cached in a folder of this test session (shared with the commands
    the tests start), never in the user's own cache."""
    os.environ[CACHE_ENV] = tempfile.mkdtemp(prefix="motiontree-test-cache-")


def pytest_unconfigure(config: pytest.Config) -> None:
    shutil.rmtree(os.environ.get(CACHE_ENV, ""), ignore_errors=True)



def _shared_data() -> Path:
    """``shared/data`` beside the checkout or beside a folder above it (a git worktree sits
    one level deeper than the main checkout)."""
    for folder in Path(__file__).resolve().parents[1:]:
        if (folder / "shared" / "data").is_dir():
            return folder / "shared" / "data"
    return Path(__file__).resolve().parents[2] / "shared" / "data"


SHARED_DATA = _shared_data()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The real third-party test data (CMU BVH, Moving AI maps); skips when absent, fails in CI."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"test data folder {SHARED_DATA} is missing in CI")
        pytest.skip(f"test data folder {SHARED_DATA} is absent")
    return SHARED_DATA


class CliResult(NamedTuple):
    """What a user of ``motiontree ARGS`` sees: the exit code, standard output and error."""

    code: int
    out: str
    err: str


Cli = Callable[..., CliResult]
"""The type of the ``cli`` fixture, for annotated tests: ``from conftest import Cli``."""


@pytest.fixture
def cli(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> Cli:
    """``cli(*args)`` runs ``motiontree *args`` in this process through the real entry point
    (so a user error is the one ``error: ...`` line with exit code 2) and returns a
    ``CliResult``; output printed before the call is discarded."""

    def run(*args: str) -> CliResult:
        capsys.readouterr()
        monkeypatch.setattr(sys, "argv", ["motiontree", *args])
        code = 0
        try:
            main()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return run
