"""The simulated MicroStrain 3DM-GX5-25: the data packets it streams for a sample, written from
the MIP data-communications protocol.

`SimulatedMip` is the device ``imusim://mip`` hosts; `encode_sample` is its packets as a function.
It answers the base and 3DM commands a host sets a unit up with (Ping, Set to Idle, Device
Information, Resume, Reset; Message Format, Get Data Base Rate, Datastream Control, Device
Settings, UART Baudrate: `commands`) with their ACK/NACK field 0xF1 and reply fields; a Message
Format replaces the factory stream by one stream per descriptor set holding the fields asked,
at the base rate (1000 Hz) over their decimation. A packet whose checksum fails is ignored.
URL option ``sets``: ``filter`` (default: IMU data in the sensor set 0x80, attitude in the
estimation-filter set 0x82, one of each per sample), ``both`` (attitude in both sets, each its
own stream, as a GX5-25 set up for both estimators: the sensor set's complementary filter at
``sensor_rate`` Hz, default the URL's rate, reads 1.5 deg of roll away from the estimation
filter; both sets carry the shared reference timestamp 0xD5 and its delta 0xD6) or ``sensor``
(the sensor set's attitude only, as a 3DM-GX3-25).
"""

from __future__ import annotations

import math
import struct
from typing import ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import GAUSS_PER_UT
from orientbridge.protocols.frames import to_device_frame
from orientbridge.protocols.mip import commands as cmd
from orientbridge.protocols.mip.parser import (
    FILTER_SET,
    SENSOR_SET,
    STANDARD_GRAVITY,
    encode_packet,
)
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.rotation import quat_mul

__all__ = ["SimulatedMip", "encode_sample"]

_F3H = struct.Struct(">3fH")  # a filter vector and its valid flag
_F4H = struct.Struct(">4fH")  # the filter quaternion and its valid flag
_DHH = struct.Struct(">dHH")  # time of week (s), week, valid flag
_F3 = struct.Struct(">3f")
_U64 = struct.Struct(">Q")
#: How far the sensor set's complementary filter reads from the estimation filter (roll, rad):
#: two estimators of one unit disagree by about this much (the mip_sdk recording: ~1.6 deg).
SENSOR_ROLL_OFFSET = math.radians(1.5)
_SENSOR_OFFSET_Q = (math.cos(SENSOR_ROLL_OFFSET / 2), math.sin(SENSOR_ROLL_OFFSET / 2), 0.0, 0.0)


class _MipStreams(SimulatedDevice):
    """The streaming side of `SimulatedMip`: the factory stream and the URL's ``sets``."""

    name = "mip"
    url_options: ClassVar[dict[str, str]] = {
        "sets": "filter (default), both or sensor: the descriptor sets that carry attitude",
        "sensor_rate": "Hz of the sensor set's stream with sets=both (default: rate)",
    }

    def configure(self, options: dict[str, str]) -> None:
        self.sets = options.pop("sets", "filter")
        if self.sets not in ("filter", "both", "sensor"):
            raise ValueError(f"sets must be filter, both or sensor, not {self.sets!r}")
        text = options.pop("sensor_rate", None)
        try:
            self.sensor_rate = self.rate if text is None else float(text)
        except ValueError:
            self.sensor_rate = float("nan")
        if not self.sensor_rate > 0 or math.isinf(self.sensor_rate):
            raise ValueError(f"sensor_rate must be a number above 0, not {text!r}")
        self._last_ref: dict[int, int] = {}
        self._rx = bytearray()
        self.idle = False
        self.formats: dict[int, list[tuple[int, int]]] | None = None  # None: the factory stream
        self.enabled = {SENSOR_SET: True, FILTER_SET: True}
        self.startup: dict[int, list[tuple[int, int]]] | None = None  # saved formats
        self.nvm_writes = 0
        self.uart_baud = 115200

    def power_on(self, now: float) -> None:
        self._factory(now, first=now)

    def _factory(self, now: float, first: float | None = None) -> None:
        """The stream a unit sends before any Message Format (the URL's ``sets``)."""
        if self.sets == "filter":
            self.set_stream("data", self.rate, now, self.encode, first=first)
            return
        if self.sets == "both":
            self.set_stream("filter", self.rate, now, self._filter_packet, first=first)
        self.set_stream("sensor", self.sensor_rate, now, self._sensor_packet, first=first)

    def encode(self, sample: Sample) -> bytes:
        return encode_sample(sample)

    def _shared(self, desc_set: int, sample: Sample) -> list[tuple[int, bytes]]:
        """0xD5 (ns since power-up) and 0xD6 (ns since this set's last 0xD5)."""
        ref = round((sample.device_t or 0.0) * 1e9)
        delta = ref - self._last_ref.get(desc_set, ref)
        self._last_ref[desc_set] = ref
        return [(0xD5, _U64.pack(ref)), (0xD6, _U64.pack(delta))]

    def _filter_packet(self, sample: Sample) -> bytes:
        sample = to_device_frame(sample, "NED", "FRD")
        fields = [*self._shared(FILTER_SET, sample), (0x03, _F4H.pack(*sample.q, 1))]
        if sample.gyro is not None:
            fields.append((0x0E, _F3H.pack(*sample.gyro, 1)))
        return encode_packet(FILTER_SET, fields)

    def _sensor_packet(self, sample: Sample) -> bytes:
        """Shared time, accel (g), gyro, mag (gauss) and the complementary filter's Euler."""
        sample = to_device_frame(sample, "NED", "FRD")
        fields = self._shared(SENSOR_SET, sample)
        if sample.accel is not None:
            fields.append((0x04, _F3.pack(*(a / STANDARD_GRAVITY for a in sample.accel))))
        if sample.gyro is not None:
            fields.append((0x05, _F3.pack(*sample.gyro)))
        if sample.mag is not None:
            fields.append((0x06, _F3.pack(*(m * GAUSS_PER_UT for m in sample.mag))))
        w, x, y, z = quat_mul(sample.q, _SENSOR_OFFSET_Q)
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        fields.append((0x0C, _F3.pack(roll, pitch, yaw)))
        return encode_packet(SENSOR_SET, fields)


