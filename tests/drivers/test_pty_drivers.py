"""Drivers that open a device path themselves, unchanged, on ``imusim://`` served on a pty
(`orientbridge.ports.pty_bridge`): Redshift Labs' rsl-comm-py (UM7 broadcasts and register
reads) and pymavlink (``wait_heartbeat``, then ATTITUDE_QUATERNION), and Adafruit's BNO08x-RVC
on the port itself; each reads the attitude orientbridge's parser reads from the same bytes, and
the motion's, within the wire format's rounding."""

import math
import time
from collections import defaultdict
from typing import ClassVar

import pytest

from orientbridge.ports import open_port
from orientbridge.ports.pty_bridge import PtyBridge
from orientbridge.protocols import get_parser
from orientbridge.protocols.base import Sample
from orientbridge.protocols.frames import to_ros_enu_flu
from orientbridge.rotation import quat_angle
from tests.drivers.taps import Tap, driver

#: a turn back and forth about the vertical: consecutive frames differ by up to 0.8 deg at 50 Hz
SWEEP = "motion=sweep&period=6&amplitude=40"


def _witmotion_imu(witmotion, path):
    """``witmotion.IMU`` on ``path``. The driver (1.x) starts its receive thread before its
    constructor sets ``self.subscribers``, so a byte that arrives at once (a WitMotion streams
    from power-up) kills that thread with an AttributeError; a class-level empty table stands in
    until the constructor sets its own."""

    class _Imu(witmotion.IMU):
        subscribers: ClassVar[defaultdict] = defaultdict(list)

    return _Imu(path, baudrate=9600)


def _served(url):
    port = open_port(url, timeout=0)
    tap = Tap(port)
    bridge = PtyBridge(tap)
    bridge.start()
    return tap, bridge


def _ours(protocol, tap, q):
    """orientbridge's sample, decoded from the bytes the driver was sent, that holds the
    driver's quaternion ``q`` (w first, as the driver scaled it): the nearest one, and how far
    it is (deg)."""
    samples = get_parser(protocol).feed(bytes(tap.rx), t_ns=0)
    norm = math.sqrt(sum(c * c for c in q))
    unit = tuple(c / norm for c in q)
    ours = min(samples, key=lambda s: quat_angle(s.q, unit))
    return ours, math.degrees(quat_angle(ours.q, unit))


def _truth_error(tap, sample):
    """How far (deg) orientbridge's ``sample`` is from the motion at its device time."""
    truth = tap.sim.motion.q(sample.device_t)
    return math.degrees(quat_angle(to_ros_enu_flu(sample).q, truth))


def _in_enu(protocol, q):
    """A device-frame quaternion (w first) as ENU/FLU, to compare with the motion."""
    return to_ros_enu_flu(Sample(protocol, tuple(q), 0, frame="NED", body="FRD")).q


def _patiently(read, tries=5):
    """A register read by rsl-comm-py, tried again if unanswered: the driver gives a reply
    200 ms, which a loaded CI box may not schedule the bridge thread within."""
    for _ in range(tries):
        value = read()
        if value is not None:
            return value
    return None


def test_rsl_comm_py_reads_broadcasts_and_registers():
    um7_serial = driver("rsl_comm_py.um7_serial", "rsl-comm-py")
    tap, bridge = _served(f"imusim://um7?rate=50&{SWEEP}")
    try:
        um7 = um7_serial.UM7Serial(port_name=bridge.path)
        packet = next(iter(um7.recv_quaternion_broadcast(num_packets=1)))
        ours, apart = _ours("um7", tap, (packet.q_w, packet.q_x, packet.q_y, packet.q_z))
        assert apart < 1e-6  # the same int16 / 29789.09, w first
        assert _truth_error(tap, ours) < 0.01  # int16 on the wire: about 3e-3 deg of rounding
        # register reads answered (None when unanswered)
        assert _patiently(lambda: um7.get_fw_revision) == "USIM"
        _reg, baud, *_ = _patiently(lambda: um7.creg_com_settings)
        assert "115200" in str(baud)
    finally:
        bridge.stop()
        tap.close()


