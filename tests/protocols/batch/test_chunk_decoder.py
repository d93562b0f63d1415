"""`ChunkDecoder`: a stream decoded in chunks of any size (down to one byte) gives the same
samples, times and counters as the whole stream decoded at once."""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orientbridge.imusim.synth_log import frame_block
from orientbridge.protocols import get_protocol
from orientbridge.protocols.batch import ChunkDecoder, SampleBatch

PROTOCOLS = ("xsens", "witmotion", "bno08x-rvc", "mpu6050-dmp")
ARRAYS = ("q", "q_norm", "offsets", "ends", "seq", "device_t", "euler", "accel", "gyro", "mag",
          "temp_c", "status")  # fmt: skip
CHUNKY = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def stream(protocol: str, seed: int) -> bytes:
    """Frames with garbage between them, a few flipped bytes and a cut frame at the end."""
    data, _ = frame_block(protocol, 120, 100.0, "tumble", seed, garbage=0.1)
    rng = np.random.default_rng(seed)
    raw = bytearray(data)
    for pos in rng.integers(0, len(raw), size=4):
        raw[pos] ^= 0x5A
    return bytes(raw[: len(raw) - 3])


def whole(protocol: str, data: bytes, times=None, starts=None):
    """The reference: one decode_batch of everything, times looked up per frame end."""
    out = get_protocol(protocol).decode_batch(data)
    where = out.ends - 1
    if times is None:
        return out, out.ends.astype(np.int64)
    idx = np.searchsorted(starts, where, side="right") - 1
    return out, np.asarray(times, dtype=np.int64)[idx]


def chunked(protocol: str, pieces, times, cuts, timed=True) -> tuple[list[SampleBatch], list]:
    """Records fed to a ChunkDecoder in chunks of ``cuts`` records each."""
    decoder = ChunkDecoder(get_protocol(protocol).decode_batch, timed=timed)
    batches, stamps, k = [], [], 0
    for size in cuts:
        if k >= len(pieces):
            break
        got, t = decoder.decode(pieces[k : k + size], times[k : k + size])
        batches.append(got)
        stamps.append(t)
        k += size
    if k < len(pieces):
        got, t = decoder.decode(pieces[k:], times[k:])
        batches.append(got)
        stamps.append(t)
    return decoder, batches, stamps


def assert_same(ref: SampleBatch, ref_t, decoder, batches, stamps) -> None:
    for name in ARRAYS:
        want = getattr(ref, name)
        parts = [getattr(b, name) for b in batches if len(b)]
        if want is None:
            assert all(p is None for p in parts), name
            continue
        got = np.concatenate(parts) if parts else want[:0]
        np.testing.assert_array_equal(got, want, err_msg=name)
    np.testing.assert_array_equal(np.concatenate(stamps), ref_t)
    assert decoder.stats == ref.stats


@pytest.mark.parametrize("protocol", PROTOCOLS)
@given(seed=st.integers(0, 2**16), sizes=st.lists(st.integers(1, 700), min_size=1, max_size=40))
@CHUNKY
def test_records_cut_anywhere_decode_as_the_whole_stream(protocol, seed, sizes):
    data = stream(protocol, seed)
    cuts = np.cumsum(sizes)
    cuts = np.unique(np.concatenate(([0], cuts[cuts < len(data)], [len(data)])))
    pieces = [data[a:b] for a, b in itertools.pairwise(cuts.tolist())]
    times = [1000 * i + 7 for i in range(len(pieces))]
    ref, ref_t = whole(protocol, data, times, cuts[:-1])
    rng = np.random.default_rng(seed)
    groups = rng.integers(1, 6, size=len(pieces)).tolist()
    decoder, batches, stamps = chunked(protocol, pieces, times, groups)
    assert_same(ref, ref_t, decoder, batches, stamps)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_error_marks_add_up_to_the_counters_at_record_times(protocol):
    data = stream(protocol, 11)
    pieces = [data[i : i + 50] for i in range(0, len(data), 50)]
    times = [10 * i for i in range(len(pieces))]
    decoder = ChunkDecoder(get_protocol(protocol).decode_batch, timed=True)
    marks = []
    for k in range(0, len(pieces), 7):
        decoder.decode(pieces[k : k + 7], times[k : k + 7])
        marks += decoder.errors
    assert sum(bad for _, bad, _ in marks) == decoder.stats.checksum_errors > 0
    assert sum(skip for _, _, skip in marks) == decoder.stats.skipped_bytes > 0
    assert {t for t, _, _ in marks} <= set(times)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_one_byte_chunks_of_an_untimed_capture(protocol):
    data = stream(protocol, 3)
    pieces = [data[i : i + 1] for i in range(len(data))]
    ref, ref_t = whole(protocol, data)
    decoder, batches, stamps = chunked(protocol, pieces, [None] * len(pieces), [1] * len(pieces),
                                       timed=False)  # fmt: skip
    assert_same(ref, ref_t, decoder, batches, stamps)
    assert decoder.pending < 300  # a cut frame, not the stream


def test_witmotion_samples_carry_sensor_packets_across_chunks():
    """The accel of a packet in chunk 1 reaches the angle sample in chunk 2."""
    data, ends = frame_block("witmotion", 3, 100.0, "tumble", 1, 0.0)
    # a factory unit's cycle is accel, gyro, angle, mag: chunk 1 ends before the first angle
    cut = int(ends[0]) - 22
    decoder = ChunkDecoder(get_protocol("witmotion").decode_batch, timed=False)
    first, _ = decoder.decode([data[:cut]])
    second, _ = decoder.decode([data[cut:]])
    ref = get_protocol("witmotion").decode_batch(data)
    assert len(first) == 0 and len(second) == 3
    np.testing.assert_array_equal(second.accel, ref.accel)
    assert not np.isnan(second.accel).any()
