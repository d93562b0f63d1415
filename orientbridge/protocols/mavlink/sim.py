"""The simulated autopilot ``imusim://mavlink`` hosts: it streams ATTITUDE_QUATERNION (the
factory output, ``encode_sample``) and a HEARTBEAT at 1 Hz, and answers a ground station's
commands as the MAVLink common message set describes them.

- COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL (511) for ATTITUDE (30), ATTITUDE_QUATERNION (31)
  or HIGHRES_IMU (105): the message at 1e6 / param2 Hz (-1 stops it, 0 back to its default),
  answered COMMAND_ACK ACCEPTED; MAV_CMD_GET_MESSAGE_INTERVAL (510): COMMAND_ACK, then
  MESSAGE_INTERVAL; any other command COMMAND_ACK UNSUPPORTED. Commands for another system or
  component are not answered.
- REQUEST_DATA_STREAM (superseded, no reply): MAV_DATA_STREAM_EXTRA1 (or ALL) sets ATTITUDE's
  rate in Hz, as ArduPilot does.
- ``firmware=ardupilot-3.6`` answers SET/GET_MESSAGE_INTERVAL UNSUPPORTED (as ArduPilot 3.6
  did); ``firmware=noack`` never answers them (as ArduPilot on some serial links): both still
  take REQUEST_DATA_STREAM. ``gcs=wait``: silent until it hears a ground station's HEARTBEAT.

Rates set by command belong to the link and are gone at a reboot; nothing is stored.
"""

from __future__ import annotations

import struct
from typing import ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import quat_to_zyx
from orientbridge.protocols.mavlink.commands import (
    COMMAND_ACK,
    COMMAND_LONG,
    HEARTBEAT,
    HIGHRES_IMU,
    MAV_CMD_GET_MESSAGE_INTERVAL,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAV_DATA_STREAM_EXTRA1,
    MAV_TYPE_GCS,
    MESSAGE_INTERVAL,
    REQUEST_DATA_STREAM,
    command_ack,
    decode_command_long,
    decode_heartbeat,
    decode_request_data_stream,
    frame,
    heartbeat,
    message_interval,
    split_messages,
)
from orientbridge.protocols.mavlink.parser import (
    MSG_ATTITUDE,
    MSG_ATTITUDE_QUATERNION,
    _frame_v1,
    _frame_v2,
)
from orientbridge.protocols.simulated import SimulatedDevice

__all__ = [
    "SimulatedMavlink",
    "encode_attitude",
    "encode_attitude_quaternion",
    "encode_highres_imu",
]

#: Seconds from a command to its COMMAND_ACK (not specified; a guess of 2 ms)
REPLY_DELAY = 0.002
#: this autopilot: system 1, component 1 (MAV_COMP_ID_AUTOPILOT1), a quadrotor (2) on ArduPilot (3)
SYSTEM, COMPONENT, MAV_TYPE, AUTOPILOT = 1, 1, 2, 3
ACCEPTED, UNSUPPORTED = 0, 3
_FIRMWARES = ("current", "ardupilot-3.6", "noack")


_ATTITUDE = struct.Struct("<I6f")


def _rates(sample: Sample) -> tuple[float, float, float]:
    return sample.gyro if sample.gyro is not None else (0.0, 0.0, 0.0)


def _boot_ms(sample: Sample) -> int:
    t = sample.device_t if sample.device_t is not None else sample.t_ns / 1e9
    return round(t * 1000.0) & 0xFFFFFFFF


def encode_attitude_quaternion(
    sample: Sample, *, version: int = 2, sysid: int = 1, compid: int = 1
) -> bytes:
    """An ATTITUDE_QUATERNION frame for ``sample`` (q taken as NED/FRD, written as is)."""
    payload = struct.pack("<I7f", _boot_ms(sample), *sample.q, *_rates(sample))
    frame = _frame_v2 if version == 2 else _frame_v1
    return frame(MSG_ATTITUDE_QUATERNION, payload, sample.seq or 0, sysid, compid)


def encode_attitude(sample: Sample, *, version: int = 2, sysid: int = 1, compid: int = 1) -> bytes:
    """An ATTITUDE frame for ``sample``: its q (NED/FRD) as roll, pitch, yaw (Z-Y-X, radians)."""
    yaw, pitch, roll = quat_to_zyx(*sample.q)
    payload = _ATTITUDE.pack(_boot_ms(sample), roll, pitch, yaw, *_rates(sample))
    frame = _frame_v2 if version == 2 else _frame_v1
    return frame(MSG_ATTITUDE, payload, sample.seq or 0, sysid, compid)


def encode_highres_imu(sample: Sample) -> bytes:
    """A HIGHRES_IMU frame: accel (m/s^2), gyro (rad/s), mag (gauss: uT / 100), pressures 0,
    temperature (deg C), the fields-updated mask of those sent."""
    accel = sample.accel or (0.0, 0.0, 0.0)
    gyro = sample.gyro or (0.0, 0.0, 0.0)
    mag = tuple(m / 100.0 for m in (sample.mag or (0.0, 0.0, 0.0)))
    temp = 25.0 if sample.temp_c is None else sample.temp_c
    time_us = _boot_ms(sample) * 1000
    payload = struct.pack("<Q13fH", time_us, *accel, *gyro, *mag, 0.0, 0.0, 0.0, temp, 0x11FF)
    return frame(HIGHRES_IMU, payload, seq=sample.seq or 0, sysid=SYSTEM, compid=COMPONENT)


