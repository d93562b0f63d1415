"""Drivers that open a device path themselves, unchanged, on ``imusim://`` served on a pty
(`orientbridge.ports.pty_bridge`): Redshift Labs' rsl-comm-py (UM7 broadcasts and register
reads) and pymavlink (``wait_heartbeat``, then ATTITUDE_QUATERNION); each reads the attitude
orientbridge's parser reads and the motion's, within the wire format's rounding."""

import math
import time

import pytest

from orientbridge.ports import open_port
from orientbridge.ports.pty_bridge import PtyBridge
from orientbridge.protocols.base import Sample
from orientbridge.protocols.frames import to_ros_enu_flu
from orientbridge.rotation import quat_angle


def _served(url):
    port = open_port(url, timeout=0)
    bridge = PtyBridge(port)
    bridge.start()
    return port, bridge


def _in_enu(protocol, q):
    """A device-frame quaternion (w first) as ENU/FLU, to compare with the motion."""
    return to_ros_enu_flu(Sample(protocol, tuple(q), 0, frame="NED", body="FRD")).q


def test_rsl_comm_py_reads_broadcasts_and_registers():
    um7_serial = pytest.importorskip("rsl_comm_py.um7_serial")
    port, bridge = _served("imusim://um7?rate=50&motion=still")
    try:
        um7 = um7_serial.UM7Serial(port_name=bridge.path)
        packet = next(iter(um7.recv_quaternion_broadcast(num_packets=1)))
        q = (packet.q_w, packet.q_x, packet.q_y, packet.q_z)
        # int16 / 29789.09 on the wire: about 2e-3 deg of rounding
        assert math.degrees(quat_angle(_in_enu("um7", q), port.sim.motion.q(0.0))) < 0.01
        assert um7.get_fw_revision  # a register read answered (None when unanswered)
        settings = um7.creg_com_settings
        assert settings is not None
    finally:
        bridge.stop()
        port.close()


def test_pymavlink_waits_for_a_heartbeat_then_reads_the_attitude():
    mavutil = pytest.importorskip("pymavlink.mavutil")
    port, bridge = _served("imusim://mavlink?rate=50&motion=still")
    try:
        link = mavutil.mavlink_connection(bridge.path, baud=115200)
        beat = link.wait_heartbeat(timeout=5)
        assert beat is not None and beat.get_type() == "HEARTBEAT"
        deadline = time.monotonic() + 5
        msg = None
        while msg is None and time.monotonic() < deadline:
            msg = link.recv_match(type="ATTITUDE_QUATERNION", blocking=True, timeout=1)
        assert msg is not None
        q = (msg.q1, msg.q2, msg.q3, msg.q4)  # MAVLink: w first
        assert math.degrees(quat_angle(_in_enu("mavlink", q), port.sim.motion.q(0.0))) < 1e-4
        link.close()
    finally:
        bridge.stop()
        port.close()


def test_adafruit_bno08x_rvc_reads_the_heading():
    rvc = pytest.importorskip("adafruit_bno08x_rvc")
    port = open_port("imusim://bno08x-rvc?motion=still", timeout=1.0)
    try:
        yaw, pitch, roll, ax, ay, az = rvc.BNO08x_RVC(port).heading
        assert (yaw, pitch, roll) == pytest.approx((0.0, 0.0, 0.0), abs=0.01)  # 0.01 deg units
        assert az == pytest.approx(9.80665, abs=0.01)
        assert (ax, ay) == pytest.approx((0.0, 0.0), abs=0.01)
    finally:
        port.close()


def test_simulate_imu_serves_a_device_path_for_a_driver(tmp_path, capsys):
    """``orientbridge simulate imu vectornav --pty-link PATH``: vectornav-vn200 on PATH."""
    import threading

    from orientbridge.cli import main

    vectornav = pytest.importorskip("vectornav")
    link = tmp_path / "vn100"
    argv = ["simulate", "imu", "vectornav", "--pty-link", str(link), "--duration", "2"]
    codes = []
    server = threading.Thread(target=lambda: codes.append(main(argv)), daemon=True)
    server.start()
    deadline = time.monotonic() + 10
    while not link.is_symlink() and time.monotonic() < deadline:
        time.sleep(0.02)
    sensor = vectornav.VN200(str(link), timeout=1.0)
    sensor.connect()
    assert sensor.read_model_number().startswith("VN-100")
    sensor.disconnect()
    server.join(10)
    assert codes == [0] and not link.exists()  # the link is gone with the server
    assert capsys.readouterr().out.strip() == str(link)


def test_simulate_imu_refuses_what_is_not_an_imu(tmp_path):
    from orientbridge.cli import main

    argv = ["simulate", "imu", "dxlsim://?ids=1", "--pty-link", str(tmp_path / "x")]
    assert main(argv) != 0
    assert main(["simulate", "imu", "nosuch", "--pty-link", str(tmp_path / "y")]) != 0


def test_witmotion_driver_reads_the_attitude():
    """The witmotion PyPI driver (`witmotion.IMU`) reads what ``imusim://witmotion`` sends: a
    factory-fresh unit's angle packets (0x53, int16/32768 * 180 deg) match the motion within
    that rounding, and there is no quaternion (0x59 is off until the host switches it on)."""
    witmotion = pytest.importorskip("witmotion")
    port, bridge = _served("imusim://witmotion?rate=20&motion=still")
    try:
        imu = witmotion.IMU(bridge.path, baudrate=9600)
        deadline = time.monotonic() + 5
        angle = None
        while time.monotonic() < deadline and angle is None:
            time.sleep(0.05)
            angle = imu.get_angle()
            angle = None if angle is None or None in angle else angle
        quat = imu.get_quaternion()
        imu.close()
        assert angle == pytest.approx((0.0, 0.0, 0.0), abs=0.01)  # still and level
        assert quat is None or None in quat
    finally:
        bridge.stop()
        port.close()
