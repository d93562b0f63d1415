"""Real and reference MAVLink bytes decode to their documented and golden values."""

import math

import pytest

from orientbridge import protocols
from orientbridge.protocols.mavlink import MavlinkParser, crc16_mcrf4xx
from orientbridge.protocols.mavlink.tlog import iter_tlog
from tests.protocols.golden_records import FIRMWARE, assert_records_match, assert_unit, load, record

CAPTURES = FIRMWARE / "mavlink" / "captures"
TLOG = CAPTURES / "arducopter_2013-10-13_18-31-24.tlog"
BINS = sorted(CAPTURES.glob("*.bin"))


def test_registered_with_its_frame_and_rates():
    parser = protocols.get_parser("mavlink")
    assert isinstance(parser, MavlinkParser)
    assert (parser.frame, parser.body) == ("NED", "FRD")
    assert parser.default_baud in parser.baud_rates


def test_crc_is_mcrf4xx():
    assert crc16_mcrf4xx(b"123456789") == 0x6F91
    assert crc16_mcrf4xx(b"6789", crc16_mcrf4xx(b"12345")) == 0x6F91


@pytest.mark.parametrize("path", BINS, ids=lambda p: p.name)
def test_reference_frames_match_golden(path):
    parser = protocols.get_parser("mavlink")
    samples = parser.feed(path.read_bytes(), t_ns=0)
    assert_records_match([record(s) for s in samples], load(path.with_suffix(".expected.jsonl")))
    assert parser.stats.checksum_errors == 0 and parser.stats.frames == 1


@pytest.mark.parametrize("path", BINS, ids=lambda p: p.name)
def test_reference_frames_byte_by_byte(path):
    parser = MavlinkParser()
    data = path.read_bytes()
    samples = [s for b in data for s in parser.feed(bytes([b]), t_ns=0)]
    assert len(samples) == 1 and samples[0].device_t == pytest.approx(123.456)


def test_v2_quaternion_frame_is_zero_truncated_and_decodes():
    data = (CAPTURES / "pymavlink_v2_ATTITUDE_QUATERNION.bin").read_bytes()
    assert data[1] == 0x14  # 20 payload bytes instead of 32/48
    (sample,) = MavlinkParser().feed(data, t_ns=0)
    assert sample.q == pytest.approx((math.sqrt(0.5), 0, 0, math.sqrt(0.5)), abs=1e-7)
    assert sample.extra["mavlink"] == 2 and sample.seq == 1


def test_real_tlog_matches_pymavlink_golden():
    records = list(iter_tlog(TLOG.read_bytes()))
    assert len(records) == 13382
    t0 = records[0][0]
    parser = MavlinkParser()
    samples = [s for t_ns, frame in records for s in parser.feed(frame, t_ns)]
    expected = load(TLOG.with_suffix(".expected.jsonl"))
    assert len(samples) == 1977
    assert_records_match([record(s, t0) for s in samples], expected)
    assert parser.stats.frames == 13382 and parser.stats.checksum_errors == 0
    assert parser.stats.skipped_bytes == 0 and parser.stats.resyncs == 0
    assert sum(parser.other_messages.values()) == 13382 - 1977
    assert parser.other_messages["HEARTBEAT"] > 0


def test_real_tlog_first_attitude_as_documented():
    parser = MavlinkParser()
    for t_ns, frame in iter_tlog(TLOG.read_bytes()):
        samples = parser.feed(frame, t_ns)
        if samples:
            break
    (s,) = samples
    assert s.t_ns == 1381707101421875 * 1000
    assert s.device_t == pytest.approx(192.044)
    assert s.q == pytest.approx((0.789425, 0.006960, 0.004353, 0.613792), abs=2e-6)
    assert s.euler_seq == "ZYX" and s.euler[0] == pytest.approx(1.321748, abs=1e-6)
    assert_unit(s.q)


def test_raw_tlog_bytes_still_decode_every_attitude():
    # Fed without splitting, the 8-byte times are garbage between frames: counted, skipped.
    parser = MavlinkParser()
    samples = parser.feed(TLOG.read_bytes(), t_ns=0)
    assert len(samples) == 1977
    assert parser.stats.skipped_bytes >= 8 * 13382 - 8 * 200


def test_ned_frd_samples_convert_to_ros_enu_flu():
    from orientbridge.protocols.base import Sample
    from orientbridge.protocols.frames import to_ros_enu_flu
    from orientbridge.protocols.mavlink import encode_attitude

    # A level vehicle with yaw +90 deg (nose east in NED) must face east in ENU: identity.
    yaw_east = (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))
    frame = encode_attitude(Sample("mavlink", yaw_east, 0, gyro=(0.1, 0.2, 0.3)))
    (s,) = MavlinkParser().feed(frame, 0)
    ros = to_ros_enu_flu(s)
    assert (ros.frame, ros.body) == ("ENU", "FLU")
    assert abs(ros.q[0]) == pytest.approx(1.0, abs=1e-6)
    # Body rates: roll rate stays about x, pitch and yaw rates change sign (FRD -> FLU).
    assert ros.gyro == pytest.approx((0.1, -0.2, -0.3), abs=1e-6)
