"""vectornav-vn200's `VN200` driver, unchanged, on ``imusim://vectornav`` served on a pty: its
``connect()`` (``$VNASY,0`` and the wait for the echo) and its register reads run, and read the
attitude orientbridge's parser reads and the motion's, within the sentences' 6 decimals."""

import math

import pytest

from orientbridge.ports import open_port
from orientbridge.ports.pty_bridge import PtyBridge
from orientbridge.protocols import get_parser
from orientbridge.protocols.frames import to_ros_enu_flu
from orientbridge.rotation import quat_angle
from tests.drivers.taps import Tap, driver

vectornav = driver("vectornav", "vectornav-vn200")


@pytest.fixture(scope="module")
def vn():
    port = Tap(open_port("imusim://vectornav?rate=40&motion=still", timeout=0))
    with PtyBridge(port) as bridge:
        sensor = vectornav.VN200(bridge.path, timeout=1.0)
        sensor.connect()  # pauses the async output: the simulated unit must echo $VNASY,0
        yield sensor, port
        sensor.disconnect()
    port.close()


def test_connect_pauses_the_async_output(vn):
    _, port = vn
    assert port.device.paused and "async" not in port.device.stream_rates()


def test_register_15_is_the_attitude_and_what_orientbridge_decodes(vn):
    sensor, port = vn
    port.rx.clear()  # from here on: the driver's read and its reply only (the output is paused)
    reply = sensor.read_quat_mag_accel_gyro()
    q_vn = (reply["q3"], reply["q0"], reply["q1"], reply["q2"])  # VectorNav: scalar last
    (sample,) = get_parser("vectornav").feed(bytes(port.rx), t_ns=0)  # the $VNRRG,15 reply
    assert math.degrees(quat_angle(sample.q, q_vn)) < 1e-9
    assert sample.accel == pytest.approx([reply[f"accel_{a}"] for a in "xyz"], abs=1e-12)
    assert sample.gyro == pytest.approx([reply[f"gyro_{a}"] for a in "xyz"], abs=1e-12)
    still = port.sim.motion.q(0.0)
    assert math.degrees(quat_angle(to_ros_enu_flu(sample).q, still)) < 1e-3  # 6 decimals
    assert reply["accel_z"] == pytest.approx(-9.80665, abs=1e-3)  # still, z down


def test_model_and_the_error_path(vn):
    sensor, _ = vn
    assert sensor._read_register(1)[0].startswith("VN-100")
    with pytest.raises(vectornav.VN200Error):
        sensor._send_command("VNRRG,99")  # an unknown register: $VNERR,08


def test_the_drivers_other_register_reads_are_answered(vn):
    sensor, _ = vn
    assert sensor.read_hardware_revision() == 1
    still = sensor.read_mag_accel_gyro()
    assert still["accel_z"] == pytest.approx(-9.80665, abs=1e-3)  # still, z down
    assert [still[f"gyro_{a}"] for a in "xyz"] == [0.0, 0.0, 0.0]
    assert sensor.read_accel()["accel_z"] == still["accel_z"]
    assert sensor.read_imu()["temperature"] == 25.0
    body = sensor.read_ypr_body_accel_gyro()  # gravity removed: a unit at rest reads ~0
    assert [body[f"body_accel_{a}"] for a in "xyz"] == pytest.approx([0, 0, 0], abs=1e-3)