def encode_sample(sample: Sample) -> bytes:
    """What a 3DM-GX5-25 streams for a sample: a sensor (0x80) packet with scaled accel (g) and
    mag (gauss) when the sample has them, then an estimation-filter (0x82) packet: GPS timestamp
    (if ``device_t``), attitude quaternion (valid), compensated angular rate (if gyro).

    ``sample.mag`` is taken in microtesla (the simulator's unit) and sent in gauss (1 G = 100 uT);
    accel in m/s^2 is sent in g. A sample in other frames (the simulator's ENU/FLU) is first
    re-expressed in NED/FRD."""
    sample = to_device_frame(sample, "NED", "FRD")
    imu = b""
    sensor = []
    if sample.accel is not None:
        sensor.append((0x04, _F3.pack(*(a / STANDARD_GRAVITY for a in sample.accel))))
    if sample.mag is not None:
        sensor.append((0x06, _F3.pack(*(m * GAUSS_PER_UT for m in sample.mag))))
    if sensor:
        imu = encode_packet(SENSOR_SET, sensor)
    fields = []
    if sample.device_t is not None:
        fields.append((0x11, _DHH.pack(sample.device_t, 0, 1)))
    fields.append((0x03, _F4H.pack(*sample.q, 1)))
    if sample.gyro is not None:
        fields.append((0x0E, _F3H.pack(*sample.gyro, 1)))
    return imu + encode_packet(FILTER_SET, fields)


#: Base rate of the sensor and filter sets (Hz; the 3DM-CV7's, "Protocol Support").
BASE_RATE_HZ = 1000
#: Fields the simulated unit can stream per set (the ones orientbridge's parser reads).
FIELDS = {
    SENSOR_SET: (0x04, 0x05, 0x06, 0x0A, 0x0C, 0xD5, 0xD6),
    FILTER_SET: (0x03, 0x05, 0x0E, 0x1C, 0x11, 0xD5, 0xD6),
}
#: Seconds from a command's end to its reply (not documented; one millisecond, as the other
#: simulated devices take); a baud change takes hold this long after its ACK (the DCP: at most
#: 250 ms).
REPLY_S = 0.001
BAUD_SWITCH_S = 0.02
MIP_BAUDS = (9600, 19200, 115200, 230400, 460800, 921600)
_INFO = (b"3DM-GX5-25", b"6251-4220", b"0000000001", b"imusim", b"5g, 300dps")


#: legacy stream id -> the set it streams, for the simulated unit's streams
_LEGACY_SETS = {cmd.LEGACY_STREAM[s]: s for s in FIELDS}


def _text16(text: bytes) -> bytes:
    return text[:16].ljust(16, b" ")


