"""`.oblog` runs read at once (sync, chain, one CRC pass for the run, payloads cut out in
bulk) give the same records and damage reports as reading record by record, whatever the
payloads hold (sync pairs and record headers inside them), the damage and the block edges."""

import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orientbridge.logs import NOTE, RX, TX, Record, create_log, oblog, open_log
from orientbridge.logs.oblog import SYNC, _valid_run_crc

RUNS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def fake_head(length: int) -> bytes:
    """A record header (no payload): what a payload may happen to hold."""
    return struct.pack("<2sBBIq", SYNC, 0, 0, length, 5)


payload = st.one_of(
    st.binary(max_size=120),
    st.just(SYNC * 3),
    st.integers(0, 80).map(lambda n: fake_head(n) + bytes(n) + b"\0\0\0\0"),
    st.integers(0, 200).map(fake_head),
    st.sampled_from([bytes(88), b"\x55" * 11, bytes(19)]),  # runs of one length
)


def read(path, one_by_one: bool, block: int):
    with pytest.MonkeyPatch.context() as m:
        m.setattr(oblog, "READ_BLOCK", block)
        if one_by_one:
            m.setattr(oblog, "_RUN_MIN", 1 << 62)
        reader = open_log(path)
        records = list(reader)
        return records, reader.damage, reader.offset


@RUNS
@given(
    payloads=st.lists(st.tuples(payload, st.integers(1, 12)), min_size=1, max_size=150),
    flips=st.lists(st.tuples(st.integers(0, 1 << 20), st.integers(0, 255)), max_size=4),
    cut=st.integers(0, 400),
    block=st.sampled_from([4096, 5000, 1 << 18]),
)
def test_runs_read_at_once_match_records_read_one_by_one(
    tmp_path_factory, payloads, flips, cut, block
):
    path = tmp_path_factory.mktemp("runs") / "r.oblog"
    kinds = (RX, RX, RX, TX, NOTE)
    written, t = [], 0
    with create_log(path, protocol="xsens") as w:
        while sum(len(r.data) + 20 for r in written) < 12_000:  # runs over several blocks
            for data, repeat in payloads:
                for _ in range(repeat):  # runs of one length, or ever-changing lengths
                    written.append(Record(t, kinds[t % len(kinds)], data))
                    w.write(written[-1].direction, data, t)
                    t += 1
    raw = bytearray(path.read_bytes())
    first = raw.index(SYNC)  # the header is another test's business
    for pos, value in flips:
        raw[first + pos % (len(raw) - first)] = value
    if cut:
        del raw[-cut:]
    path.write_bytes(bytes(raw))
    fast = read(path, False, block)
    slow = read(path, True, block)
    assert fast == slow
    if not flips and not cut:
        assert fast[0] == written and not fast[1]


def test_a_corrupt_record_in_a_run_ends_the_run_before_it(tmp_path):
    path = tmp_path / "c.oblog"
    records = [Record(i, RX, bytes([i % 256]) * 40) for i in range(500)]
    with create_log(path, protocol="xsens") as w:
        for r in records:
            w.write(r.direction, r.data, r.t_ns)
    raw = bytearray(path.read_bytes())
    at = raw.index(b"\xb0\x1b") + 300 * (40 + oblog.RECORD_OVERHEAD) + 20  # record 300's payload
    raw[at] ^= 0x01
    path.write_bytes(bytes(raw))
    got, damage, _ = read(path, False, 1 << 18)
    assert got == records[:300] + records[301:]
    assert len(damage) == 1 and "bad crc" in damage[0].reason
    assert (got, damage) == read(path, True, 1 << 18)[:2]


@pytest.mark.parametrize("sizes", [[20], [20, 20, 20], [21, 500, 20, 20, 77], [1 << 16, 24]])
def test_the_crc_of_a_run_of_valid_records_depends_only_on_their_lengths(sizes):
    rng = np.random.default_rng(len(sizes))
    run = b""
    for size in sizes:
        body = rng.integers(0, 256, size - 4, dtype=np.uint8).tobytes()
        run += body + struct.pack("<I", zlib.crc32(body))
    assert zlib.crc32(run) == _valid_run_crc(np.array(sizes))
