"""The vectorised helpers under the batch decoders, against the plain definition."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from orientbridge.protocols.batch import window_sums


@given(data=st.binary(max_size=300), width=st.integers(1, 70))
def test_window_sums_are_the_byte_sums_mod_256_of_every_window(data, width):
    arr = np.frombuffer(data, dtype=np.uint8)
    want = [sum(data[i : i + width]) % 256 for i in range(len(data) - width + 1)]
    got = window_sums(arr, width)
    assert got.dtype == np.uint8 and got.tolist() == want
