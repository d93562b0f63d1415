"""stream/follow/goto --publish ros2, follow and listen on ros2: sources, end to end over DDS
on loopback; every payload a test checks is decoded (or, for targets, encoded) by rosbags,
not by orientbridge's CDR code."""

import itertools
import json
import math
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from orientbridge.cli import main
from orientbridge.protocols import get_protocol

from .conftest import ROOT, START_TIMEOUT, child_env, needs_dds, wait_for_line

needs_dds()
rosbags_typesys = pytest.importorskip("rosbags.typesys")
TYPESTORE = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
IMU, TF = "sensor_msgs/msg/Imu", "tf2_msgs/msg/TFMessage"
JOINTS = "sensor_msgs/msg/JointState"
QSTAMPED, PSTAMPED = "geometry_msgs/msg/QuaternionStamped", "geometry_msgs/msg/PointStamped"

WORLD_TO_ENU = {"ENU": np.eye(3), "NED": np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])}
BODY_TO_FLU = {"FLU": np.eye(3), "FRD": np.diag([1, -1, -1])}


def _ros_expected(rec, protocol):
    """What the Imu of JSONL record ``rec`` must hold (scipy, from the protocol's frames)."""
    cls = get_protocol(protocol)
    world, body = WORLD_TO_ENU[cls.frame], BODY_TO_FLU[cls.body]
    w, x, y, z = rec["q"]
    r = (
        Rotation.from_matrix(world)
        * Rotation.from_quat([x, y, z, w])
        * Rotation.from_matrix(body).inv()
    )
    gyro = body @ np.array(rec["gyro"]) if "gyro" in rec else None
    accel = body @ np.array(rec["accel"]) if "accel" in rec else None
    return r, gyro, accel


def _vec(v):
    return np.array([v.x, v.y, v.z])


@pytest.mark.parametrize("protocol", ["xsens", "vectornav"])  # an ENU and a NED device
def test_stream_publishes_imu_and_tf_that_another_process_receives(protocol, capture, capsys):
    cap = capture(("/imu/data", IMU), ("/tf", TF), count=100)
    url = f"imusim://{protocol}?rate=100&duration=2&motion=figure8"
    before = time.time_ns()
    status = main(
        ["stream", "--port", url, "--protocol", protocol, "--format", "jsonl",
         "--publish", "ros2", "--tf", "--frame-id", "imu_link", "--parent-frame", "world"]
    )  # fmt: skip
    printed = capsys.readouterr()
    got = cap.finish()
    assert status == 0 and "publishing on ROS 2 topics /imu/data, /tf" in printed.err
    records = [json.loads(line) for line in printed.out.splitlines()]
    imus = [TYPESTORE.deserialize_cdr(cdr, IMU) for cdr, _ in got["/imu/data"]]
    tfs = [TYPESTORE.deserialize_cdr(cdr, TF) for cdr, _ in got["/tf"]]
    assert len(records) == 201 and len(imus) >= 100 and len(tfs) >= 100, cap.stderr

    def orientation(m):
        o = m.orientation
        return Rotation.from_quat([o.x, o.y, o.z, o.w])

    # samples before the subscriber was matched are not delivered: find where it came in
    first_r, _, _ = _ros_expected(records[0], protocol)
    first = min(
        range(len(records)),
        key=lambda k: (
            _ros_expected(records[k], protocol)[0].inv() * orientation(imus[0])
        ).magnitude(),
    )
    assert first_r is not None
    t0, stamp0 = records[first]["t"], None
    # each topic's reader is matched on its own: pair Imu and TF by stamp
    tf_at = {
        (t.transforms[0].header.stamp.sec, t.transforms[0].header.stamp.nanosec): t for t in tfs
    }
    paired = 0
    for i, m in enumerate(imus):
        rec = records[first + i]
        r, gyro, accel = _ros_expected(rec, protocol)
        assert (r.inv() * orientation(m)).magnitude() < 1e-6
        np.testing.assert_allclose(_vec(m.angular_velocity), gyro, atol=1e-6)
        np.testing.assert_allclose(_vec(m.linear_acceleration), accel, atol=1e-6)
        # the simulated device is still: its specific force points up in ENU
        np.testing.assert_allclose(
            orientation(m).apply(_vec(m.linear_acceleration)), [0, 0, 9.80665], atol=1e-3
        )
        assert list(m.orientation_covariance) == [0.0] * 9  # sent, covariance unknown
        assert (
            m.angular_velocity_covariance[0] == 0.0 and m.linear_acceleration_covariance[0] == 0.0
        )
        assert m.header.frame_id == "imu_link"
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        stamp0 = stamp if stamp0 is None else stamp0
        assert abs((stamp - stamp0) - round((rec["t"] - t0) * 1e9)) <= 1000  # the source's times
        tf = tf_at.get((m.header.stamp.sec, m.header.stamp.nanosec))
        if tf is None:
            continue
        paired += 1
        (t,) = tf.transforms
        assert (t.header.frame_id, t.child_frame_id) == ("world", "imu_link")
        q = t.transform.rotation
        assert (q.x, q.y, q.z, q.w) == (
            m.orientation.x,
            m.orientation.y,
            m.orientation.z,
            m.orientation.w,
        )
    assert paired >= 90  # nearly every Imu has its TF (both readers matched by then)
    # ROS time: Unix epoch, from this host's clock when the stream published
    assert before - 10**9 <= stamp0 <= time.time_ns() + 10**9


