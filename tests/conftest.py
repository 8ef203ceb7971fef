"""Shared fixtures: the third-party data folder and the Hypothesis profile."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "motiontree",
    deadline=None,  # numba compiles on first use; a deadline would flag compilation, not bugs
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("motiontree")

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The real third-party test data (CMU BVH, Moving AI maps); skips when absent, fails in CI."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"test data folder {SHARED_DATA} is missing in CI")
        pytest.skip(f"test data folder {SHARED_DATA} is absent")
    return SHARED_DATA
