"""witmotion: real HWT905 packets, quaternion stream, carried sensor values, fuzzing, batch."""

import math

import hypothesis.strategies as st
import pytest
from hypothesis import given, settings

from orientbridge.protocols import Sample, get_parser, get_protocol
from orientbridge.protocols.witmotion.sim import encode_packets
from tests.protocols import binary_spec_kit as kit

NAME = "witmotion"
CAPTURES = kit.FIRMWARE / NAME / "captures"
i16 = st.integers(-32768, 32767)
frames = st.builds(
    kit.wit_packet,
    st.sampled_from([0x50, 0x51, 0x52, 0x53, 0x54, 0x59, 0x59, 0x5F]),
    st.tuples(i16, i16, i16, i16),
)
streams = kit.mixed_stream(st, frames, b"\x55\x53\x59\x51\x00")


def _yields_sample(packet):
    if packet[1] == 0x59:
        return packet[2:10] != bytes(8)
    return packet[1] == 0x53


def test_real_hwt905_packets_decode_to_the_provenance_values():
    parser = get_parser(NAME)
    (s,) = parser.feed((CAPTURES / "hwt905_4frames.bin").read_bytes(), t_ns=0)
    assert parser.stats.frames == 4 and parser.stats.checksum_errors == 0
    roll, pitch, yaw = (math.degrees(v) for v in reversed(s.euler))
    assert (round(roll, 4), round(pitch, 4), round(yaw, 4)) == (-5.4602, -1.0712, -58.9362)
    assert s.euler_seq == "ZYX" and s.frame == "ENU"
    assert [round(a / 9.80665, 4) for a in s.accel] == [0.0190, -0.0747, 1.0024]
    assert [round(math.degrees(w), 3) for w in s.gyro] == [0.0, -0.061, 0.0]
    assert s.temp_c == pytest.approx(24.30)
    assert s.mag is None  # the magnetometer packet comes after the angle packet
    assert parser.mag == (-1034.0, 841.0, -3167.0)


def test_truncated_angle_packet_yields_nothing_but_counters():
    data = (CAPTURES / "hwt905_2frames_truncated_angle.bin").read_bytes()
    parser = get_parser(NAME)
    assert parser.feed(data, t_ns=0) == []
    assert parser.stats.frames == 2 and parser.stats.checksum_errors == 0
    # completing the cut packet later still works: the parser kept its 10 bytes
    tail = bytes([sum(data[-10:]) & 0xFF])
    (s,) = parser.feed(tail, t_ns=0)
    assert s.accel is not None and s.gyro is not None


@pytest.mark.parametrize("path", kit.captures(NAME), ids=lambda p: p.name)
def test_captures_match_golden(path):
    kit.assert_matches_golden(NAME, path)


def test_quaternion_stream_carries_latest_sensors_and_time():
    parser = get_parser(NAME)
    samples = parser.feed((CAPTURES / "synthetic_quaternion_stream.bin").read_bytes(), t_ns=0)
    assert len(samples) == 8 and parser.stats.unknown_frames == 1  # the 0x5F register reply
    for k in range(4):
        angle, quat = samples[2 * k], samples[2 * k + 1]
        expected = kit.euler_zyx_quat(0.3 * k - 0.5, 0.1 * k, -0.2 * k)
        assert kit.same_rotation(angle.q, expected, tol=1e-7)
        assert kit.same_rotation(quat.q, expected, tol=1e-7)
        assert quat.euler is None and angle.euler_seq == "ZYX"
        assert quat.accel == pytest.approx(
            (100 * k * 16 * 9.80665 / 32768, -200 * 16 * 9.80665 / 32768, 9.80665)
        )
        assert quat.mag == (-1034.0 + k, 841.0, -3167.0) and quat.temp_c == pytest.approx(25.12)
        assert quat.device_t == pytest.approx(10 * 3600 + 9 * 60 + 0 + (k * 100) / 1000)


@settings(max_examples=60, deadline=None)
@given(q=st.tuples(st.floats(-3, 3), st.floats(-1.5, 1.5), st.floats(-3, 3)))
def test_encode_sample_round_trip(q):
    # the factory output: accel, gyro, angle, mag packets; the sample comes with the angle
    # packet, so it carries the magnetometer of the cycle before (as from a real unit)
    q = kit.euler_zyx_quat(*q)
    sample = Sample(
        NAME, q, 0, accel=(0.1, -0.2, 9.8), gyro=(0.5, 0.0, -0.5), mag=(10.0, 20.0, 30.0)
    )
    data = get_protocol(NAME).encode_sample(sample)
    assert len(data) == 44 and all(kit.wit_valid(data[k : k + 11]) for k in range(0, 44, 11))
    assert [data[k + 1] for k in range(0, 44, 11)] == [0x51, 0x52, 0x53, 0x54]
    first, back = get_parser(NAME).feed(data + data, t_ns=0)
    assert first.mag is None and back.euler_seq == "ZYX"
    assert kit.same_rotation(back.q, q, tol=1e-8)
    assert back.accel == pytest.approx(sample.accel, abs=0.005)
    assert back.gyro == pytest.approx(sample.gyro, abs=0.001) and back.mag == sample.mag
    # with the quaternion packet switched on (RSW 0x021E), it rides last, after mag
    data = encode_packets(sample, 0x021E)
    angles, quat = get_parser(NAME).feed(data, t_ns=0)
    assert angles.euler is not None and quat.euler is None and quat.mag == sample.mag
    assert kit.same_rotation(quat.q, q, tol=1e-8)


@settings(max_examples=80, deadline=None)
@given(data=streams, cuts=st.lists(st.integers(0, 600), max_size=6))
def test_fuzzed_streams_match_the_reference_scan(data, cuts):
    expected = kit.reference_scan_fixed(data, 11, kit.wit_valid)
    kit.check_stream(NAME, data, cuts, expected, _yields_sample)


@settings(max_examples=40, deadline=None)
@given(
    garbage=st.binary(max_size=64),
    body=st.lists(
        st.builds(kit.wit_packet, st.just(0x59), st.tuples(i16, i16, i16, i16)).filter(
            lambda p: p[2:10] != bytes(8)
        ),
        min_size=3,
        max_size=6,
    ),
)
def test_resyncs_within_one_frame_after_garbage(garbage, body):
    kit.check_resync(NAME, garbage, body)


@settings(max_examples=60, deadline=None)
@given(data=streams, cuts=st.lists(st.integers(0, 600), max_size=4))
def test_batch_equals_streaming(data, cuts):
    kit.assert_batch_matches_stream(NAME, data, cuts)
