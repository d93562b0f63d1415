"""MIP parser: DCP example packets, encoder-made 0x80/0x82 data, faults and fuzzing."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from orientbridge import protocols
from orientbridge.protocols import mip
from orientbridge.protocols.base import Sample
from tests.protocols import fuzz_kit as fuzz
from tests.protocols.golden_captures import golden_suite
from tests.protocols.mip import spec_encoder as spec


def parser() -> mip.MIPParser:
    return protocols.get_parser("mip")


def test_registered_with_its_frame_and_bauds():
    cls = protocols.get_protocol("mip")
    assert (cls.frame, cls.body, cls.default_baud) == ("NED", "FRD", 115200)
    assert 921600 in cls.baud_rates and cls.encode_sample is mip.encode_sample


globals().update(golden_suite("mip", parser, spec, tol=1e-6))


def test_fletcher_matches_the_dcp_examples():
    assert mip.fletcher16(spec.PING[:-2]) == 0xE0C6
    assert mip.fletcher16(spec.SET_TO_IDLE[:-2]) == 0xE1C7
    assert mip.encode_packet(0x01, [(0x01, b"")]) == spec.PING
    p = parser()
    assert p.feed(spec.PING + spec.SET_TO_IDLE, t_ns=0) == []
    assert p.stats.frames == 2 and p.stats.unknown_frames == 2 and p.stats.checksum_errors == 0


@fuzz.FUZZ
@given(st.binary(max_size=300))
def test_fletcher16_equals_the_running_sums_definition(data):
    assert mip.fletcher16(data).to_bytes(2, "big") == spec.fletcher(data)


def test_sensor_set_quaternion_is_scalar_first_and_accel_is_converted_from_g():
    frame = spec.packet(
        0x80,
        [(0x0A, struct.pack(">4f", 0.8, 0.0, 0.6, 0.0)), (0x04, struct.pack(">3f", 0, 0, -1))],
    )
    (s,) = parser().feed(frame, t_ns=5)
    assert s.q == pytest.approx((0.8, 0.0, 0.6, 0.0)) and s.t_ns == 5
    assert s.accel == pytest.approx((0.0, 0.0, -9.80665))
    assert (s.frame, s.body, s.euler) == ("NED", "FRD", None)


def test_filter_euler_only_gives_q_by_the_321_sequence():
    roll, pitch, yaw = 0.3, -0.2, 2.0
    frame = spec.packet(0x82, [(0x05, struct.pack(">3fH", roll, pitch, yaw, 1))])
    (s,) = parser().feed(frame, t_ns=0)
    assert s.euler == pytest.approx((yaw, pitch, roll)) and s.euler_seq == "ZYX"
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    assert abs(sum(a * b for a, b in zip(s.q, (w, x, y, z), strict=True))) > 1 - 1e-6


def test_invalid_filter_attitude_and_zero_quaternion_are_counted():
    p = parser()
    invalid = spec.packet(0x82, [(0x03, struct.pack(">4fH", 1, 0, 0, 0, 0))])
    zero = spec.packet(0x80, [(0x0A, struct.pack(">4f", 0, 0, 0, 0))])
    nan = spec.packet(0x80, [(0x0C, struct.pack(">3f", math.nan, 0, 0))])
    assert p.feed(invalid + zero + nan, t_ns=0) == []
    assert p.stats.bad_quaternions == 3 and p.stats.frames == 3


def test_fields_that_do_not_add_up_and_sets_without_data_are_unknown():
    p = parser()
    body = bytes([0x75, 0x65, 0x80, 0x04, 0x09, 0x0A, 0, 0])  # field claims 9 bytes in 4
    bad_fields = body + spec.fletcher(body)
    no_known_field = spec.packet(0x80, [(0x33, b"\x00\x01")])
    assert p.feed(bad_fields + no_known_field, t_ns=0) == []
    assert p.stats.frames == 2 and p.stats.unknown_frames == 2


def test_sensor_data_without_attitude_goes_on_the_next_attitude_sample_only():
    p = parser()
    imu = spec.packet(
        0x80,
        [
            (0x04, struct.pack(">3f", 0, 0, -1)),
            (0x05, struct.pack(">3f", 0, 0, 1)),
            (0x06, struct.pack(">3f", 0.2, 0.0, 0.4)),
        ],
    )
    attitude = spec.packet(0x82, [(0x03, struct.pack(">4fH", 1, 0, 0, 0, 1))])
    assert p.feed(imu, t_ns=0) == []
    first, second = p.feed(attitude + attitude, t_ns=0)
    assert first.accel == pytest.approx((0, 0, -9.80665)) and first.gyro == (0, 0, 1)
    assert first.mag == pytest.approx((0.2, 0.0, 0.4))
    assert (second.accel, second.gyro, second.mag) == (None, None, None)
    assert p.stats.frames == 3 and p.stats.unknown_frames == 0 and p.stats.samples == 2
    p.feed(imu, t_ns=0)
    p.reset()  # e.g. the port reconnected: old IMU data must not land on the next attitude
    (after_reset,) = p.feed(attitude, t_ns=0)
    assert (after_reset.accel, after_reset.gyro, after_reset.mag) == (None, None, None)


def test_filter_angular_rate_is_field_0x0e_and_0x0d_is_linear_acceleration_not_gyro():
    # DCP filter set 0x82: 0x0D linear acceleration (m/s^2, gravity removed), 0x0E compensated
    # angular rate (rad/s); both 3 f32 + valid flag.
    q = (1.0, 0.0, 0.0, 0.0)
    linear = spec.packet(
        0x82, [(0x03, struct.pack(">4fH", *q, 1)), (0x0D, struct.pack(">3fH", 0.5, -0.25, 2.0, 1))]
    )
    (s,) = parser().feed(linear, t_ns=0)
    assert s.gyro is None
    rate = spec.packet(
        0x82, [(0x03, struct.pack(">4fH", *q, 1)), (0x0E, struct.pack(">3fH", 0.5, -0.25, 2.0, 1))]
    )
    (s,) = parser().feed(rate, t_ns=0)
    assert s.gyro == (0.5, -0.25, 2.0)


def test_encode_sample_round_trip_and_matches_the_independent_encoder():
    q = Rotation.from_euler("ZYX", [1.0, 0.4, -2.0]).as_quat()
    sample = Sample(
        "mip", (q[3], q[0], q[1], q[2]), 0, device_t=1234.5, gyro=(0.1, 0.2, 0.3), frame="NED"
    )
    sample.body = "FRD"
    data = mip.encode_sample(sample)
    (s,) = parser().feed(data, t_ns=0)
    assert abs(sum(a * b for a, b in zip(s.q, sample.q, strict=True))) > 1 - 1e-6
    assert s.device_t == 1234.5 and s.gyro == pytest.approx(sample.gyro)
    assert data == spec.packet(
        0x82,
        [
            (0x11, struct.pack(">dHH", 1234.5, 0, 1)),
            (0x03, struct.pack(">4fH", *sample.q, 1)),
            (0x0E, struct.pack(">3fH", *sample.gyro, 1)),
        ],
    )
    sample.accel, sample.mag = (0.0, 0.0, -9.80665), (20.0, 0.0, 40.0)  # m/s^2, uT
    (s,) = parser().feed(mip.encode_sample(sample), t_ns=0)
    assert s.accel == pytest.approx(sample.accel) and s.gyro == pytest.approx(sample.gyro)
    assert s.mag == pytest.approx((0.2, 0.0, 0.4))  # gauss
    assert mip.encode_sample(sample) == (
        spec.packet(
            0x80, [(0x04, struct.pack(">3f", 0, 0, -1)), (0x06, struct.pack(">3f", 0.2, 0, 0.4))]
        )
        + data
    )
    with pytest.raises(ValueError, match="at most 253"):
        mip.encode_packet(0x80, [(0x01, bytes(300))])
    with pytest.raises(ValueError, match="at most 255"):
        mip.encode_packet(0x80, [(0x01, bytes(200)), (0x02, bytes(200))])


# ---------------------------------------------------------------------------------- fuzzing
def _split(data: bytes) -> list[bytes]:
    frames = []
    p = 0
    while p < len(data):
        frames.append(data[p : p + 6 + data[p + 3]])
        p += 6 + data[p + 3]
    return frames


# sensor-set attitude first, then the filter's: with the default source=auto both give samples
# (the sensor set's only until the first filter attitude, so the tail holds filter packets)
FILTER_FRAMES = _split(spec.filter_set(6)[0])[1:]
FRAMES = _split(spec.sensor_set(6)[0]) + FILTER_FRAMES
TAIL = FILTER_FRAMES * 3


def _corrupt(frame: bytes) -> bytes:
    b = bytearray(frame)
    b[10] ^= 0x04
    return bytes(b)


globals().update(fuzz.fuzz_suite(parser, FRAMES, TAIL, _corrupt))
