"""ROS 2 transport (the ``ros2`` extra: Cyclone DDS): ROS 2 messages over DDS, no ROS needed.

Publish (``--publish ros2[:TOPIC]``, default ``/imu/data``): ``sensor_msgs/msg/Imu`` on TOPIC,
``tf2_msgs/msg/TFMessage`` on ``/tf`` with ``--tf``, ``sensor_msgs/msg/JointState`` on
``/gimbal/joint_states`` for a gimbal (`Ros2Publisher`).

Subscribe (``ros2[:TOPIC][?type=TYPE][&reliability=reliable]``, default ``/imu/data`` and
``sensor_msgs/msg/Imu``): Imu, QuaternionStamped, PoseStamped or PointStamped (a point to look
at) become samples (`Ros2Source`).

Discovery follows ROS 2's environment (`orientbridge.net.ros2.discovery`).
"""

from __future__ import annotations

from dataclasses import dataclass
from urllib.parse import parse_qs

from orientbridge.ros.messages import IMU, TARGET_TYPES
from orientbridge.ros.msgdefs import normalize_name
from orientbridge.ros.names import DEFAULT_TOPIC, JOINT_TOPIC, TF_TOPIC, topic_name

__all__ = [
    "DEFAULT_TOPIC",
    "JOINT_TOPIC",
    "SCHEME",
    "TF_TOPIC",
    "Ros2Target",
    "open_publisher",
    "open_source",
    "parse_publish",
    "parse_source",
]

SCHEME = "ros2"
_TYPE_EXAMPLE = "e.g. ros2:/gimbal/target?type=geometry_msgs/msg/QuaternionStamped"


@dataclass(frozen=True)
class Ros2Target:
    """A topic, its message type and (for a source) whether to ask for reliable delivery."""

    topic: str = DEFAULT_TOPIC
    type_name: str = IMU
    reliable: bool = False


def _split(spec: str) -> tuple[str, str]:
    if spec != SCHEME and not spec.startswith(SCHEME + ":"):
        raise ValueError(f"{spec!r} is not a ROS 2 spec; type ros2 or ros2:TOPIC")
    rest = spec[len(SCHEME) + 1 :]
    topic, _, query = rest.partition("?")
    return topic, query


def _check_environment() -> None:
    """Refuse ROS 2 variables that cannot work (ROS_DOMAIN_ID=300) before anything opens."""
    from orientbridge.net.ros2.discovery import Discovery

    Discovery.from_env()


def parse_publish(spec: str) -> Ros2Target:
    """The Imu topic of ``--publish ros2[:TOPIC]``; ValueError saying what to type."""
    _check_environment()
    topic, query = _split(spec)
    if query:
        raise ValueError(
            f"--publish {spec}: a published topic takes no ?options (its type is {IMU}); "
            "type --publish ros2 or --publish ros2:/imu/data"
        )
    return Ros2Target(topic_name(topic) if topic else DEFAULT_TOPIC)


def parse_type(text: str) -> str:
    """The full name of a source's ``type=`` value; ValueError listing the types taken."""
    try:
        name = normalize_name(text)
    except ValueError:
        name = text
    if name not in TARGET_TYPES:
        raise ValueError(
            f"unknown ROS 2 source type {text!r}: use one of {', '.join(TARGET_TYPES)}; "
            + _TYPE_EXAMPLE
        )
    return name


def parse_source(spec: str) -> Ros2Target:
    """Topic, type and reliability of a ``ros2[:TOPIC][?type=...]`` source; ValueError."""
    _check_environment()
    topic, query = _split(spec)
    options = parse_qs(query, keep_blank_values=True) if query else {}
    unknown = sorted(set(options) - {"type", "reliability"})
    if unknown:
        raise ValueError(
            f"unknown option {unknown[0]!r} in {spec!r}: a ROS 2 source takes type= and "
            f"reliability=; {_TYPE_EXAMPLE}"
        )
    type_name = parse_type(options["type"][-1]) if "type" in options else IMU
    reliability = options.get("reliability", ["best_effort"])[-1]
    if reliability not in ("best_effort", "reliable"):
        raise ValueError(
            f"reliability={reliability!r}: use reliability=best_effort (the default: matches "
            "every publisher) or reliability=reliable"
        )
    return Ros2Target(
        topic_name(topic) if topic else DEFAULT_TOPIC, type_name, reliability == "reliable"
    )


def open_publisher(target: Ros2Target, settings, protocol: str):
    from orientbridge.net.ros2.publisher import Ros2Publisher

    return Ros2Publisher(target.topic, settings.publish)


def open_source(target: Ros2Target, settings):
    from orientbridge.net.ros2.subscriber import Ros2Source

    return Ros2Source(target.topic, target.type_name, reliable=target.reliable)
