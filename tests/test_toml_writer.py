"""The TOML value writers: whatever they write, ``tomllib`` reads back as the same value."""

from __future__ import annotations

import math
import tomllib

from hypothesis import given
from hypothesis import strategies as st

from motiontree.toml_writer import toml_float, toml_floats, toml_str


@given(text=st.text(st.characters(exclude_categories=["Cs"])))
def test_any_string_reads_back_unchanged_on_one_line(text):
    """Quotes, backslashes, control characters, line breaks and astral characters survive the
    round trip through ``tomllib``, and the written value is a single line."""
    written = toml_str(text)
    assert "\n" not in written and "\r" not in written
    assert tomllib.loads(f"k = {written}\n")["k"] == text


def test_control_characters_are_escaped_not_written_raw():
    """A NUL, a tab-free control byte and DEL become escapes TOML accepts."""
    assert toml_str("a\x00b\x1f\x7f") == '"a\\u0000b\\u001f\\u007f"'
    assert toml_str('say "hi" \\ bye') == '"say \\"hi\\" \\\\ bye"'


@given(x=st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_reads_back_exactly(x):
    """Every float, including infinities, NaN and -0.0, reads back bit for bit (NaN as NaN)."""
    got = tomllib.loads(f"x = {toml_float(x)}\n")["x"]
    if math.isnan(x):
        assert math.isnan(got)
    else:
        assert got == x and math.copysign(1.0, got) == math.copysign(1.0, x)


@given(xs=st.lists(st.floats(allow_nan=False), max_size=8))
def test_a_float_list_reads_back_as_the_same_list(xs):
    """An inline array of floats reads back element for element."""
    assert tomllib.loads(f"v = {toml_floats(xs)}\n")["v"] == xs
