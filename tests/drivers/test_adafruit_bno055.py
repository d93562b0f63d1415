"""Adafruit's CircuitPython BNO055 driver (`adafruit_bno055.BNO055_UART`), unchanged, on
``imusim://bno055``: its start-up runs, and it reads what orientbridge's parser reads and the
simulated motion is, within the wire format's rounding (Q14 quaternion, 1/16 deg Euler)."""

import math
import time

import pytest

from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.bno055.sim import table_3_13_euler
from orientbridge.rotation import quat_angle
from tests.drivers.taps import Tap, driver

adafruit_bno055 = driver("adafruit_bno055", "adafruit-circuitpython-bno055")

URL = "imusim://bno055?motion=sweep&period=6&amplitude=40"


@pytest.fixture(scope="module")
def sensor():
    port = Tap(open_port(URL, timeout=0.1))
    t0 = time.monotonic()
    chip = adafruit_bno055.BNO055_UART(port)  # reset, page-1 set-up, NDOF: the whole start-up
    yield chip, port, t0
    port.close()


def _truth_at(port, t):
    return port.sim.motion.q(port.motion_time(t))


#: the sweep's fastest turn, deg/s (40 deg amplitude, 6 s period)
_MAX_RATE_DEG_S = 40 * 2 * math.pi / 6


def test_start_up_leaves_the_chip_in_ndof_with_its_page_1_defaults(sensor):
    chip, port, _ = sensor
    assert chip.mode == adafruit_bno055.NDOF_MODE
    assert port.device.chip.resets == 1  # the driver's RST_SYS
    assert chip.accel_range == adafruit_bno055.ACCEL_4G
    assert chip.gyro_range == adafruit_bno055.GYRO_2000_DPS
    assert chip.magnet_rate == adafruit_bno055.MAGNET_20HZ
    assert chip.axis_remap == (0, 1, 2, 0, 0, 0)  # x, y, z as printed (AXIS_MAP_CONFIG 0x24)


def test_quaternion_is_the_motion_within_q14(sensor):
    chip, port, _ = sensor
    for _ in range(5):
        before = time.monotonic()
        w, x, y, z = chip.quaternion
        after = time.monotonic()
        # the read happened between before and after: the truth at either end bounds it
        err = min(quat_angle((w, x, y, z), _truth_at(port, t)) for t in (before, after))
        assert math.degrees(err) < 0.01 + _MAX_RATE_DEG_S * (after - before)


def test_quaternion_is_what_orientbridge_decodes_from_the_same_exchange(sensor):
    chip, port, _ = sensor
    port.records.clear()
    w, x, y, z = chip.quaternion  # a read of OPR_MODE, then of the 8 quaternion bytes
    parser = get_parser("bno055")
    samples = []
    for direction, data in port.records:
        if direction == "tx":
            parser.feed_tx(data, 0)
        else:
            samples += parser.feed(data, 0)
    (ours,) = samples
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    assert ours.q == pytest.approx((w / norm, x / norm, y / norm, z / norm), abs=1e-12)
    assert ours.extra["mode"] == "NDOF"


def test_euler_follows_table_3_13(sensor):
    chip, _, _ = sensor
    heading, roll, pitch = chip.euler
    q = chip.quaternion
    expected = [math.degrees(a) for a in table_3_13_euler(q, android=True)]
    assert heading == pytest.approx(expected[0], abs=1.0)  # the two reads are ms apart
    assert roll == pytest.approx(0.0, abs=0.1) and pitch == pytest.approx(0.0, abs=0.1)
    yaw = math.degrees(2 * math.atan2(q[3], q[0]))  # a sweep is a pure turn about z
    assert heading == pytest.approx((-yaw) % 360, abs=1.0)  # clockwise heading