def _heartbeat(sample: Sample) -> bytes:
    payload = heartbeat(MAV_TYPE, AUTOPILOT)
    return frame(HEARTBEAT, payload, seq=sample.seq or 0, sysid=SYSTEM, compid=COMPONENT)


#: stream names: the messages' names
_NAMES = {
    MSG_ATTITUDE_QUATERNION: "ATTITUDE_QUATERNION",
    MSG_ATTITUDE: "ATTITUDE",
    HIGHRES_IMU: "HIGHRES_IMU",
}
_ENCODERS = {
    MSG_ATTITUDE_QUATERNION: encode_attitude_quaternion,
    MSG_ATTITUDE: encode_attitude,
    HIGHRES_IMU: encode_highres_imu,
}


class SimulatedMavlink(SimulatedDevice):
    """An autopilot on one link (see the module docstring)."""

    name = "mavlink"
    url_options: ClassVar[dict[str, str]] = {
        "firmware": "current (default), ardupilot-3.6 (SET_MESSAGE_INTERVAL unsupported), "
        "noack (never acknowledged)",
        "gcs": "wait: silent until a ground station's HEARTBEAT",
    }

    def configure(self, options: dict[str, str]) -> None:
        self.firmware = options.pop("firmware", "current")
        if self.firmware not in _FIRMWARES:
            raise ValueError(f"firmware={self.firmware}: use one of {', '.join(_FIRMWARES)}")
        gcs = options.pop("gcs", "")
        if gcs not in ("", "wait"):
            raise ValueError(f"gcs={gcs}: use gcs=wait, or leave it out")
        self.waiting_for_gcs = gcs == "wait"
        self._buf = bytearray()
        #: default rate of each message (Hz; 0: off), what MAV_CMD_SET_MESSAGE_INTERVAL 0 restores
        self.defaults = {MSG_ATTITUDE_QUATERNION: self.rate, MSG_ATTITUDE: 0.0, HIGHRES_IMU: 0.0}
        self.rates = dict(self.defaults)

    def power_on(self, now: float) -> None:
        if not self.waiting_for_gcs:
            self._start(now)

    def _start(self, now: float) -> None:
        self.set_stream("HEARTBEAT", 1.0, now, _heartbeat, first=now)
        for msgid, hz in self.rates.items():
            if hz:
                self.set_stream(_NAMES[msgid], hz, now, _ENCODERS[msgid], first=now)

    def encode(self, sample: Sample) -> bytes:
        return encode_attitude_quaternion(sample)

    def _set_rate(self, msgid: int, hz: float, now: float) -> None:
        self.rates[msgid] = hz
        self.set_stream(_NAMES[msgid], hz or None, now, _ENCODERS[msgid])

    def receive(self, data: bytes, now: float) -> None:
        self._buf += data
        messages = split_messages(self._buf)
        if messages:
            del self._buf[: messages[-1].end]
        elif len(self._buf) > 1024:
            del self._buf[:-300]
        for message in messages:
            self._answer(message, now)

    def _for_me(self, target: tuple[int, int]) -> bool:
        return target[0] in (0, SYSTEM) and target[1] in (0, COMPONENT)

    def _answer(self, m, now: float) -> None:
        if m.msgid == HEARTBEAT and self.waiting_for_gcs:
            if decode_heartbeat(m.payload)[0] == MAV_TYPE_GCS:
                self.waiting_for_gcs = False
                self._start(now)
            return
        if self.waiting_for_gcs:
            return
        if m.msgid == COMMAND_LONG:
            command, params, target, _ = decode_command_long(m.payload)
            if self._for_me(target):
                self._command(command, params, (m.sysid, m.compid), m.version, now)
        elif m.msgid == REQUEST_DATA_STREAM:
            stream, hz, target, start = decode_request_data_stream(m.payload)
            if self._for_me(target) and stream in (0, MAV_DATA_STREAM_EXTRA1):
                self._set_rate(MSG_ATTITUDE, float(hz) if start else 0.0, now)

    def _command(self, command, params, sender, version, now) -> None:
        interval_commands = (MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_GET_MESSAGE_INTERVAL)
        if command in interval_commands and self.firmware == "noack":
            return
        at = now + REPLY_DELAY
        msgid = int(params[0])
        known = command in interval_commands and msgid in self.rates
        if not known or self.firmware == "ardupilot-3.6":
            self._reply(COMMAND_ACK, command_ack(command, UNSUPPORTED, sender), version, at)
        elif command == MAV_CMD_SET_MESSAGE_INTERVAL:
            interval = params[1]
            hz = 0.0 if interval < 0 else self.defaults[msgid] if interval == 0 else 1e6 / interval
            self._reply(COMMAND_ACK, command_ack(command, ACCEPTED, sender), version, at)
            self._set_rate(msgid, hz, at)
        else:
            self._reply(COMMAND_ACK, command_ack(command, ACCEPTED, sender), version, at)
            hz = self.rates[msgid]
            interval_us = round(1e6 / hz) if hz else -1
            self._reply(MESSAGE_INTERVAL, message_interval(msgid, interval_us), version, at)

    def _reply(self, msgid: int, payload: bytes, version: int, at: float) -> None:
        self.send(frame(msgid, payload, version=version, sysid=SYSTEM, compid=COMPONENT), at)
