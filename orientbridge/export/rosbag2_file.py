"""Export to a rosbag2 directory that ``ros2 bag play`` and Foxglove read (``--format rosbag2``).

The bag (`orientbridge.ros.rosbag2.BagWriter`: ``metadata.yaml`` + MCAP storage, CDR payloads,
``ros2msg`` schemas) holds:

- ``/imu/data``: ``sensor_msgs/msg/Imu`` per sample, in ENU/FLU, covariances per REP-145
  (`orientbridge.ros.messages.imu_message`), header frame ``child_frame`` (``--frame-id``);
- ``/tf``: ``tf2_msgs/msg/TFMessage``, ``parent_frame`` -> ``child_frame``, the same rotation.

Nothing else: the raw bytes and the log's notes have no ROS 2 message type (the MCAP export
keeps them). Log times and header stamps are the recording's times: ns since the Unix epoch
when the log header knows its wall-clock start, else since the log started (a raw capture:
wire-time estimates). Chunks are written as they come, so memory stays flat.
"""

from __future__ import annotations

from orientbridge.export.chunks import Chunk, LogChunks
from orientbridge.export.writer import ChunkWriter, WriteOptions
from orientbridge.protocols.frames import to_ros_enu_flu
from orientbridge.ros.cdr import encode
from orientbridge.ros.messages import IMU, TF_MESSAGE, imu_message, tf_message
from orientbridge.ros.rosbag2 import BagWriter

__all__ = ["TOPIC_IMU", "TOPIC_TF", "Rosbag2Writer"]

TOPIC_IMU = "/imu/data"
TOPIC_TF = "/tf"


class Rosbag2Writer(ChunkWriter):
    """Writes the rosbag2 directory ``out`` (which must not exist yet)."""

    extra = "mcap"
    extra_module = "mcap.writer"

    def __init__(self, out: str, log: LogChunks, options: WriteOptions):
        super().__init__(out, log, options)
        start = log.header.start_wall_ns
        self._offset = int(start) if start is not None else 0
        self.bag = BagWriter(out)
        self.bag.add_topic(TOPIC_IMU, IMU)
        self.bag.add_topic(TOPIC_TF, TF_MESSAGE, 100)

    def write(self, chunk: Chunk) -> None:
        o = self.options
        bag = self.bag
        for sample, t in zip(chunk.as_samples(), chunk.t_ns.tolist(), strict=True):
            ns = self._offset + int(t)
            ros = to_ros_enu_flu(sample)
            bag.write(TOPIC_IMU, ns, encode(IMU, imu_message(ros, ns, o.child_frame)))
            tf = tf_message(ros.q, ns, o.parent_frame, o.child_frame)
            bag.write(TOPIC_TF, ns, encode(TF_MESSAGE, tf))
            self.rows += 1

    def close(self) -> dict[str, int]:
        return self.bag.close()