def _start_follow(*args):
    cmd = [sys.executable, "-m", "orientbridge", "follow", *args]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    wait_for_line(proc, proc.stdout, "pan deg")  # the loop runs (its first live line)
    return proc


_LIVE = re.compile(r"^\s+(\d+\.\d+)\s+(-?\d+\.\d|n/a)\s+(-?\d+\.\d|n/a)")


def _wait_pointing(proc, pan, tilt, timeout=START_TIMEOUT, tol=1.0, times=1) -> list[str]:
    """Live lines of ``follow`` until present (pan, tilt) in degrees is within ``tol`` in
    ``times`` live lines in a row (2: at rest there, not passing through on the way)."""
    end = time.monotonic() + timeout
    lines = []
    in_a_row = 0
    while time.monotonic() < end:
        line = wait_for_line(proc, proc.stdout, "", timeout=max(0.1, end - time.monotonic()))
        lines.append(line)
        m = _LIVE.match(line)
        if not m:
            continue  # an event line: the run of live lines goes on
        near = "n/a" not in m.groups() and abs(float(m.group(2)) - pan) <= tol
        in_a_row = in_a_row + 1 if near and abs(float(m.group(3)) - tilt) <= tol else 0
        if in_a_row >= times:
            return lines
    raise AssertionError(f"follow never pointed at pan {pan}, tilt {tilt}: {''.join(lines[-5:])}")


def _target(type_name, value):
    """A target message as rosbags encodes it (not our encoder)."""
    T = TYPESTORE.types
    header = T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](0, 0), "base_link")
    if type_name == QSTAMPED:
        x, y, z, w = value
        msg = T[QSTAMPED](header, T["geometry_msgs/msg/Quaternion"](x, y, z, w))
    else:
        msg = T[PSTAMPED](header, T["geometry_msgs/msg/Point"](*value))
    return TYPESTORE.serialize_cdr(msg, type_name)


def _quat_xyzw(pan_deg, tilt_deg):
    """The zero-roll orientation at (pan, tilt): Rz(pan) * Ry(-tilt), x, y, z, w."""
    return Rotation.from_euler("ZY", [pan_deg, -tilt_deg], degrees=True).as_quat()


def _publish_until(writer, payload, proc, pan, tilt, tol=1.0, times=1):
    """Send ``payload`` every 50 ms until follow's live lines show (pan, tilt) within ``tol``
    (``times`` lines in a row)."""
    import threading

    stop = threading.Event()

    def run():
        while not stop.is_set():
            writer.write(payload)
            stop.wait(0.05)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        return _wait_pointing(proc, pan, tilt, tol=tol, times=times)
    finally:
        stop.set()
        thread.join()


