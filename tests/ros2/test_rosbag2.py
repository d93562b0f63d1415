"""rosbag2 directories as ROS 2 Jazzy writes them, read back by rosbags and by Foxglove's
mcap-ros2-support (neither is our code)."""

from pathlib import Path

import pytest

from orientbridge.protocols import Sample
from orientbridge.ros import cdr
from orientbridge.ros.messages import IMU, TF_MESSAGE, imu_message, tf_message
from orientbridge.ros.rosbag2 import BagWriter

pytest.importorskip("mcap")
highlevel = pytest.importorskip("rosbags.highlevel")
mcap_ros2_reader = pytest.importorskip("mcap_ros2.reader")
T0 = 1_700_000_000_123_456_789


def _write(path: Path, n: int = 50) -> list[Sample]:
    samples = [
        Sample(
            "vectornav", (1.0, 0.0, 0.0, 0.0), 0, frame="NED", body="FRD", gyro=(0.0, 0.0, 0.1 * k)
        )
        for k in range(n)
    ]
    with BagWriter(path) as bag:
        bag.add_topic("/imu/data", IMU)
        bag.add_topic("/tf", TF_MESSAGE, 100)
        for k, s in enumerate(samples):
            ns = T0 + k * 5_000_000
            bag.write("/imu/data", ns, cdr.encode(IMU, imu_message(s, ns)))
            bag.write("/tf", ns, cdr.encode(TF_MESSAGE, tf_message((1.0, 0.0, 0.0, 0.0), ns)))
    return samples


def test_rosbags_reads_the_bag_with_its_metadata(tmp_path):
    bag = tmp_path / "run"
    _write(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    with highlevel.AnyReader([bag]) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        assert topics == {"/imu/data": (IMU, 50), "/tf": (TF_MESSAGE, 50)}
        assert reader.start_time == T0 and reader.duration == 49 * 5_000_000 + 1
        imus = [
            (t, reader.deserialize(raw, c.msgtype))
            for c, t, raw in reader.messages()
            if c.topic == "/imu/data"
        ]
    assert [t for t, _ in imus] == [T0 + k * 5_000_000 for k in range(50)]
    t, m = imus[7]
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(t, 10**9)
    # a NED/FRD device facing north is yawed 90 deg in ENU; its rate about down is minus
    # the one about up (FLU)
    o = m.orientation
    assert (o.x, o.y, o.z, o.w) == pytest.approx((0.0, 0.0, 2**-0.5, 2**-0.5))
    assert m.angular_velocity.z == pytest.approx(-0.7)
    text = (bag / "metadata.yaml").read_text()
    assert "version: 9" in text and "RIHS01_7d9a00ff1310" in text and 'ros_distro: "jazzy"' in text


def test_foxglove_decoder_reads_the_mcap_file(tmp_path):
    bag = tmp_path / "fox"
    _write(bag, 20)
    seen = {}
    for m in mcap_ros2_reader.read_ros2_messages(str(bag / "fox_0.mcap")):
        seen.setdefault(m.channel.topic, []).append(m.ros_msg)
        assert m.channel.message_encoding == "cdr" and m.schema.encoding == "ros2msg"
        assert m.channel.metadata["topic_type_hash"].startswith("RIHS01_")
        assert "keep_last" in m.channel.metadata["offered_qos_profiles"]
    assert len(seen["/imu/data"]) == 20 and len(seen["/tf"]) == 20
    tf = seen["/tf"][3].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("world", "imu_link")


def test_an_existing_folder_is_not_overwritten(tmp_path):
    (tmp_path / "taken").mkdir()
    with pytest.raises(FileExistsError, match="exists already"):
        BagWriter(tmp_path / "taken")


# ------------------------------------------------- orientbridge export --format rosbag2


@pytest.fixture(scope="module")
def mavlink_log(tmp_path_factory):
    """2 s of MAVLink ATTITUDE_QUATERNION (a NED/FRD device) at 50 Hz, tumbling."""
    from orientbridge.cli import main

    path = tmp_path_factory.mktemp("logs") / "tumble.oblog"
    url = "imusim://mavlink?rate=50&speed=max&duration=2&motion=tumble"
    assert main(["record", "--port", url, "--protocol", "mavlink", "-o", str(path)]) == 0
    return path


def test_export_writes_a_bag_of_the_log_in_enu_flu(mavlink_log, tmp_path, capsys):
    import json

    import numpy as np
    from scipy.spatial.transform import Rotation

    from orientbridge.cli import main
    from orientbridge.logs import open_log

    bag = tmp_path / "tumble_bag"
    assert main(["export", str(mavlink_log), "-o", str(bag), "--format", "rosbag2"]) == 0
    err = capsys.readouterr().err
    assert main(["replay", str(mavlink_log), "--speed", "max", "--format", "jsonl"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert f"on {'/imu/data'}" in err and len(records) == 101
    start = open_log(mavlink_log).header.start_wall_ns
    with highlevel.AnyReader([bag]) as reader:
        msgs = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    imus = [(t, m) for topic, t, m in msgs if topic == "/imu/data"]
    tfs = [m for topic, _, m in msgs if topic == "/tf"]
    assert len(imus) == len(tfs) == len(records)
    ned_to_enu = Rotation.from_matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    frd_to_flu = Rotation.from_matrix([[1, 0, 0], [0, -1, 0], [0, 0, -1]])
    for (t, m), tf, rec in zip(imus, tfs, records, strict=True):
        assert t == start + round(rec["t"] * 1e9)  # log time: the recording's, on the epoch
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t
        w, x, y, z = rec["q"]
        expected = ned_to_enu * Rotation.from_quat([x, y, z, w]) * frd_to_flu.inv()
        o = m.orientation
        assert (Rotation.from_quat([o.x, o.y, o.z, o.w]).inv() * expected).magnitude() < 1e-6
        r = tf.transforms[0].transform.rotation
        assert np.allclose([r.x, r.y, r.z, r.w], [o.x, o.y, o.z, o.w])
        assert m.header.frame_id == "imu_link" and tf.transforms[0].header.frame_id == "world"
    # Foxglove's decoder reads the same file
    (mcap_file,) = bag.glob("*.mcap")
    topics = [m.channel.topic for m in mcap_ros2_reader.read_ros2_messages(str(mcap_file))]
    assert topics.count("/imu/data") == topics.count("/tf") == len(records)


def test_export_refusals_for_a_bag(mavlink_log, tmp_path, capsys, monkeypatch):
    import sys

    from orientbridge.cli import main

    taken = tmp_path / "taken"
    taken.mkdir()
    assert main(["export", str(mavlink_log), "-o", str(taken), "--format", "rosbag2"]) == 2
    assert "exists already" in capsys.readouterr().err
    assert main(["export", str(mavlink_log), "-o", str(tmp_path / "x"), "--format", "bag"]) == 2
    assert "rosbag2" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "mcap.writer", None)
    assert main(["export", str(mavlink_log), "-o", str(tmp_path / "y"), "--format", "rosbag2"]) == 1
    assert "pip install 'orientbridge[mcap]'" in capsys.readouterr().err
