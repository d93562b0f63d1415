"""Receive ROS 2 messages over DDS as samples: an IMU driver's topic or a planner's targets.

`Ros2Source` subscribes to one topic of one type (`orientbridge.ros.messages.TARGET_TYPES`):
``sensor_msgs/msg/Imu`` (orientation, with angular velocity and linear acceleration when sent),
``geometry_msgs/msg/QuaternionStamped``, ``geometry_msgs/msg/PoseStamped`` (its orientation)
or ``geometry_msgs/msg/PointStamped`` (a point to look at: zero roll). Each message becomes a
`Sample` in ENU world / FLU body (ROS's REP-103 frames), ``protocol`` ``"ros2"``, ``t_ns`` the
local monotonic arrival time; ``extra`` keeps ``topic``, ``type``, ``frame_id`` and the
message's ``stamp_ns`` (ROS time).

Malformed payloads are counted (``stats.unknown_frames``) and skipped; a zero, NaN or
infinite quaternion (or a look-at point at the origin) is refused and counted
(``stats.bad_quaternions``), never handed on, so it never reaches the servos.
"""

from __future__ import annotations

import time

from orientbridge.net.ros2.discovery import Discovery
from orientbridge.net.ros2.participant import RawReader, participant, release
from orientbridge.protocols import ParserStats, Sample
from orientbridge.ros.cdr import CdrError, decode
from orientbridge.ros.messages import IMU, BadTarget, target_from_message
from orientbridge.ros.names import DEFAULT_TOPIC

__all__ = ["Ros2Source"]


class Ros2Source:
    """Samples from the ROS 2 topic ``topic`` of message type ``type_name``.

    Reads like `orientbridge.streaming.SampleReader` (``read``, ``stats``, ``seconds``, a
    context manager); ``seconds(sample)`` is the time since the source opened. A best-effort
    reader by default, which matches reliable and best-effort publishers alike; ``reliable``
    asks reliable publishers for retransmissions.
    """

    finished = False
    recorder = None

    def __init__(
        self,
        topic: str = DEFAULT_TOPIC,
        type_name: str = IMU,
        *,
        reliable: bool = False,
        discovery: Discovery | None = None,
    ):
        self.topic = topic
        self.type_name = type_name
        query = "" if type_name == IMU else f"?type={type_name}"
        self.url = f"ros2:{topic}{query}"
        self.protocol = "ros2"
        self.discovery = discovery or Discovery.from_env()
        self.stats = ParserStats()
        self.last_error: str | None = None
        self.participant = participant(self.discovery)
        try:
            self._reader = RawReader(self.participant, topic, type_name, reliable=reliable)
        except BaseException:
            release(self.participant)
            raise
        self._t0_ns = time.monotonic_ns()

    @property
    def key(self) -> str:
        """The topic (what ``listen`` names, as a Zenoh source's key)."""
        return self.topic

    @property
    def matched(self) -> int:
        """Publishers matched now."""
        return self._reader.matched

    def read(self, timeout: float = 1.0) -> list[Sample]:
        """Samples that arrived, waiting up to ``timeout`` s for the first one."""
        out: list[Sample] = []
        for payload, _source_ns in self._reader.take(max(timeout, 0.0)):
            self._decode(payload, out)
        return out

    def _decode(self, payload: bytes, out: list[Sample]) -> None:
        self.stats.bytes += len(payload)
        try:
            msg = decode(self.type_name, payload)
            sample, stamp = target_from_message(self.type_name, msg)
        except BadTarget as exc:
            self.stats.frames += 1
            self.stats.bad_quaternions += 1
            self.last_error = f"{self.topic}: {exc}"
            return
        except (CdrError, KeyError, TypeError) as exc:
            self.stats.unknown_frames += 1
            self.last_error = f"{self.topic}: not a {self.type_name}: {exc}"
            return
        self.stats.frames += 1
        self.stats.samples += 1
        sample.t_ns = time.monotonic_ns()
        sample.extra = {
            "topic": self.topic,
            "type": self.type_name,
            "frame_id": msg["header"]["frame_id"],
            "stamp_ns": stamp,
        }
        out.append(sample)

    def seconds(self, sample: Sample) -> float:
        """Seconds from opening the source to the sample's arrival."""
        return (sample.t_ns - self._t0_ns) / 1e9

    def close(self) -> None:
        p, self.participant = self.participant, None
        if p is not None:
            self._reader.close()
            release(p)

    def __enter__(self) -> Ros2Source:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
