"""The fixed-memory histogram's quantiles against exact nearest-rank quantiles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orientbridge.quantiles import Histogram


def nearest_rank(values, p):
    data = sorted(values)
    return data[max(1, math.ceil(p / 100 * len(data))) - 1]


def test_quantiles_of_a_long_stream_are_within_the_stated_bound():
    rng = np.random.default_rng(3)
    values = np.abs(rng.normal(0.0, 0.02, 200_000)).tolist()  # radians, like tracking errors
    hist = Histogram(1e-6, math.pi, 0.005)
    hist.extend(values)
    assert hist.count == len(values) and hist.min == min(values) and hist.max == max(values)
    assert hist.mean == pytest.approx(sum(values) / len(values))
    for p in (0, 1, 25, 50, 90, 95, 99, 99.9, 100):
        exact = nearest_rank(values, p)
        assert abs(hist.quantile(p) - exact) <= 0.005 * exact + 1e-12, p


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0.0, 10.0, allow_nan=False), min_size=1, max_size=300),
    st.floats(0.0, 100.0),
)
def test_any_quantile_is_within_half_a_percent_or_half_of_lo(values, p):
    hist = Histogram(1e-3, 5.0, 0.005)
    hist.extend(values)
    exact = nearest_rank(values, p)
    got = hist.quantile(p)
    if exact < hist.lo:
        assert got <= hist.lo and abs(got - exact) <= hist.lo / 2 + 1e-12
    elif exact >= hist.hi:
        # above the range: hi (or the exact minimum if that is higher), or the exact maximum
        assert got in (max(hist.hi, hist.min), exact) and got <= exact
    else:
        assert abs(got - exact) <= 0.005 * exact + 1e-12


def test_memory_does_not_grow_with_the_count():
    hist = Histogram(1e-6, math.pi, 0.005)
    size = len(hist._counts)
    for k in range(50_000):
        hist.add((k % 1000) * 1e-3)
    assert len(hist._counts) == size < 1600  # about 1,500 counters from 1e-6 to pi


def test_empty_nan_and_bad_arguments():
    hist = Histogram(1e-6, 1.0)
    assert not hist and math.isnan(hist.quantile(50)) and math.isnan(hist.mean)
    hist.add(float("nan"))
    assert hist.count == 0
    with pytest.raises(ValueError, match=r"0\.\.100"):
        hist.quantile(101)
    with pytest.raises(ValueError, match="0 < lo < hi"):
        Histogram(0.0, 1.0)
    with pytest.raises(ValueError, match="relative_error"):
        Histogram(1e-6, 1.0, 0.0)
