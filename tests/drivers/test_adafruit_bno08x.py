"""Adafruit's CircuitPython BNO08x driver (`adafruit_bno08x.uart.BNO08X_UART`), unchanged, on
``imusim://bno08x-shtp``: its soft reset, the advertisement it waits for, the Product ID
request and Set Feature are answered as the chip answers them, and its quaternion is the one
orientbridge's parser reads and the motion's, within Q14."""

import math
import time

import pytest

from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.rotation import quat_angle
from tests.drivers.taps import Tap, driver

adafruit_bno08x = driver("adafruit_bno08x", "adafruit-circuitpython-bno08x")
uart = driver("adafruit_bno08x.uart", "adafruit-circuitpython-bno08x")

URL = "imusim://bno08x-shtp?motion=sweep&period=6&amplitude=40"
#: the sweep's fastest turn, deg/s
_MAX_RATE_DEG_S = 40 * 2 * math.pi / 6


@pytest.fixture(scope="module")
def bno():
    port = open_port(URL, timeout=2.0)
    tap = Tap(port)
    sensor = uart.BNO08X_UART(tap)  # soft reset, advertisement, Product ID: the start-up
    yield sensor, port, tap
    port.close()


def test_start_up_runs_and_reads_the_product_id(bno):
    _, port, tap = bno
    assert port.device.host_packets >= 4  # advertise, two resets, Product ID request
    assert port.device.ignored == 0  # every frame the driver wrote (unstuffed) was understood
    parser = get_parser("bno08x-shtp")
    parser.feed(bytes(tap.rx), t_ns=0)
    assert parser.product_id["part_number"] == 10003608 and parser.resets >= 2


def test_rotation_vector_is_the_motion_and_what_orientbridge_decodes(bno):
    sensor, port, tap = bno
    sensor.enable_feature(adafruit_bno08x.BNO_REPORT_ROTATION_VECTOR)
    assert port.device.features == {0x05: 50_000}  # the driver's default interval
    for _ in range(3):
        time.sleep(0.06)
        before = time.monotonic()
        i, j, k, real = sensor.quaternion
        after = time.monotonic()
        err = min(
            quat_angle((real, i, j, k), port.sim.motion.q(port.motion_time(t)))
            for t in (before - 0.06, after)
        )  # reports come every 50 ms
        assert math.degrees(err) < 0.02 + _MAX_RATE_DEG_S * (after - before + 0.06)
    ours = get_parser("bno08x-shtp").feed(bytes(tap.rx), t_ns=0)
    (w, x, y, z) = ours[-1].q
    norm = math.sqrt(real * real + i * i + j * j + k * k)
    assert (w, x, y, z) == pytest.approx((real / norm, i / norm, j / norm, k / norm), abs=1e-12)


def test_gravity_and_linear_acceleration_reports(bno):
    sensor, port, _ = bno
    sensor.enable_feature(adafruit_bno08x.BNO_REPORT_GRAVITY)
    sensor.enable_feature(adafruit_bno08x.BNO_REPORT_LINEAR_ACCELERATION)
    assert {0x04, 0x06} <= set(port.device.features)
    time.sleep(0.12)  # a few reports at the driver's 50 ms interval
    # a sweep turns about the vertical: gravity stays on the chip's z, nothing accelerates it
    assert sensor.gravity == pytest.approx((0.0, 0.0, 9.80665), abs=2 / 256)  # Q8 m/s^2
    assert sensor.linear_acceleration == pytest.approx((0.0, 0.0, 0.0), abs=2 / 256)