class _Answers:
    """The command side of `SimulatedMip` (mixed in below, to keep the streaming part short)."""

    def receive(self, data: bytes, now: float) -> None:
        self._rx += data
        for packet in cmd.split_packets(self._rx):
            self._command(packet, now)
        # keep only a packet still arriving: from the last sync on, if it is not complete
        last = self._rx.rfind(b"\x75\x65")
        if last < 0:
            self._rx.clear()
            return
        whole = last + 4 <= len(self._rx) and last + 6 + self._rx[last + 3] <= len(self._rx)
        del self._rx[: len(self._rx) if whole else last]

    def _reply(self, desc_set, desc, code, fields, now) -> None:
        out = [(0xF1, bytes((desc, code))), *(fields if code == 0 else [])]
        self.send(encode_packet(desc_set, out), now + REPLY_S)

    def _command(self, packet, now) -> None:
        for desc, data in packet.fields:
            which = (packet.desc_set, desc)
            if packet.desc_set not in (cmd.BASE_SET, cmd.COMMAND_SET):
                self._reply(packet.desc_set, desc, 6, [], now)
                continue
            handler = self._HANDLERS.get(which)
            if handler is None:
                self._reply(packet.desc_set, desc, 1, [], now)
                continue
            try:
                code, fields = handler(self, data, now)
            except (IndexError, ValueError, struct.error):
                code, fields = 3, []  # a field too short or a value out of range
            self._reply(packet.desc_set, desc, code, fields, now)

    # -- base commands ---------------------------------------------------------------------
    def _ping(self, data, now):
        return 0, []

    def _idle(self, data, now):
        self.idle = True
        self._restart(now)
        return 0, []

    def _resume(self, data, now):
        self.idle = False
        self._restart(now)
        return 0, []

    def _info(self, data, now):
        info = struct.pack(">H", 1000) + b"".join(_text16(t) for t in _INFO)
        return 0, [(0x81, info)]

    def _descriptors(self, data, now):
        """Get Device Descriptors: every command it answers and every field it can stream, as
        u16 (set << 8 | descriptor)."""
        known = [*self._HANDLERS, *((s, d) for s, fields in FIELDS.items() for d in fields)]
        return 0, [(0x82, b"".join(bytes(which) for which in known))]

    def _reset(self, data, now):
        self.formats = self.startup
        self.idle = False
        self._restart(now + 0.5)
        return 0, []

    # -- 3DM commands ----------------------------------------------------------------------
    def _message_format(self, data, now):
        selector, desc_set = data[0], data[1]
        if desc_set not in FIELDS:
            return 3, []
        current = self._formats().get(desc_set, [])
        if selector == cmd.READ:
            body = bytes((desc_set, len(current))) + b"".join(
                struct.pack(">BH", d, dec) for d, dec in current
            )
            return 0, [(0x8F, body)]
        if selector == cmd.SAVE:
            self.startup = dict(self._formats())
            self.nvm_writes += 1
            return 0, []
        if selector != cmd.APPLY:
            return 3, []
        n = data[2]
        wanted = [struct.unpack_from(">BH", data, 3 + 3 * k) for k in range(n)]
        if any(d not in FIELDS[desc_set] or dec == 0 for d, dec in wanted):
            return 3, []  # a descriptor this set does not have: NACK, the format unchanged
        formats = self._formats()
        formats[desc_set] = wanted
        self.formats = formats
        self._restart(now)
        return 0, []

    def _base_rate(self, data, now):
        if data[0] not in FIELDS:
            return 3, []
        return 0, [(0x8E, struct.pack(">BH", data[0], BASE_RATE_HZ))]

    def _datastream(self, data, now):
        selector, desc_set, enable = data[0], data[1], data[2]
        # a stream by its descriptor set (newer units) or its legacy id (Generation 5: 1, 3)
        desc_set = _LEGACY_SETS.get(desc_set, desc_set)
        if selector != cmd.APPLY or desc_set not in (0, *FIELDS):
            return 3, []
        for s in FIELDS if desc_set == 0 else (desc_set,):
            self.enabled[s] = bool(enable)
        self._restart(now)
        return 0, []

    def _settings(self, data, now):
        if data[0] != cmd.SAVE:
            return 3, []
        self.startup = dict(self._formats())
        self.nvm_writes += 1
        return 0, []

    def _uart_baud(self, data, now):
        if data[0] == cmd.READ:
            return 0, [(0x87, struct.pack(">I", self.uart_baud))]
        (baud,) = struct.unpack_from(">I", data, 1)
        if data[0] != cmd.APPLY or baud not in MIP_BAUDS:
            return 3, []
        self.uart_baud = baud
        self.set_baud(baud, now + REPLY_S + BAUD_SWITCH_S)
        return 0, []

    _HANDLERS: ClassVar[dict] = {
        cmd.PING: _ping,
        cmd.SET_IDLE: _idle,
        cmd.DEVICE_INFO: _info,
        cmd.DEVICE_DESCRIPTORS: _descriptors,
        cmd.RESUME: _resume,
        cmd.RESET: _reset,
        cmd.MESSAGE_FORMAT: _message_format,
        cmd.BASE_RATE: _base_rate,
        cmd.DATASTREAM: _datastream,
        cmd.DEVICE_SETTINGS: _settings,
        cmd.UART_BAUD: _uart_baud,
    }

    # -- the streams -----------------------------------------------------------------------
    def _formats(self) -> dict[int, list[tuple[int, int]]]:
        if self.formats is not None:
            return {k: list(v) for k, v in self.formats.items()}
        # the factory stream (the URL's sets), as a read of its formats gives it back
        dec = max(1, round(BASE_RATE_HZ / self.rate))
        if self.sets == "filter":  # IMU data in the sensor set, attitude in the filter set
            return {
                SENSOR_SET: [(0x04, dec), (0x06, dec)],
                FILTER_SET: [(0x11, dec), (0x03, dec), (0x0E, dec)],
            }
        sdec = max(1, round(BASE_RATE_HZ / self.sensor_rate))
        sensor = [(d, sdec) for d in (0xD5, 0xD6, 0x04, 0x05, 0x06, 0x0C)]
        if self.sets == "sensor":
            return {SENSOR_SET: sensor, FILTER_SET: []}
        return {SENSOR_SET: sensor, FILTER_SET: [(d, dec) for d in (0xD5, 0xD6, 0x03, 0x0E)]}

    def _restart(self, now: float) -> None:
        for name in list(self.stream_rates()):
            self.set_stream(name, None, now)
        if self.idle:
            return
        if self.formats is None:
            self._factory(now)
            return
        for desc_set, fields in self.formats.items():
            if not fields or not self.enabled.get(desc_set, True):
                continue
            dec = min(d for _, d in fields)
            encode = self._set_encoder(desc_set, tuple(d for d, _ in fields))
            self.set_stream(f"set-{desc_set:02x}", BASE_RATE_HZ / dec, now, encode)

    def _set_encoder(self, desc_set: int, fields: tuple[int, ...]):
        def encode(sample: Sample) -> bytes:
            return encode_fields(desc_set, fields, sample, self)

        return encode