@pytest.mark.parametrize("type_name", [QSTAMPED, PSTAMPED])
def test_follow_takes_ros2_targets_and_refuses_nan_and_zero(type_name, capture):
    from orientbridge.net.ros2.discovery import Discovery
    from orientbridge.net.ros2.participant import RawWriter, participant, release

    joints = capture(("/gimbal/joint_states", JOINTS), until_gone=True)
    source = f"ros2:/gimbal/target?type={type_name}&reliability=reliable"
    proc = _start_follow(
        "--imu-port", source, "--servo-port", "dxlsim://?ids=1,2", "--publish", "ros2",
        "--joint-rate", "20",
    )  # fmt: skip
    p = participant(Discovery.from_env())
    try:
        writer = RawWriter(p, "/gimbal/target", type_name)
        end = time.monotonic() + START_TIMEOUT
        while not writer.matched and time.monotonic() < end:
            time.sleep(0.01)
        if type_name == QSTAMPED:
            first, second = (
                _target(QSTAMPED, _quat_xyzw(30, 20)),
                _target(QSTAMPED, _quat_xyzw(-20, 10)),
            )
            bad = [_target(QSTAMPED, (0.0, 0.0, 0.0, 0.0)), _target(QSTAMPED, (math.nan, 0, 0, 1))]
            aims = [(30, 20), (-20, 10)]
        else:  # look at (1, 1, 1): pan 45, tilt asin(1/sqrt 3); then at (2, -1, 0)
            first, second = _target(PSTAMPED, (1.0, 1.0, 1.0)), _target(PSTAMPED, (2.0, -1.0, 0.0))
            bad = [_target(PSTAMPED, (0.0, 0.0, 0.0)), _target(PSTAMPED, (math.nan, 1.0, 0.0))]
            aims = [
                (45, math.degrees(math.atan2(1, math.sqrt(2)))),
                (math.degrees(math.atan2(-1, 2)), 0),
            ]
        _publish_until(writer, first, proc, *aims[0])
        for payload in bad * 3:  # refused by the source: the gimbal stays where it points
            writer.write(payload)
        # at rest on it (two live lines 0.25 s apart, not one on the way in, still braking):
        # the last joint state, up to one --joint-rate period older, is then where it ended
        lines = _publish_until(writer, second, proc, *aims[1], tol=0.3, times=2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=START_TIMEOUT)
        writer.close()
    finally:
        release(p)
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "IMU source     6 orientations refused" in out, out
    assert re.search(r"refused\s+0 targets", out), out  # none reached the control loop
    for line in lines:  # from the first target to the second: no swing anywhere else
        m = _LIVE.match(line)
        if m and "n/a" not in m.groups():
            pan = float(m.group(2))
            assert min(aims[0][0], aims[1][0]) - 1 <= pan <= max(aims[0][0], aims[1][0]) + 1
    got = joints.finish(timeout=START_TIMEOUT)["/gimbal/joint_states"]
    states = [TYPESTORE.deserialize_cdr(cdr, JOINTS) for cdr, _ in got]
    assert states and all(list(s.name) == ["pan", "tilt"] for s in states)
    last = states[-1]
    assert np.degrees(last.position) == pytest.approx(aims[1], abs=1.5)
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states]
    assert all(b - a >= 1 / 20 - 1e-3 for a, b in itertools.pairwise(stamps))  # --joint-rate


def test_goto_publishes_joint_states_while_it_moves(capture, capsys):
    cap = capture(("/gimbal/joint_states", JOINTS), until_gone=True)
    status = main(
        ["goto", "--servo-port", "dxlsim://goto-ros2?ids=1,2", "--look-at", "0,1,0", "--wait",
         "--publish", "ros2"]
    )  # fmt: skip
    assert status == 0, capsys.readouterr().err
    states = [
        TYPESTORE.deserialize_cdr(cdr, JOINTS) for cdr, _ in cap.finish()["/gimbal/joint_states"]
    ]
    assert states and list(states[-1].name) == ["pan", "tilt"]
    assert math.degrees(states[-1].position[0]) == pytest.approx(90, abs=3)


