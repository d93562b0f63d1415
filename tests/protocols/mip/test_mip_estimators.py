"""MIP with two estimators in one stream: the source policy, device time from the shared
reference timestamp, on the recorded mip_sdk stream (`captures/recorded/`) and on imusim://mip.

The expectations come from `walk`, a reading of the capture written here from the DCP's packet
and field layouts; it shares nothing with the parser.
"""

from __future__ import annotations

import itertools
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.protocols import get_parser
from orientbridge.protocols.mip import MIPParser
from orientbridge.rotation import quat_angle
from tests.protocols.mip import spec_encoder as spec

RECORDED = Path(__file__).resolve().parents[3] / "firmware_protocols/mip/captures/recorded"
CAPTURE = RECORDED / "mip_sdk_mip_data_head198992.bin"


def walk(data: bytes) -> list[tuple[int, dict[int, bytes]]]:
    """(descriptor set, {field descriptor: field data}) of every packet, in order."""
    packets, i = [], 0
    while i < len(data):
        assert data[i : i + 2] == b"\x75\x65"
        n = data[i + 3]
        payload, fields, j = data[i + 4 : i + 4 + n], {}, 0
        while j < n:
            fields[payload[j + 1]] = payload[j + 2 : j + payload[j]]
            j += payload[j]
        packets.append((data[i + 2], fields))
        i += 6 + n
    return packets


@pytest.fixture(scope="module")
def capture():
    data = CAPTURE.read_bytes()
    return data, walk(data)


def euler_packets(packets, desc_set, field):
    """(roll, pitch, yaw, reference time ns or None) of the packets holding that Euler field."""
    out = []
    for s, fields in packets:
        if s == desc_set and field in fields:
            rpy = struct.unpack(">3f", fields[field][:12])
            ref = struct.unpack(">Q", fields[0xD5])[0] if 0xD5 in fields else None
            out.append((*rpy, ref))
    return out


def decode(data, **options):
    parser = get_parser("mip", **options)
    return parser, parser.feed(data, t_ns=0)


def test_the_capture_is_what_its_provenance_says(capture):
    _data, packets = capture
    assert len(packets) == 4517
    sensor = [f for s, f in packets if s == 0x80]
    assert sum(0xD5 not in f for f in sensor) == 1451  # mag / Euler packets between the ticks
    assert len(euler_packets(packets, 0x80, 0x0C)) == 966
    assert len(euler_packets(packets, 0x82, 0x05)) == 385


def test_auto_takes_the_filter_from_its_first_attitude_on(capture):
    data, packets = capture
    parser, samples = decode(data)
    filt = euler_packets(packets, 0x82, 0x05)
    # the sensor set's attitude before the first filter attitude (packet 19), then the filter's
    first_filter = next(k for k, (s, f) in enumerate(packets) if s == 0x82)
    before = sum(1 for s, f in packets[:first_filter] if s == 0x80 and 0x0C in f)
    assert [s.extra["set"] for s in samples] == ["sensor"] * before + ["filter"] * len(filt)
    assert parser.other_source == 966 - before
    for sample, (roll, pitch, yaw, ref) in zip(samples[before:], filt, strict=True):
        assert sample.euler == pytest.approx((yaw, pitch, roll), abs=1e-7)
        assert sample.device_t == ref * 1e-9  # the shared reference time, seconds
        assert sample.extra["reference_time_ns"] == ref
    steps = np.diff([s.device_t for s in samples[before:]])
    assert np.allclose(steps, 0.050)  # 20 Hz, one estimator: no 1.8 deg roll jumps between two


def test_auto_no_longer_alternates_between_the_two_estimators(capture):
    """Both sets' attitude in arrival order (what replay gave before the policy) changes set
    hundreds of times, each a jump of ~1.8 deg (the estimators disagree in roll); the default
    stream changes set once."""
    data = capture[0]
    sensor, filt = get_parser("mip", source="sensor"), get_parser("mip", source="filter")
    merged, i = [], 0
    while i < len(data):
        end = i + 6 + data[i + 3]
        merged += sensor.feed(data[i:end], t_ns=0) + filt.feed(data[i:end], t_ns=0)
        i = end
    pairs = list(itertools.pairwise(merged))
    jumps = [quat_angle(a.q, b.q) for a, b in pairs if a.extra["set"] != b.extra["set"]]
    assert len(jumps) > 700 and math.degrees(np.median(jumps)) > 1.5
    _, samples = decode(data)
    sets = [s.extra["set"] for s in samples]
    assert sum(a != b for a, b in itertools.pairwise(sets)) == 1


def test_sensor_pins_the_complementary_filter_and_leaves_untimed_packets_untimed(capture):
    data, packets = capture
    parser, samples = decode(data, source="sensor")
    expected = euler_packets(packets, 0x80, 0x0C)
    assert len(samples) == 966 and {s.extra["set"] for s in samples} == {"sensor"}
    for sample, (roll, pitch, yaw, ref) in zip(samples, expected, strict=True):
        assert sample.euler == pytest.approx((yaw, pitch, roll), abs=1e-7)
        # a packet without its own 0xD5 gets no time: the last tick's is up to 8 ms older
        assert sample.device_t == (None if ref is None else ref * 1e-9)
    assert sum(s.device_t is None for s in samples) == 483
    assert parser.other_source == 385


