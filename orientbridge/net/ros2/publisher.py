"""Publish samples and gimbal joints as ROS 2 messages over DDS.

Per IMU sample: ``sensor_msgs/msg/Imu`` on the topic (ENU/FLU, covariances per REP-145: see
`orientbridge.ros.messages`), and with ``tf`` a ``tf2_msgs/msg/TFMessage`` on ``/tf``
(``parent_frame`` -> ``frame_id``). Per gimbal read-back: ``sensor_msgs/msg/JointState`` on
``/gimbal/joint_states``, at most ``joint_rate_hz`` a second.

Stamps are ROS time (ns since the Unix epoch): the first sample is stamped with the host's
clock as it is published, later ones by the source's own times after it (``t``), so a
replayed or simulated stream keeps its recorded spacing; a sample without a time (a raw
capture) gets the host's clock. Writes never wait long for subscribers: a refused write is
counted (``errors``, ``last_error``) and the stream goes on.
"""

from __future__ import annotations

import time

from orientbridge.net.base import PublishOptions
from orientbridge.net.ros2.discovery import Discovery
from orientbridge.net.ros2.participant import RawWriter, participant, release
from orientbridge.protocols import Sample
from orientbridge.protocols.frames import to_ros_enu_flu
from orientbridge.ros.cdr import encode
from orientbridge.ros.messages import (
    IMU,
    JOINT_STATE,
    TF_MESSAGE,
    imu_message,
    joint_state_message,
    tf_message,
)
from orientbridge.ros.names import DEFAULT_TOPIC, JOINT_TOPIC, TF_TOPIC

__all__ = ["Ros2Publisher"]

#: history depth of /tf (ROS 2's tf2 broadcasters use 100)
TF_DEPTH = 100


class Ros2Publisher:
    """An output (``write(sample, t)``, ``write_joints(joints)``, ``close()``) on ROS 2 topics."""

    def __init__(
        self,
        topic: str = DEFAULT_TOPIC,
        options: PublishOptions | None = None,
        discovery: Discovery | None = None,
        clock=time.time_ns,
    ):
        self.options = options or PublishOptions()
        self.topic = topic
        self.discovery = discovery or Discovery.from_env()
        self.clock = clock
        self.participant = participant(self.discovery)
        self.published = 0
        self.errors = 0
        self.last_error: str | None = None
        self.joint_states = 0
        self._anchor_ns: int | None = None
        self._next_joints_ns = 0
        self._joint_period_ns = int(1e9 / self.options.joint_rate_hz)
        o = self.options
        try:
            self._imu = RawWriter(self.participant, topic, IMU) if o.imu else None
            self._tf = RawWriter(self.participant, TF_TOPIC, TF_MESSAGE, TF_DEPTH) if o.tf else None
            self._joints = (
                RawWriter(self.participant, JOINT_TOPIC, JOINT_STATE) if o.joints else None
            )
        except BaseException:
            release(self.participant)
            raise
        topics = [t for t, w in ((topic, self._imu), (TF_TOPIC, self._tf)) if w is not None]
        if self._joints is not None:
            topics.append(JOINT_TOPIC)
        self.description = f"ROS 2 topics {', '.join(topics)}; {self.discovery.describe()}"

    def stamp_ns(self, t: float | None) -> int:
        """The ROS time of a sample ``t`` seconds into its stream (see the module's text)."""
        if t is None:
            return self.clock()
        offset = round(t * 1e9)
        if self._anchor_ns is None:
            self._anchor_ns = self.clock() - offset
        return self._anchor_ns + offset

    def _send(self, writer: RawWriter, payload: bytes) -> bool:
        try:
            writer.write(payload)
        except Exception as exc:  # DDSException: a write timeout, a deleted participant
            self.errors += 1
            self.last_error = f"{writer.topic}: {exc}"
            return False
        return True

    def write(self, sample: Sample, t: float | None) -> None:
        if self._imu is None and self._tf is None:
            return
        ns = self.stamp_ns(t)
        ros = to_ros_enu_flu(sample)
        o = self.options
        sent = False
        if self._imu is not None:
            sent = self._send(self._imu, encode(IMU, imu_message(ros, ns, o.frame_id)))
        if self._tf is not None:
            msg = tf_message(ros.q, ns, o.parent_frame, o.frame_id)
            sent = self._send(self._tf, encode(TF_MESSAGE, msg)) or sent
        if sent:
            self.published += 1

    def write_joints(self, joints: dict[str, float | None]) -> None:
        """Publish joint positions (rad), dropping calls within 1 / joint_rate_hz of the last."""
        if self._joints is None:
            return
        now = self.clock()
        if now < self._next_joints_ns:
            return
        msg = joint_state_message(joints, now)
        if msg is None:
            return
        self._next_joints_ns = now + self._joint_period_ns
        if self._send(self._joints, encode(JOINT_STATE, msg)):
            self.joint_states += 1

    @property
    def matched(self) -> dict[str, int]:
        """Subscribers matched per topic now."""
        writers = (self._imu, self._tf, self._joints)
        return {w.topic: w.matched for w in writers if w is not None}

    def close(self) -> None:
        p, self.participant = self.participant, None
        if p is None:
            return
        for writer in (self._imu, self._tf, self._joints):
            if writer is not None:
                writer.close()
        self._imu = self._tf = self._joints = None
        release(p)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
