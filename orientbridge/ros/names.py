"""ROS 2 topic names: what ROS 2 allows, and how DDS spells them.

Rules (ROS 2 design article "Topic and Service name mapping to DDS"): a name is tokens of
letters, digits and underscores separated by ``/``; no token starts with a digit; no empty
token (``//``) and no trailing ``/``; no ``__``. A relative name (``imu/data``) is taken in the
root namespace (``/imu/data``): orientbridge is not a node with a namespace. ``~`` and ``{}``
substitutions are refused. On DDS a topic ``/imu/data`` is ``rt/imu/data``.
"""

from __future__ import annotations

import re

__all__ = [
    "DDS_TOPIC_PREFIX",
    "DEFAULT_TOPIC",
    "JOINT_TOPIC",
    "MAX_TOPIC_LENGTH",
    "TF_TOPIC",
    "dds_topic",
    "topic_name",
]

#: The topics orientbridge uses unless told otherwise: IMU samples (REP-145's name), the
#: transforms, the gimbal's joint states.
DEFAULT_TOPIC = "/imu/data"
TF_TOPIC = "/tf"
JOINT_TOPIC = "/gimbal/joint_states"

DDS_TOPIC_PREFIX = "rt"
#: rmw implementations refuse DDS topic names past 255 characters (the "rt" prefix included).
MAX_TOPIC_LENGTH = 255 - len(DDS_TOPIC_PREFIX)

_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def topic_name(name: str) -> str:
    """``name`` as a fully qualified ROS 2 topic name; ValueError saying what to type."""
    example = "e.g. /imu/data or /gimbal/target"
    full = name if name.startswith("/") else "/" + name
    problem = None
    if full == "/":
        problem = "it is empty"
    elif "//" in full:
        problem = "it has an empty part (//)"
    elif full.endswith("/"):
        problem = "it ends with /"
    elif "__" in full:
        problem = "it has a double underscore (__)"
    elif len(full) > MAX_TOPIC_LENGTH:
        problem = f"it is longer than {MAX_TOPIC_LENGTH} characters"
    else:
        for token in full[1:].split("/"):
            if token[0].isdigit():
                problem = f"the part {token!r} starts with a digit"
                break
            if not _TOKEN.match(token):
                problem = f"the part {token!r} has characters other than letters, digits and _"
                break
    if problem:
        raise ValueError(f"ROS 2 topic name {name!r} is not allowed: {problem}; {example}")
    return full


def dds_topic(name: str) -> str:
    """The DDS topic of the ROS 2 topic ``name`` (``/imu/data`` -> ``rt/imu/data``)."""
    return DDS_TOPIC_PREFIX + topic_name(name)