def test_filter_samples_carry_the_latest_sensor_imu_data(capture):
    data, packets = capture
    _, samples = decode(data, source="filter")
    assert len(samples) == 385
    # the last accel (g) before the first filter packet rides on its sample, in m/s^2
    first = next(k for k, (s, f) in enumerate(packets) if s == 0x82)
    last_accel = next(f[0x04] for s, f in reversed(packets[:first]) if 0x04 in f)
    expected = [a * 9.80665 for a in struct.unpack(">3f", last_accel)]
    assert samples[0].accel == pytest.approx(expected, rel=1e-6)
    assert all(s.accel and s.gyro and s.mag for s in samples)


def test_shared_fields_of_every_set_are_read():
    fields = [
        (0xD0, b"\x00"),
        (0xD1, struct.pack(">I", 123456)),
        (0xD2, struct.pack(">I", 8)),
        (0xD3, struct.pack(">dHH", 1234.5, 2300, 3)),
        (0xD4, struct.pack(">d", 0.008)),
        (0xD5, struct.pack(">Q", 5_000_000_123)),
        (0xD6, struct.pack(">Q", 8_000_000)),
        (0x05, struct.pack(">3fH", 0.1, -0.2, 1.5, 1)),
    ]
    (sample,) = get_parser("mip").feed(spec.packet(0x82, fields), t_ns=0)
    assert sample.device_t == 5.000000123
    extra = sample.extra
    assert extra["event_source"] == 0 and extra["ticks"] == 123456 and extra["delta_ticks"] == 8
    assert extra["gps_timestamp"] == (1234.5, 2300, 3) and extra["delta_time_s"] == 0.008
    assert extra["reference_delta_ns"] == 8_000_000
    # without 0xD5 the GPS timestamp (valid time of week) is the device time, as before
    (sample,) = get_parser("mip").feed(spec.packet(0x82, [fields[3], fields[-1]]), t_ns=0)
    assert sample.device_t == 1234.5


def test_source_nope_is_refused_with_the_list():
    with pytest.raises(ValueError, match="auto, filter, sensor"):
        MIPParser(source="nope")


def test_the_command_line_refuses_source_nope(tmp_path, capsys):
    code = main(["replay", str(CAPTURE), "--protocol", "mip", "-O", "source=nope"])
    err = capsys.readouterr().err
    assert code != 0 and "auto, filter, sensor" in err


def test_replay_source_sensor_from_the_command_line(capsys):
    args = ["replay", str(CAPTURE), "--protocol", "mip", "--format", "jsonl", "-O", "source=sensor"]
    assert main(args) == 0
    assert len(capsys.readouterr().out.splitlines()) == 966


def test_an_imu_only_stream_says_once_which_fields_to_enable(capsys):
    data = (RECORDED / "mip_sdk_example_sensor_packet.bin").read_bytes()
    parser, samples = decode(data * 3)
    assert samples == [] and parser.imu_only == 3
    (line,) = parser.advice()
    assert "0x82, field 0x03 quaternion or 0x05 Euler" in line and "0x0C,0x0F" in line
    packet = RECORDED / "mip_sdk_example_sensor_packet.bin"
    # no sample decoded: status 1 (docs/cli.md), with the advice said once
    assert main(["replay", str(packet), "--protocol", "mip"]) == 1
    err = capsys.readouterr().err
    assert err.count("no attitude field") == 1


def test_a_pinned_source_absent_from_the_stream_says_what_to_type():
    parser, samples = decode(spec.filter_set(3)[0], source="sensor")
    assert samples == []
    (line,) = parser.advice()
    assert "source=auto" in line and "0x82" in line


def test_reference_time_is_seconds_since_power_up_to_the_nanosecond():
    fields = [(0xD5, struct.pack(">Q", 2**53 + 1)), (0x03, struct.pack(">4fH", 1, 0, 0, 0, 1))]
    (sample,) = get_parser("mip").feed(spec.packet(0x82, fields), t_ns=0)
    assert sample.extra["reference_time_ns"] == 2**53 + 1  # kept exact in extra
    assert math.isclose(sample.device_t, (2**53 + 1) * 1e-9)


def _sim(url, **options):
    from orientbridge.imusim import get_motion
    from orientbridge.streaming import SampleReader

    with SampleReader(url, "mip", **options) as reader:
        return list(reader), get_motion("tumble", seed=3)


BOTH = "imusim://mip?sets=both&sensor_rate=125&rate=20&motion=tumble&seed=3&speed=max&duration=2"


def test_imusim_sends_both_sets_with_shared_timestamps_and_auto_takes_the_filter():
    from orientbridge.protocols.frames import to_ros_enu_flu

    samples, motion = _sim(BOTH)
    assert len(samples) == 41 and {s.extra["set"] for s in samples} == {"filter"}
    for s in samples:
        assert s.extra["reference_time_ns"] == round(s.device_t * 1e9)
        truth = motion.q(s.device_t)
        assert math.degrees(quat_angle(to_ros_enu_flu(s).q, truth)) < 1e-3  # float32


def test_imusim_sensor_set_is_the_other_estimator_1_5_deg_away():
    from orientbridge.protocols.frames import to_ros_enu_flu

    samples, motion = _sim(BOTH, source="sensor")
    assert len(samples) == 251 and {s.extra["set"] for s in samples} == {"sensor"}
    assert np.allclose(np.diff([s.device_t for s in samples]), 1 / 125)
    for s in samples:
        error = math.degrees(quat_angle(to_ros_enu_flu(s).q, motion.q(s.device_t)))
        assert error == pytest.approx(1.5, abs=1e-3)
        assert s.extra["reference_delta_ns"] in (0, 8_000_000)


def test_imusim_mip_refuses_an_unknown_sets_value():
    import serial

    from orientbridge.ports import open_port

    with pytest.raises(serial.SerialException, match="sets must be filter, both or sensor"):
        open_port("imusim://mip?sets=all")
