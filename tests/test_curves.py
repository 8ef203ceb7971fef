"""The easing curves of ``motion.curves``: their closed forms, symmetry, clamping, and the
float and array forms agreeing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from motiontree.motion.curves import smootherstep, smootherstep_rate, smoothstep

CURVES = [smoothstep, smootherstep]
inside = st.floats(0.0, 1.0)


@pytest.mark.parametrize("curve", CURVES)
@given(u=inside)
def test_each_curve_is_symmetric_about_its_middle(curve, u):
    """``f(1 - u) = 1 - f(u)``: the ease out mirrors the ease in."""
    assert curve(1.0 - u) == pytest.approx(1.0 - curve(u), abs=1e-12)


@pytest.mark.parametrize("curve", CURVES)
@given(u=st.floats(-1e6, 1e6))
def test_each_curve_clamps_outside_the_unit_interval_and_agrees_as_an_array(curve, u):
    """Below 0 the curve is 0, above 1 it is 1, in between within [0, 1]; the float
    and the array forms give the same number."""
    v = curve(u)
    assert isinstance(v, float)
    if u <= 0.0:
        assert v == 0.0
    elif u >= 1.0:
        assert v == 1.0
    else:
        assert 0.0 <= v <= 1.0
    arr = curve(np.array([u, u]))
    assert arr.dtype == np.float64 and arr.shape == (2,)
    assert arr[0] == pytest.approx(v, abs=1e-15)


@pytest.mark.parametrize("curve", CURVES)
def test_each_curve_rises_monotonically_with_flat_ends(curve):
    """Non-decreasing on [0, 1], and the slope at both ends is zero (a C1 join)."""
    u = np.linspace(0.0, 1.0, 2001)
    v = curve(u)
    assert np.all(np.diff(v) >= 0.0)
    h = 1e-6
    assert curve(h) / h < 1e-5 and (1.0 - curve(1.0 - h)) / h < 1e-5


def test_the_closed_forms():
    """Cubic ``3u^2 - 2u^3`` and quintic ``6u^5 - 15u^4 + 10u^3`` at a few points."""
    u = np.array([0.1, 0.25, 0.5, 0.8])
    np.testing.assert_allclose(smoothstep(u), 3 * u**2 - 2 * u**3, rtol=1e-14)
    np.testing.assert_allclose(smootherstep(u), 6 * u**5 - 15 * u**4 + 10 * u**3, rtol=1e-14)
    assert smoothstep(0.5) == smootherstep(0.5) == 0.5
    assert smoothstep(0.25) != smootherstep(0.25)  # two curves, not one under two names


def test_smootherstep_has_zero_curvature_at_its_ends_and_smoothstep_does_not():
    """The quintic's second derivative vanishes at 0; the cubic's is 6 there."""
    h = 1e-4
    second = [(f(2 * h) - 2 * f(h) + f(0.0)) / h**2 for f in (smoothstep, smootherstep)]
    assert second[0] == pytest.approx(6.0, rel=1e-3)
    assert abs(second[1]) < 1e-2


@given(u=st.floats(0.001, 0.999))
def test_smootherstep_rate_is_its_derivative(u):
    """The rate matches a central difference inside (0, 1)."""
    h = 1e-6
    numeric = (smootherstep(u + h) - smootherstep(u - h)) / (2 * h)
    assert float(smootherstep_rate(u)) == pytest.approx(numeric, abs=1e-6)


def test_smootherstep_rate_is_zero_outside():
    """Where the clamped curve is flat its rate is 0."""
    np.testing.assert_array_equal(smootherstep_rate(np.array([-1.0, 0.0, 1.0, 2.0])), 0.0)