def test_listen_prints_what_a_ros2_publisher_sends(capsys):
    from orientbridge.net import NetSettings, open_publisher
    from orientbridge.protocols import Sample

    cmd = [
        sys.executable,
        "-m",
        "orientbridge",
        "listen",
        "ros2:/lab/imu",
        "--format",
        "jsonl",
        "--count",
        "5",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    wait_for_line(proc, proc.stderr, "listening on ROS 2 topic /lab/imu")
    q = (0.9238795325112867, 0.0, 0.0, 0.3826834323650898)  # 45 deg about z, ENU
    with open_publisher("ros2:/lab/imu", NetSettings()) as pub:
        end = time.monotonic() + START_TIMEOUT
        k = 0
        while proc.poll() is None and time.monotonic() < end:
            pub.write(Sample("xsens", q, 0, gyro=(0.0, 0.0, 0.5)), k * 0.01)
            k += 1
            time.sleep(0.01)
    out, err = proc.communicate(timeout=START_TIMEOUT)
    lines = [json.loads(line) for line in out.splitlines()]
    assert proc.returncode == 0 and len(lines) == 5, err
    assert lines[0]["protocol"] == "ros2" and lines[0]["q"] == pytest.approx(list(q))
    assert lines[0]["gyro"] == pytest.approx([0.0, 0.0, 0.5]) and "accel" not in lines[0]
    assert "ros2 /lab/imu: " in err


@pytest.mark.parametrize(
    ("args", "advice"),
    [
        (["listen", "ros2:/imu?type=sensor_msgs/msg/Foo"], "geometry_msgs/msg/QuaternionStamped"),
        (["listen", "ros2:/1abc"], "starts with a digit"),
        (["listen", "ros2://x"], "empty part"),
        (["listen", "ros2:/imu?qos=fast"], "type= and reliability="),
        (
            ["stream", "--port", "imusim://xsens", "--protocol", "xsens", "--publish", "ros2:/a b"],
            "letters",
        ),
        (
            ["stream", "--port", "imusim://xsens", "--protocol", "xsens", "--tf"],
            "add --publish ros2",
        ),
        (
            [
                "stream",
                "--port",
                "imusim://xsens",
                "--protocol",
                "xsens",
                "--publish",
                "ros2",
                "--frame-id",
                "/imu",
            ],
            "no leading /",
        ),
        (
            [
                "stream",
                "--port",
                "imusim://xsens",
                "--protocol",
                "xsens",
                "--publish",
                "ros2",
                "--publish",
                "ros2:/b",
            ],
            "given twice",
        ),
        (
            [
                "follow",
                "--imu-port",
                "ros2:/imu/data",
                "--servo-port",
                "dxlsim://?ids=1,2",
                "--publish",
                "ros2",
            ],
            "publish onto the source",
        ),
        (
            [
                "goto",
                "--servo-port",
                "dxlsim://?ids=1,2",
                "--look-at",
                "1,0,0",
                "--publish",
                "ros2:/x",
            ],
            "joint states only",
        ),
        (["view", "--port", "ros2:/imu?type=nope"], "unknown ROS 2 source type"),
    ],
)
def test_bad_input_is_refused_with_what_to_type(args, advice, capsys):
    assert main(args) == 2
    assert advice in capsys.readouterr().err


def test_domain_id_out_of_range_is_refused(monkeypatch, capsys):
    monkeypatch.setenv("ROS_DOMAIN_ID", "300")
    assert main(["listen", "ros2"]) == 2
    assert "0..232" in capsys.readouterr().err
    args = ["stream", "--port", "imusim://xsens", "--protocol", "xsens", "--publish", "ros2"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "export ROS_DOMAIN_ID=0" in err and "samples from" not in err  # nothing was opened


def test_missing_extra_names_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "cyclonedds", None)
    assert main(["listen", "ros2"]) == 1
    assert "pip install 'orientbridge[ros2]'" in capsys.readouterr().err
    args = ["stream", "--port", "imusim://xsens?duration=0.2", "--protocol", "xsens"]
    assert main([*args, "--format", "jsonl", "--publish", "ros2"]) == 1
    assert "pip install 'orientbridge[ros2]'" in capsys.readouterr().err


def test_view_shows_a_ros2_imu_and_republishes_it_with_joint_states(capture):
    import threading

    from orientbridge.net.ros2.discovery import Discovery
    from orientbridge.net.ros2.participant import RawWriter, participant, release

    cap = capture(("/view/imu", IMU), ("/gimbal/joint_states", JOINTS), until_gone=True)
    cmd = [sys.executable, "-m", "orientbridge", "view", "--port", "ros2:/head/imu",
           "--servo-port", "dxlsim://?ids=1,2", "--http", "127.0.0.1:0", "--duration", "3",
           "--publish", "ros2:/view/imu", "--frame-id", "head"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    wait_for_line(proc, proc.stdout, "open http")
    T = TYPESTORE.types
    x, y, z, w = Rotation.from_euler("ZY", [30, -10], degrees=True).as_quat()
    zero = T["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0)
    msg = T[IMU](
        T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](0, 0), "imu_link"),
        T["geometry_msgs/msg/Quaternion"](x, y, z, w), np.zeros(9),
        zero, np.array([-1.0] + [0.0] * 8), zero, np.array([-1.0] + [0.0] * 8),
    )  # fmt: skip
    payload = TYPESTORE.serialize_cdr(msg, IMU)
    p = participant(Discovery.from_env())
    stop = threading.Event()
    try:
        writer = RawWriter(p, "/head/imu", IMU)

        def run():
            while not stop.is_set():
                writer.write(payload)
                stop.wait(0.02)

        thread = threading.Thread(target=run, daemon=True)
        thread.start()
        proc.communicate(timeout=START_TIMEOUT)
        stop.set()
        thread.join()
        writer.close()
    finally:
        stop.set()
        release(p)
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    got = cap.finish(timeout=START_TIMEOUT)
    imus = [TYPESTORE.deserialize_cdr(cdr, IMU) for cdr, _ in got["/view/imu"]]
    states = [TYPESTORE.deserialize_cdr(cdr, JOINTS) for cdr, _ in got["/gimbal/joint_states"]]
    assert imus and states, cap.stderr
    o = imus[-1].orientation
    assert (o.x, o.y, o.z, o.w) == pytest.approx((x, y, z, w), abs=1e-12)
    assert imus[-1].header.frame_id == "head"
    assert imus[-1].angular_velocity_covariance[0] == -1.0  # not in the source: not invented
    assert list(states[-1].name) == ["pan", "tilt"]


def test_publish_twice_zenoh_and_ros2_together(capture, capsys):
    pytest.importorskip("zenoh", reason="the zenoh extra is not installed")
    import socket

    from orientbridge.net.zenoh.session import SessionOptions
    from orientbridge.net.zenoh.subscriber import ZenohSource

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"  # loopback, scouting off
    cap = capture(("/imu/data", IMU), count=20)
    with ZenohSource("lab/both", SessionOptions(listen=(endpoint,))) as zsource:
        url = "imusim://witmotion?rate=100&duration=1.5"
        status = main(
            ["stream", "--port", url, "--protocol", "witmotion", "--format", "jsonl",
             "--publish", "ros2", "--publish", "zenoh:lab/both", "--zenoh-connect", endpoint]
        )  # fmt: skip
        heard = zsource.read(5.0)
        end = time.monotonic() + START_TIMEOUT
        while len(heard) < 20 and time.monotonic() < end:
            heard += zsource.read(0.2)
    err = capsys.readouterr().err
    got = cap.finish()["/imu/data"]
    assert status == 0 and "ROS 2 topics /imu/data" in err and "Zenoh key lab/both" in err
    assert len(got) >= 20 and len(heard) >= 20
    imu = TYPESTORE.deserialize_cdr(got[-1][0], IMU)
    assert imu.header.frame_id == "imu_link" and heard[-1].protocol == "witmotion"
