"""Quaternion helpers (motion.quat)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from motiontree.motion.quat import _cross

finite = st.floats(-1e3, 1e3, allow_nan=False, width=64)


@given(arrays(np.float64, (4, 3), elements=finite), arrays(np.float64, (1, 3), elements=finite))
def test_cross_gives_the_bits_of_numpy_cross(a, b):
    """The rotation helper's cross product equals ``np.cross`` bit for bit, broadcasting
    included, so replays stay bit-identical."""
    assert np.array_equal(_cross(a, b), np.cross(a, b))
    assert np.array_equal(_cross(b, a), np.cross(b, a))
