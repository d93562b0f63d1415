"""Bad input: random bytes, bit flips, truncations and splices never fool the parser."""

import math
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from orientbridge.protocols.base import Sample
from orientbridge.protocols.mavlink import (
    MavlinkParser,
    encode_attitude,
    encode_attitude_quaternion,
)
from orientbridge.protocols.mavlink.parser import _frame_v1, _frame_v2
from tests.protocols.golden_records import assert_unit

FUZZ = settings(max_examples=60, deadline=None)


def _frames(n=6):
    out = []
    for i in range(n):
        angle = 0.3 * i + 0.1
        q = (math.cos(angle), math.sin(angle) * 0.6, 0.0, math.sin(angle) * 0.8)
        s = Sample("mavlink", q, 0, device_t=float(i + 1), seq=i, gyro=(0.01 * i, 0.0, 0.0))
        encode = encode_attitude if i % 2 else encode_attitude_quaternion
        out.append(encode(s, version=1 + i % 2 if i % 3 else 2))
    return out


FRAMES = _frames()
STREAM = b"".join(FRAMES)


def _decode(data, step=None):
    parser = MavlinkParser()
    if step is None:
        return parser.feed(data, t_ns=0), parser
    out = []
    for i in range(0, len(data), step):
        out += parser.feed(data[i : i + step], t_ns=0)
    return out, parser


def _seqs(samples):
    return [s.seq for s in samples]


@FUZZ
@given(st.binary(max_size=2000), st.integers(1, 64))
def test_random_bytes_never_raise_and_emit_only_unit_quaternions(data, step):
    samples, parser = _decode(data, step)
    for s in samples:
        assert_unit(s.q)
    assert parser.stats.bytes == len(data)


@FUZZ
@given(st.integers(0, len(STREAM) * 8 - 1), st.integers(1, 50))
def test_a_bit_flip_loses_at_most_the_frame_it_hits(bit, step):
    data = bytearray(STREAM)
    data[bit // 8] ^= 1 << (bit % 8)
    samples, _ = _decode(bytes(data), step)
    hit = next(i for i, end in enumerate(_ends()) if bit // 8 < end)
    wanted = [i for i in range(len(FRAMES)) if i != hit]
    got = _seqs(samples)
    assert set(got) <= set(range(len(FRAMES)))
    assert [i for i in got if i != hit] == wanted


def _ends():
    ends, total = [], 0
    for f in FRAMES:
        total += len(f)
        ends.append(total)
    return ends


@FUZZ
@given(st.integers(0, len(STREAM)))
def test_truncation_keeps_every_complete_frame(cut):
    samples, _ = _decode(STREAM[:cut])
    assert _seqs(samples) == [i for i, end in enumerate(_ends()) if end <= cut]


@FUZZ
@given(st.lists(st.tuples(st.integers(0, len(FRAMES)), st.binary(min_size=1, max_size=80))))
def test_garbage_spliced_between_frames_is_skipped(splices):
    inserts = dict(splices)
    data = b"".join(inserts.get(i, b"") + f for i, f in enumerate(FRAMES)) + inserts.get(
        len(FRAMES), b""
    )
    # Trailing filler completes any false frame start the parser may still be waiting on.
    samples, parser = _decode(data + bytes(300), 7)
    # Garbage ending in a frame start byte may swallow at most the frame right after it.
    assert set(_seqs(samples)) <= set(range(len(FRAMES)))
    assert len(samples) >= len(FRAMES) - len(inserts)
    if not inserts:
        assert parser.stats.skipped_bytes == 300  # the filler only


@FUZZ
@given(st.binary(min_size=1, max_size=300))
def test_resync_within_one_frame_after_garbage(garbage):
    samples, _ = _decode(garbage + STREAM + STREAM)
    # Whatever the garbage, the second copy of the stream decodes completely.
    assert _seqs(samples)[-len(FRAMES) :] == list(range(len(FRAMES)))


def test_a_wrong_crc_is_counted_never_emitted():
    bad = bytearray(FRAMES[0])
    bad[-1] ^= 0xFF
    parser = MavlinkParser()
    assert parser.feed(bytes(bad), t_ns=0) == []
    assert parser.stats.checksum_errors == 1 and parser.stats.samples == 0


def test_zero_and_nan_quaternions_are_counted_not_emitted():
    zero = struct.pack("<I7f", 5, 0, 0, 0, 0, 0, 0, 0)
    nan = struct.pack("<I7f", 5, math.nan, 0, 0, 1, 0, 0, 0)
    inf_angle = struct.pack("<I6f", 5, math.inf, 0, 0, 0, 0, 0)
    data = (
        _frame_v2(31, zero, 0, 1, 1)
        + _frame_v1(31, nan, 1, 1, 1)
        + _frame_v2(30, inf_angle, 2, 1, 1)
    )
    parser = MavlinkParser()
    assert parser.feed(data, t_ns=0) == []
    assert parser.stats.bad_quaternions == 3 and parser.stats.frames == 3


def test_unknown_incompat_flag_and_unknown_message_are_counted():
    frame = bytearray(_frame_v2(31, struct.pack("<I7f", 5, 1, 0, 0, 0, 0, 0, 0), 0, 1, 1))
    frame[2] = 0x02  # an incompatibility flag this parser does not implement
    unknown = bytes((0xFE, 2, 0, 1, 1, 199, 1, 2, 0, 0))  # v1 id 199: no CRC_EXTRA known
    too_long = bytes((0xFE, 40, 0, 1, 1, 30)) + bytes(42)  # ATTITUDE is 28 bytes, not 40
    parser = MavlinkParser()
    assert parser.feed(bytes(frame) + unknown + too_long + FRAMES[0], t_ns=0)[0].seq == 0
    assert parser.stats.unknown_frames == 1 and parser.unverifiable_frames == 2
