"""A raw capture read in blocks hands over the records reading it record by record gives."""

from hypothesis import given, settings
from hypothesis import strategies as st

from orientbridge.logs.base import LogReader
from orientbridge.logs.raw import RawReader


@settings(max_examples=30, deadline=None)
@given(size=st.integers(0, 70_000), chunk=st.sampled_from([1, 7, 4096]), start=st.integers(0, 9000))
def test_blocks_hold_the_records_of_iteration(tmp_path_factory, size, chunk, start):
    path = tmp_path_factory.mktemp("raw") / "c.bin"
    path.write_bytes(bytes(range(256)) * (size // 256) + bytes(size % 256))
    fast, slow = RawReader(path, chunk), RawReader(path, chunk)
    fast.seek_offset(start)
    slow.seek_offset(start)
    got = [r for block in fast.blocks() for r in block.records()]
    assert got == list(slow) == [r for b in LogReader.blocks(slow) for r in b.records()]
    assert fast.offset == slow.offset == size  # to the end, wherever it started
