"""Lines written from a float matrix with the glue put in place (`output.rowtext`): the same
bytes as joining, row by row, each number's ``repr`` with the glue, for any layout and any
numbers (tiny, huge, negative zero, NaN, inf), with orjson and with the standard library."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orientbridge.output import rowtext

#: glue text: what JSON keys, brackets and CSV text cells are made of, "null"'s letters too
GLUE = st.binary(max_size=40).map(lambda b: bytes(c for c in b if c not in b"\x00\n"))
GLUE = GLUE | st.sampled_from([b"", b",", b'],"t":', b'{"protocol":"xsens","q":[', b",,,,,"])


def reference(glue, cells, empty_nan: bool) -> bytes:
    """Row by row: the glue and each value's repr (int for integer cells), not finite ->
    null or nothing."""
    n = len(cells[0].values)
    out = []
    for i in range(n):
        parts = [glue[0]]
        for j, cell in enumerate(cells):
            row = cell.values[i] if cell.values.ndim == 1 else cell.values[i].tolist()
            values = [float(row)] if cell.values.ndim == 1 else row
            texts = []
            for v in values:
                if not math.isfinite(v):
                    texts.append("" if empty_nan else "null")
                else:
                    texts.append(str(int(v)) if cell.integer else repr(v))
            parts.append(",".join(texts).encode())
            parts.append(glue[j + 1])
        out.append(b"".join(parts))
    return b"".join(out)


def numbers(draw, n: int, width: int) -> np.ndarray:
    """Mostly ordinary numbers (orjson's text), a few of any size or not finite."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    values = rng.standard_normal((n, width)) * 10.0 ** rng.integers(-3, 4, (n, width))
    for _ in range(draw(st.integers(0, 6))):
        i, k = draw(st.integers(0, n - 1)), draw(st.integers(0, width - 1))
        values[i, k] = draw(
            st.floats(allow_nan=True, allow_infinity=True)
            | st.sampled_from([0.0, -0.0, 1e-5, 2.5e-5, -9.999e-5, 1e-7, 5e-324, 1e16, 1e300])
        )
    return values


@st.composite
def layouts(draw):
    n = draw(st.integers(1, 300))
    count = draw(st.integers(1, 5))
    cells = []
    for _ in range(count):
        if draw(st.booleans()) and draw(st.booleans()):  # an integer column, some empty
            values = np.array(draw(st.lists(st.integers(-(10**14), 10**14), min_size=n,
                                            max_size=n)), dtype=np.float64)  # fmt: skip
            if draw(st.booleans()):
                values[np.random.default_rng(n).random(n) < 0.2] = np.nan
            cells.append(rowtext.Cell(values, integer=True))
        else:
            width = draw(st.integers(1, 4))
            values = numbers(draw, n, width)
            cells.append(rowtext.Cell(values[:, 0] if width == 1 else values))
    glue = [draw(GLUE) for _ in range(count + 1)]
    glue[-1] += b"\n"
    return glue, cells


@settings(max_examples=150, deadline=None)
@given(layout=layouts(), empty_nan=st.booleans(), fast=st.booleans())
def test_lines_are_the_values_repr_with_the_glue(layout, empty_nan, fast):
    glue, cells = layout
    if any(c.integer and np.isnan(c.values).any() for c in cells) and not empty_nan:
        cells = [rowtext.Cell(np.nan_to_num(c.values), True) if c.integer else c for c in cells]
    assert rowtext.fits(glue, cells, empty_nan)
    assert rowtext.lines(glue, cells, empty_nan, fast) == reference(glue, cells, empty_nan)


@pytest.mark.parametrize("dirty", [0, 1, 5, 200, 2048])
def test_rows_with_numbers_below_1e4_among_many(dirty):
    """A few rows written again (numbers orjson writes otherwise than repr), or all of them."""
    rng = np.random.default_rng(dirty)
    values = rng.standard_normal((2048, 3))
    rows = rng.choice(2048, dirty, replace=False)
    values[rows, rng.integers(0, 3, dirty)] = rng.choice([1e-5, -3.3e-5, 1e-7, 4e-300], dirty)
    seq = rowtext.Cell(np.arange(2048, dtype=np.float64), integer=True)
    glue = [b'{"seq":', b',"v":[', b"]}\n"]
    cells = [seq, rowtext.Cell(values)]
    assert rowtext.lines(glue, cells, False) == reference(glue, cells, False)


def test_what_it_cannot_write_is_refused():
    cell = rowtext.Cell(np.zeros(3))
    assert not rowtext.fits([b"a", b"b"], [cell], True)  # no newline at the end
    assert not rowtext.fits([b"a\x00", b"\n"], [cell], True)
    assert not rowtext.fits([b"a\n", b"\n"], [cell], True)
    integers = rowtext.Cell(np.array([np.nan, 5.0]), integer=True)
    assert rowtext.fits([b"", b"\n"], [integers], True)  # CSV: an empty cell
    assert not rowtext.fits([b"", b"\n"], [integers], False)  # JSON: no room for null
    assert not rowtext.fits([b"", b"\n"], [rowtext.Cell(np.array([1e16]), integer=True)], True)
    assert not rowtext.fits([b"", b"\n"], [rowtext.Cell(np.array([0.5]), integer=True)], True)
