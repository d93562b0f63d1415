"""The simulated BNO08x hub answers the host as the datasheet's start-up conversation says:
boot messages, advertisement, Product ID, Set Feature -> Get Feature Response and reports at
the interval used, nothing before; stuffed and unstuffed host frames; bad input ignored."""

import struct

import numpy as np
import pytest

from orientbridge.imusim import SimulatedImu
from orientbridge.protocols import get_parser
from orientbridge.protocols.bno08x.sim import FASTEST_US, SimulatedBno08xShtp, advertisement

# host frames, written here from the datasheet's layouts (not with the package's encoders)
ADVERTISE = bytes.fromhex("7e 01 06 00 00 00 00 01 7e")  # channel 0, command 0 "all"
RESET = bytes.fromhex("7e 01 05 00 01 00 01 7e")  # channel 1, reset
PRODUCT_ID = bytes.fromhex("7e 01 06 00 02 00 f9 00 7e")


def set_feature(report_id, interval_us, seq=0, stuffed=True):
    cargo = struct.pack("<BBBHIII", 0xFD, report_id, 0, 0, interval_us, 0, 0)
    packet = struct.pack("<HBB", 4 + len(cargo), 2, seq) + cargo
    if stuffed:
        packet = packet.replace(b"\x7d", b"\x7d\x5d").replace(b"\x7e", b"\x7d\x5e")
    return b"\x7e\x01" + packet + b"\x7e"


def hub():
    return SimulatedBno08xShtp(SimulatedImu("bno08x-shtp", motion="tumble", seed=1).samples_at)


def drain(device, until):
    out = []
    while device.next_time() is not None and device.next_time() <= until:
        out.append(device.pop())
    return out


def packets(data):
    """(channel, cargo) of the hub's UART frames, read with the package parser's framing."""
    parser = get_parser("bno08x-shtp")
    parser.feed(data, t_ns=0)
    return parser


def test_power_on_sends_the_three_start_up_messages_and_no_report():
    device = hub()
    out = drain(device, 10.0)
    assert [t for t, _ in out] == [0.0, 0.0, 0.0]
    channels = [frame[4] for _, frame in out]
    assert channels == [0, 1, 2]  # advertisement, reset complete, initialize response
    parser = packets(b"".join(f for _, f in out))
    assert parser.resets == 1 and parser.stats.samples == 0
    assert out[0][1][6] == 0x00  # advertise response
    assert device.next_time() is None  # every sensor off: nothing more, ever, unasked


def test_advertise_request_and_product_id():
    device = hub()
    drain(device, 0)
    device.write(ADVERTISE, 1.0)
    ((_, adv),) = drain(device, 1.0)
    assert adv[4] == 0 and len(adv) > 100 and advertisement()[:1] == b"\x00"
    device.write(PRODUCT_ID[:3], 1.1)  # one byte at a time is fine, as Adafruit writes
    device.write(PRODUCT_ID[3:], 1.1)
    parser = packets(b"".join(f for _, f in drain(device, 1.1)))
    assert parser.product_id["part_number"] == 10003608


def test_set_feature_answers_the_interval_used_then_reports_at_it():
    device = hub()
    drain(device, 0)
    device.write(set_feature(0x05, 10_000), 0.5)
    out = drain(device, 1.0)
    parser = packets(b"".join(f for _, f in out))
    assert parser.features == {0x05: 10_000}
    times = [t for t, _ in out[1:]]
    assert times == pytest.approx([0.5 + 0.01 * (k + 1) for k in range(len(times))])
    assert parser.stats.samples == len(times) == 50
    device.write(set_feature(0x05, 0), 1.0)  # interval 0: off
    assert [f[6] for _, f in drain(device, 5.0)] == [0xFC]


def test_a_rate_faster_than_the_sensor_is_served_at_its_fastest():
    device = hub()
    drain(device, 0)
    device.write(set_feature(0x01, 500), 0.0)  # 2 kHz asked of a 500 Hz accelerometer
    parser = packets(b"".join(f for _, f in drain(device, 0.1)))
    assert parser.features == {0x01: FASTEST_US[0x01]}


def test_unstuffed_host_frames_are_read_too():
    # 32 000 us = 00 7D 00 00: a stuffing host sends 7D 5D, Adafruit's driver a raw 7D
    for stuffed in (True, False):
        device = hub()
        drain(device, 0)
        device.write(set_feature(0x05, 32_000, stuffed=stuffed), 0.0)
        assert packets(drain(device, 0.0)[0][1]).features == {0x05: 32_000}


def test_a_reset_stops_the_reports_and_repeats_the_boot_messages():
    device = hub()
    drain(device, 0)
    device.write(set_feature(0x05, 10_000), 0.0)
    drain(device, 0.2)
    device.write(RESET, 0.2)
    out = drain(device, 5.0)
    assert [f[4] for _, f in out] == [0, 1, 2] and out[0][0] > 0.2
    assert device.features == {}


@pytest.mark.parametrize(
    "junk",
    [
        b"\x7e\x01\x05\x00\x07\x00\x01\x7e",  # channel 7 does not exist
        b"\x7e\x01\x09\x00\x02\x00\xfd\x05\x7e",  # a Set Feature cut short
        b"\x7e\x05\x01\x02\x7e",  # unknown UART protocol id
        bytes(range(256)),
        b"\x7e\x7e\x7e",
    ],
)
def test_what_the_hub_cannot_read_it_ignores(junk):
    device = hub()
    drain(device, 0)
    device.write(junk, 1.0)
    assert drain(device, 5.0) == []


def test_a_buffer_status_query_gets_the_free_space():
    device = hub()
    drain(device, 0)
    device.write(b"\x7e\x00\x7e", 1.0)
    assert drain(device, 1.0) == [(1.0, b"\x7e\x00\x00\x01\x7e")]


def _report_values(frame):
    """(report id, its three int16) of a hub frame holding one 3-axis report, unstuffed here."""
    body = frame[2:-1].replace(b"\x7d\x5e", b"\x7e").replace(b"\x7d\x5d", b"\x7d")
    report = body[4 + 5 :]  # SHTP header, then the base timestamp record (0xFB + 4 bytes)
    return report[0], struct.unpack_from("<3h", report, 4)


def test_gravity_and_linear_acceleration_reports_follow_the_orientation():
    from scipy.spatial.transform import Rotation

    imu = SimulatedImu("bno08x-shtp", motion="tumble", seed=1)
    device = SimulatedBno08xShtp(imu.samples_at)
    drain(device, 0)
    device.write(set_feature(0x06, 20_000) + set_feature(0x04, 20_000), 0.0)
    out = [(t, f) for t, f in drain(device, 1.0) if f[4] == 3]  # the input channel's reports
    assert {_report_values(f)[0] for _, f in out} == {0x04, 0x06}
    for t, f in out:
        rid, raw = _report_values(f)
        (sample,) = imu.samples_at(np.array([t]))
        w, x, y, z = sample.q
        up_in_chip = Rotation.from_quat([x, y, z, w]).inv().apply([0.0, 0.0, 9.80665])
        expected = up_in_chip if rid == 0x06 else np.asarray(sample.accel) - up_in_chip
        assert np.array(raw) / 256 == pytest.approx(expected, abs=1 / 256)  # Q8 m/s^2