def test_pymavlink_waits_for_a_heartbeat_then_reads_the_attitude():
    mavutil = driver("pymavlink.mavutil", "pymavlink")
    tap, bridge = _served(f"imusim://mavlink?rate=50&{SWEEP}")
    try:
        link = mavutil.mavlink_connection(bridge.path, baud=115200)
        beat = link.wait_heartbeat(timeout=5)
        assert beat is not None and beat.get_type() == "HEARTBEAT"
        deadline = time.monotonic() + 5
        msg = None
        while msg is None and time.monotonic() < deadline:
            msg = link.recv_match(type="ATTITUDE_QUATERNION", blocking=True, timeout=1)
        assert msg is not None
        link.close()
        ours, apart = _ours("mavlink", tap, (msg.q1, msg.q2, msg.q3, msg.q4))  # MAVLink: w first
        assert apart < 1e-6
        assert ours.device_t == msg.time_boot_ms / 1000
        assert _truth_error(tap, ours) < 1e-4  # float32
    finally:
        bridge.stop()
        tap.close()


def test_adafruit_bno08x_rvc_reads_the_heading():
    rvc = driver("adafruit_bno08x_rvc", "adafruit-circuitpython-bno08x-rvc")
    port = open_port(f"imusim://bno08x-rvc?{SWEEP}", timeout=1.0)
    tap = Tap(port)
    try:
        yaw, pitch, roll, ax, ay, az = rvc.BNO08x_RVC(tap).heading
    finally:
        port.close()
    (frame,) = get_parser("bno08x-rvc").feed(bytes(tap.rx[-19:]), t_ns=0)  # the frame it read
    assert [math.degrees(a) for a in frame.euler] == pytest.approx([yaw, pitch, roll], abs=1e-9)
    # the same mg on the wire; the driver scales by 9.8067 (m/s^2 per g, rounded), we by 9.80665
    assert frame.accel == pytest.approx((ax, ay, az), rel=1e-5)
    assert (pitch, roll) == pytest.approx((0.0, 0.0), abs=0.01)  # a turn about the vertical
    assert az == pytest.approx(9.80665, abs=0.01) and (ax, ay) == pytest.approx((0, 0), abs=0.01)


def test_simulate_imu_serves_a_device_path_for_a_driver(tmp_path, capsys):
    """``orientbridge simulate imu vectornav --pty-link PATH``: vectornav-vn200 on PATH."""
    import threading

    from orientbridge.cli import main

    vectornav = driver("vectornav", "vectornav-vn200")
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
    factory-fresh unit's angle packets (0x53, int16/32768 * 180 deg), the angles orientbridge
    decodes from the same bytes, and no quaternion (0x59 is off until the host switches it on)."""
    witmotion = driver("witmotion", "witmotion")
    tap, bridge = _served(f"imusim://witmotion?rate=20&{SWEEP}")
    try:
        imu = _witmotion_imu(witmotion, bridge.path)
        deadline = time.monotonic() + 5
        angle = None
        while time.monotonic() < deadline and angle is None:
            time.sleep(0.05)
            angle = imu.get_angle()
            angle = None if angle is None or None in angle else angle
        quat = imu.get_quaternion()
        imu.close()
    finally:
        bridge.stop()
        tap.close()
    assert angle is not None and (quat is None or None in quat)
    # (roll, pitch, yaw) deg; orientbridge's euler is (yaw, pitch, roll)
    ours = [
        tuple(math.degrees(a) for a in reversed(s.euler))
        for s in get_parser("witmotion").feed(bytes(tap.rx), t_ns=0)
        if s.euler is not None
    ]
    nearest = min(ours, key=lambda rpy: abs(rpy[2] - angle[2]))
    assert nearest == pytest.approx(angle, abs=1e-9)
    assert angle[:2] == pytest.approx((0.0, 0.0), abs=0.01)  # a turn about the vertical


def test_a_device_with_a_baud_rate_of_its_own_is_served_at_it():
    """A factory WitMotion talks at 9600: the port opened at 115200 would hear noise, but a pty
    has no baud rate and the bridge keeps the port at the device's; the driver reads angles."""
    witmotion = driver("witmotion", "witmotion")
    tap, bridge = _served(f"imusim://witmotion?{SWEEP}")
    try:
        imu = _witmotion_imu(witmotion, bridge.path)
        deadline = time.monotonic() + 5
        angle = None
        while angle is None and time.monotonic() < deadline:
            time.sleep(0.05)
            angle = imu.get_angle()
            angle = None if angle is None or None in angle else angle
        imu.close()
    finally:
        bridge.stop()
        tap.close()
    assert tap.baudrate == 9600 and angle is not None
    parser = get_parser("witmotion")
    assert parser.feed(bytes(tap.rx), t_ns=0) and parser.stats.checksum_errors == 0
