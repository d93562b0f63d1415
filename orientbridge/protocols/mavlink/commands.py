"""The MAVLink messages of a set-up conversation, both ways (what `setup` sends as a ground
station and the simulated autopilot answers): HEARTBEAT, COMMAND_LONG, COMMAND_ACK,
MESSAGE_INTERVAL, REQUEST_DATA_STREAM, frames of either version, and a scanner of the frames in
a byte buffer. Message layouts: mavlink/mavlink ``common.xml`` and ``minimal.xml`` (fields on
the wire sorted by size, extensions last); sources in ``firmware_protocols/mavlink/SPEC.md``,
"Set-up".
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from orientbridge.protocols.mavlink.messages import MESSAGES
from orientbridge.protocols.mavlink.parser import _frame_v1, _frame_v2, crc16_mcrf4xx

__all__ = [
    "MAV_RESULT",
    "Message",
    "command_ack",
    "command_long",
    "decode_command_ack",
    "decode_command_long",
    "frame",
    "heartbeat",
    "message_interval",
    "request_data_stream",
    "split_messages",
]

HEARTBEAT = 0
REQUEST_DATA_STREAM = 66
COMMAND_LONG = 76
COMMAND_ACK = 77
HIGHRES_IMU = 105
MESSAGE_INTERVAL = 244
MAV_CMD_GET_MESSAGE_INTERVAL = 510
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
#: MAV_DATA_STREAM_EXTRA1: ATTITUDE (and, on ArduPilot, SIMSTATE, AHRS2, PID_TUNING)
MAV_DATA_STREAM_EXTRA1 = 10
#: this ground station's ids (255: a GCS; 190: MAV_COMP_ID_MISSIONPLANNER)
GCS_SYSTEM, GCS_COMPONENT = 255, 190

#: MAV_RESULT values
MAV_RESULT = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
    7: "COMMAND_LONG_ONLY",
    8: "COMMAND_INT_ONLY",
    9: "UNSUPPORTED_MAV_FRAME",
    10: "NOT_IN_CONTROL",
}
#: MAV_AUTOPILOT values a HEARTBEAT names most often
AUTOPILOTS = {0: "generic", 3: "ArduPilot", 12: "PX4", 8: "none (not an autopilot)"}

_HEARTBEAT = struct.Struct("<IBBBBB")  # custom_mode, type, autopilot, base_mode, status, version
_COMMAND_LONG = struct.Struct("<7fHBBB")  # param1..7, command, target sys/comp, confirmation
_COMMAND_ACK = struct.Struct("<HB")  # command, result (extensions: progress, ...)
_MESSAGE_INTERVAL = struct.Struct("<iH")  # interval_us, message_id
_REQUEST_DATA_STREAM = struct.Struct("<HBBBB")  # rate Hz, target sys/comp, stream id, start


@dataclass(frozen=True)
class Message:
    """One MAVLink frame with a good CRC: message id, sender ids, payload (zero-padded to the
    message's full length, as v2 truncates trailing zeros), MAVLink version, end offset."""

    msgid: int
    sysid: int
    compid: int
    payload: bytes
    version: int
    end: int


def frame(
    msgid: int,
    payload: bytes,
    *,
    version: int = 2,
    seq: int = 0,
    sysid: int = GCS_SYSTEM,
    compid: int = GCS_COMPONENT,
) -> bytes:
    """A v1 or v2 frame (unsigned) of message ``msgid`` (MAVLink 1 has no extension fields:
    they are cut off; MAVLink 2 drops trailing zero bytes)."""
    if version == 1:
        return _frame_v1(msgid, payload[: MESSAGES[msgid][2]], seq, sysid, compid)
    return _frame_v2(msgid, payload, seq, sysid, compid)


def split_messages(buf: bytes | bytearray) -> list[Message]:
    """The frames of known messages with a good CRC in ``buf``, in order (anything else, a cut
    frame at the end included, is stepped over)."""
    out = []
    pos = 0
    n = len(buf)
    while pos < n:
        v1, v2 = buf.find(b"\xfe", pos), buf.find(b"\xfd", pos)
        start = min(i for i in (v1, v2, n) if i >= 0)
        if start >= n:
            break
        version = 2 if buf[start] == 0xFD else 1
        head = 10 if version == 2 else 6
        if start + head > n:
            break
        length = buf[start + 1]
        if version == 2:
            signed = buf[start + 2] & 0x01
            sysid, compid = buf[start + 5], buf[start + 6]
            msgid = int.from_bytes(buf[start + 7 : start + 10], "little")
        else:
            signed = 0
            sysid, compid, msgid = buf[start + 3], buf[start + 4], buf[start + 5]
        end = start + head + length + 2 + (13 if signed else 0)
        known = MESSAGES.get(msgid)
        if known is None:
            pos = start + 1
            continue
        if end > n:
            break
        body_end = start + head + length
        crc = crc16_mcrf4xx(bytes(buf[start + 1 : body_end]) + bytes((known[1],)))
        if crc != int.from_bytes(buf[body_end : body_end + 2], "little"):
            pos = start + 1
            continue
        payload = bytes(buf[start + head : body_end]).ljust(known[3], b"\0")
        out.append(Message(msgid, sysid, compid, payload, version, end))
        pos = end
    return out


def heartbeat(mav_type: int = MAV_TYPE_GCS, autopilot: int = MAV_AUTOPILOT_INVALID) -> bytes:
    """HEARTBEAT payload (a ground station's by default: MAVLink version 3)."""
    return _HEARTBEAT.pack(0, mav_type, autopilot, 0, 0, 3)


def decode_heartbeat(payload: bytes) -> tuple[int, int]:
    """(type, autopilot) of a HEARTBEAT payload."""
    _, mav_type, autopilot, _, _, _ = _HEARTBEAT.unpack_from(payload)
    return mav_type, autopilot


def command_long(command: int, params, target: tuple[int, int], confirmation: int = 0) -> bytes:
    """COMMAND_LONG payload: ``params`` (up to 7 floats, the rest 0) for ``target`` (sys, comp)."""
    p = [float(v) for v in params] + [0.0] * (7 - len(params))
    return _COMMAND_LONG.pack(*p, command, target[0], target[1], confirmation)


def decode_command_long(payload: bytes) -> tuple[int, tuple[float, ...], tuple[int, int], int]:
    """(command, params, (target system, target component), confirmation)."""
    *params, command, system, component, confirmation = _COMMAND_LONG.unpack_from(payload)
    return command, tuple(params), (system, component), confirmation


def command_ack(command: int, result: int, target: tuple[int, int] = (0, 0)) -> bytes:
    """COMMAND_ACK payload (with the extensions: progress 0, result_param2 0, target)."""
    return _COMMAND_ACK.pack(command, result) + struct.pack("<BiBB", 0, 0, *target)


def decode_command_ack(payload: bytes) -> tuple[int, int]:
    """(command, result) of a COMMAND_ACK payload."""
    return _COMMAND_ACK.unpack_from(payload)


def message_interval(message_id: int, interval_us: int) -> bytes:
    """MESSAGE_INTERVAL payload (-1: disabled, 0: not available)."""
    return _MESSAGE_INTERVAL.pack(interval_us, message_id)


def decode_message_interval(payload: bytes) -> tuple[int, int]:
    """(message id, interval µs) of a MESSAGE_INTERVAL payload."""
    interval_us, message_id = _MESSAGE_INTERVAL.unpack_from(payload)
    return message_id, interval_us


def request_data_stream(stream: int, rate_hz: int, target: tuple[int, int], start: bool) -> bytes:
    """REQUEST_DATA_STREAM payload (superseded, but what older autopilots understand)."""
    return _REQUEST_DATA_STREAM.pack(rate_hz, target[0], target[1], stream, int(start))


def decode_request_data_stream(payload: bytes) -> tuple[int, int, tuple[int, int], bool]:
    """(stream id, rate Hz, target, start)."""
    rate, system, component, stream, start = _REQUEST_DATA_STREAM.unpack_from(payload)
    return stream, rate, (system, component), bool(start)
