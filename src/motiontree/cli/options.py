"""Range checks of command-line options, one line each (``error: --view-cell must be ...``).

Typer checks an option's type (a word where a number belongs gets the usual usage message);
these check what a type cannot: that a float is finite and in range, and that a run's length
stays within ``motiontree.io.LIMITS``.
"""

from __future__ import annotations

from motiontree.errors import InputError
from motiontree.io import LIMITS, check_float

#: A seed is what numpy's generators take: a non-negative integer; 64 bits is plenty.
MAX_SEED = 2**64 - 1


def float_option(value: float, name: str, lo: float, hi: float, *, lo_open: bool = False,
                 unit: str = "") -> float:
    """``value`` of option ``name`` if finite and in ``[lo, hi]`` (``(lo, hi]`` with
    ``lo_open``); else ``InputError`` stating the range."""
    return check_float(value, name, lo, hi, lo_open=lo_open, unit=unit)


def seed_option(value: int, name: str = "--seed") -> int:
    """``value`` if it is a seed numpy takes (``0 .. 2**64 - 1``); else ``InputError``."""
    if not 0 <= value <= MAX_SEED:
        raise InputError(f"{name} must be an integer in [0, 2**64 - 1], got {value}")
    return value


def run_length_option(seconds: float, interval_ms: float) -> None:
    """``InputError`` unless a run of ``seconds`` at frames of ``interval_ms`` is within the
    limits: at most ``LIMITS.max_sim_s`` simulated and ``LIMITS.max_run_frames`` frames, and
    frames no shorter than ``LIMITS.min_interval_ms``."""
    float_option(seconds, "--seconds", 0.0, LIMITS.max_sim_s, lo_open=True, unit="s")
    float_option(interval_ms, "--interval-ms", LIMITS.min_interval_ms, 1e3, unit="ms")
    frames = seconds * 1e3 / interval_ms
    if frames > LIMITS.max_run_frames:
        raise InputError(f"--seconds {seconds:g} at --interval-ms {interval_ms:g} is "
                         f"{frames:.3g} frames, more than the limit of {LIMITS.max_run_frames}")
