"""Gzip-compressed logs: decompressed as they are read (several members, cut archives, seeks),
with the same samples as the plain log."""

import gzip

import numpy as np
import pytest

from orientbridge.export.chunks import LogChunks
from orientbridge.imusim.synth_log import write_synth_log
from orientbridge.logs import open_log
from orientbridge.logs.gz import GunzipStream, gunzip_size

DATA = bytes(np.random.default_rng(7).integers(0, 256, 300_000, dtype=np.uint8))


def test_the_stream_reads_every_member_and_seeks_both_ways(tmp_path):
    path = tmp_path / "two.gz"
    path.write_bytes(gzip.compress(DATA[:100_000]) + gzip.compress(DATA[100_000:]))
    assert gunzip_size(path) == (len(DATA), False)
    with GunzipStream(path) as f:
        assert f.read(10) == DATA[:10]
        f.seek(250_000)
        assert f.read(5) == DATA[250_000:250_005] and f.tell() == 250_005
        f.seek(99_998)  # back, across the members' edge
        assert f.read(4) == DATA[99_998:100_002]
        assert f.read() == DATA[100_002:] and f.read(1) == b""
        assert not f.cut


@pytest.mark.parametrize("keep", [0.3, 0.9])
def test_a_cut_archive_ends_quietly_at_the_cut(tmp_path, keep):
    packed = gzip.compress(DATA)
    path = tmp_path / "cut.gz"
    path.write_bytes(packed[: int(len(packed) * keep)])
    size, cut = gunzip_size(path)
    assert cut and 0 < size < len(DATA)
    with GunzipStream(path) as f:
        assert f.read() == DATA[:size] and f.cut
    reader = open_log(path)
    assert b"".join(r.data for r in reader) == DATA[:size]
    assert reader.tail_damaged and "gzip" in reader.damage[-1].reason


def test_damaged_bytes_inside_an_archive_end_it_there(tmp_path):
    packed = bytearray(gzip.compress(DATA))
    packed[len(packed) // 2 : len(packed) // 2 + 64] = bytes(64)
    path = tmp_path / "bad.gz"
    path.write_bytes(bytes(packed))
    size, cut = gunzip_size(path)
    assert cut and size <= len(DATA)  # stored blocks (random data) show it at the CRC
    with GunzipStream(path) as f:
        assert len(f.read()) == size and f.cut  # what came before the damage was found
    assert open_log(path).damage[-1].reason == "damaged tail: gzip stream cut short or damaged"


@pytest.mark.parametrize("suffix", [".oblog", ".bin"])
def test_a_gzipped_log_decodes_as_the_plain_one(tmp_path, suffix):
    plain = tmp_path / f"run{suffix}"
    write_synth_log(plain, "xsens", 20.0, 200.0, garbage=0.01, max_split=100)
    packed = tmp_path / f"run{suffix}.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))

    def decoded(path, **window):
        with LogChunks(path, "xsens", chunk_bytes=1 << 14, **window) as log:
            parts = [(c.t_ns, c.batch.q) for c in log]
            return np.concatenate([t for t, _ in parts]), np.concatenate([q for _, q in parts])

    for window in ({}, {"start_ns": 5_000_000_000, "stop_ns": 7_000_000_000}):
        t_plain, q_plain = decoded(plain, **window)
        t_gz, q_gz = decoded(packed, **window)
        assert len(t_plain) > 100
        np.testing.assert_array_equal(t_gz, t_plain)
        np.testing.assert_array_equal(q_gz, q_plain)