class SimulatedMip(_Answers, _MipStreams):
    """A 3DM-GX5-25: the factory stream (a sensor 0x80 and a filter 0x82 packet per sample),
    and the set-up commands answered (see the module)."""


def encode_fields(desc_set: int, fields: tuple[int, ...], sample: Sample, device) -> bytes:
    """A packet of ``desc_set`` holding ``fields`` for ``sample`` (a Message Format's stream)."""
    sample = to_device_frame(sample, "NED", "FRD")
    shared = dict(device._shared(desc_set, sample)) if {0xD5, 0xD6} & set(fields) else {}
    out = []
    for desc in fields:
        if desc in shared:
            out.append((desc, shared[desc]))
        elif desc_set == FILTER_SET:
            if desc == 0x03:
                out.append((0x03, _F4H.pack(*sample.q, 1)))
            elif desc == 0x05:
                out.append((0x05, _F3H.pack(*_rpy(sample.q), 1)))
            elif desc == 0x0E:
                out.append((0x0E, _F3H.pack(*(sample.gyro or (0.0, 0.0, 0.0)), 1)))
            elif desc == 0x1C:
                out.append((0x1C, _F3H.pack(*(sample.accel or (0.0, 0.0, 0.0)), 1)))
            elif desc == 0x11:
                out.append((0x11, _DHH.pack(sample.device_t or 0.0, 0, 1)))
        elif desc == 0x04:
            out.append((0x04, _F3.pack(*(a / STANDARD_GRAVITY for a in sample.accel or (0, 0, 0)))))
        elif desc == 0x05:
            out.append((0x05, _F3.pack(*(sample.gyro or (0.0, 0.0, 0.0)))))
        elif desc == 0x06:
            out.append((0x06, _F3.pack(*(m * GAUSS_PER_UT for m in sample.mag or (0, 0, 0)))))
        elif desc == 0x0A:
            out.append((0x0A, struct.pack(">4f", *sample.q)))
        elif desc == 0x0C:
            out.append((0x0C, _F3.pack(*_rpy(sample.q))))
    return encode_packet(desc_set, out)


def _rpy(q) -> tuple[float, float, float]:
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw
