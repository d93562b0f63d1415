"""The simulated Xsens MTi: the MTData2 frames it sends for a sample, and its answers to the
Xbus configuration messages, written from the MT Low-Level Communication Protocol and the MTi
User Manual (sources and the choices made where they are silent: ``firmware_protocols/xsens/
SPEC.md``, "Set-up").

`SimulatedXsens` is the device ``imusim://xsens`` hosts; `encode_sample` is its factory frame as
a function.
"""

from __future__ import annotations

import math
import struct
from typing import ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import DEG, quat_to_zyx
from orientbridge.protocols.frames import to_device_frame
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.protocols.xsens.messages import (
    BAUD_CODES,
    BAUD_OF_CODE,
    DISABLE_AUTO_STORE,
    ERROR,
    EVERY_PACKET,
    GO_TO_CONFIG,
    GO_TO_MEASUREMENT,
    REQ_DID,
    REQ_FW_REV,
    REQ_PRODUCT_CODE,
    RESET,
    SET_BAUDRATE,
    SET_OPTION_FLAGS,
    SET_OUTPUT_CONFIGURATION,
    WAKE_UP,
    decode_output_configuration,
    encode_output_configuration,
    split_frames,
)
from orientbridge.protocols.xsens.wire import (
    ACCELERATION,
    EULER_ANGLES,
    FRAME_BITS,
    FRAMES,
    MAGNETIC_FIELD,
    MTDATA2,
    PACKET_COUNTER,
    QUATERNION,
    RATE_OF_TURN,
    SAMPLE_TIME_FINE,
    STATUS_WORD,
    TEMPERATURE,
    item,
    xbus_frame,
)

__all__ = ["SimulatedXsens", "encode_sample"]

#: output frequencies per series (the vendor ROS driver's parameter notes); the magnetometer
#: runs at 100 Hz at most on the 600 series
SERIES_RATES = {
    "600": (1, 2, 4, 5, 8, 10, 16, 20, 25, 40, 50, 80, 100, 200, 400),
    "1": (1, 2, 4, 5, 10, 20, 25, 50, 100),
}
_MAG_MAX = 100
#: Seconds from a message to its ack (not documented; a guess), and a Reset's reboot
REPLY_DELAY = 0.001
BOOT_S = 0.2
#: what the simulated unit tells about itself
DEVICE_ID = 0x0123ABCD
PRODUCT_CODE = b"MTi-630-SIM"
FIRMWARE_REV = bytes((1, 8, 2)) + struct.pack(">II", 37, 0x11534)
#: the items with no rate of their own
_EVERY_PACKET_KINDS = (PACKET_COUNTER, SAMPLE_TIME_FINE, STATUS_WORD)
_VECTOR_KINDS = {
    QUATERNION: 4,
    EULER_ANGLES: 3,
    ACCELERATION: 3,
    RATE_OF_TURN: 3,
    MAGNETIC_FIELD: 3,
    TEMPERATURE: 1,
}
#: the factory output (what ``encode_sample`` sends), in its order
FACTORY_KINDS = (
    PACKET_COUNTER,
    SAMPLE_TIME_FINE,
    QUATERNION,
    ACCELERATION,
    RATE_OF_TURN,
    MAGNETIC_FIELD,
    TEMPERATURE,
    STATUS_WORD,
)


def _values(kind: int, sample: Sample, world: str) -> tuple[float, ...] | None:
    """The floating values of item type ``kind`` for ``sample`` in ``world`` (None: absent)."""
    s = to_device_frame(sample, world, "FLU")
    if kind == QUATERNION:
        return tuple(s.q)
    if kind == EULER_ANGLES:
        yaw, pitch, roll = quat_to_zyx(*s.q)
        return roll / DEG, pitch / DEG, yaw / DEG
    if kind == ACCELERATION:
        return s.accel
    if kind == RATE_OF_TURN:
        return s.gyro
    if kind == MAGNETIC_FIELD:
        return s.mag
    if kind == TEMPERATURE:
        return None if sample.temp_c is None else (sample.temp_c,)
    return None


def _pack(data_id: int, values) -> bytes:
    """Values in the item's precision (bits 0-1: float32, fp12.20, fp16.32, float64)."""
    precision = data_id & 0x3
    if precision == 0:
        return struct.pack(f">{len(values)}f", *values)
    if precision == 1:
        return struct.pack(f">{len(values)}i", *(round(v * 1048576.0) for v in values))
    if precision == 3:
        return struct.pack(f">{len(values)}d", *values)
    out = b""
    for v in values:  # fp16.32: the fraction first, then the signed integer part
        whole = math.floor(v)
        out += struct.pack(">Ih", round((v - whole) * 4294967296.0) & 0xFFFFFFFF, whole)
    return out


def encode_items(sample: Sample, items) -> bytes:
    """An MTData2 frame holding ``items`` (DataIDs) for ``sample``; an item whose value the
    sample does not have is left out."""
    data = bytearray()
    for data_id in items:
        kind = data_id & 0xFFF0
        if kind == PACKET_COUNTER:
            if sample.seq is not None:
                data += item(PACKET_COUNTER, struct.pack(">H", sample.seq & 0xFFFF))
        elif kind == SAMPLE_TIME_FINE:
            if sample.device_t is not None:
                ticks = round(sample.device_t * 10000.0) & 0xFFFFFFFF
                data += item(SAMPLE_TIME_FINE, struct.pack(">I", ticks))
        elif kind == STATUS_WORD:
            if sample.status is not None:
                data += item(STATUS_WORD, struct.pack(">I", sample.status & 0xFFFFFFFF))
        elif kind in _VECTOR_KINDS:
            world = FRAMES.get(data_id & 0xC, ("ENU", "FLU"))[0]
            values = _values(kind, sample, world)
            if values is not None:
                data += item(data_id, _pack(data_id, values))
    return xbus_frame(MTDATA2, bytes(data))


def encode_sample(sample: Sample) -> bytes:
    """The factory MTData2 frame for ``sample``: counter, time, float32 quaternion, sensors,
    status (in the sample's own world frame)."""
    bits = FRAME_BITS.get(sample.frame, 0)
    kinds = [
        k | bits if k in (QUATERNION, ACCELERATION, RATE_OF_TURN, MAGNETIC_FIELD) else k
        for k in FACTORY_KINDS
    ]
    return encode_items(sample, kinds)


class SimulatedXsens(SimulatedDevice):
    """An MTi: Measurement state streaming its output configuration, Config state answering
    the configuration messages (every message acked with its id + 1, failures with Error), its
    settings in RAM and in non-volatile memory (``nvm_writes`` counts the writes)."""

    name = "xsens"
    url_options: ClassVar[dict[str, str]] = {
        "series": "600 (default: outputs up to 400 Hz) or 1 (the MTi-1 series: up to 100 Hz)",
        "firmware": "old: SetOptionFlags not implemented (Error 4)",
    }

    def configure(self, options: dict[str, str]) -> None:
        series = options.pop("series", "600")
        if series not in SERIES_RATES:
            raise ValueError(f"series={series}: use series=600 or series=1")
        self.rates = SERIES_RATES[series]
        firmware = options.pop("firmware", "")
        if firmware not in ("", "old"):
            raise ValueError(f"firmware={firmware}: use firmware=old, or leave it out")
        self.old_firmware = firmware == "old"
        self._buf = bytearray()
        self.state = "measurement"
        self._booted_at = 0.0
        hz = self.rate
        self.config = [
            (k, EVERY_PACKET if k in _EVERY_PACKET_KINDS else round(hz)) for k in FACTORY_KINDS
        ]
        self.flags = 0
        self.baud_code = BAUD_CODES[115200]
        self.nvm = {"config": list(self.config), "flags": 0, "baud": self.baud_code}
        self.nvm_writes = 0
        self._url_rate = True  # until the host configures it, stream at the URL's exact rate

    # -- what it streams ------------------------------------------------------------------
    def power_on(self, now: float) -> None:
        self.set_baud(BAUD_OF_CODE[self.baud_code], now)
        self._measure(now, first=now)

    def _stream_rate(self) -> float | None:
        rates = [f for _, f in self.config if f != EVERY_PACKET]
        if not rates:
            return None
        return self.rate if self._url_rate else float(max(rates))

    def _measure(self, now: float, first: float | None = None) -> None:
        self.state = "measurement"
        self.set_stream("data", self._stream_rate(), now, self.encode, first=first)

    def encode(self, sample: Sample) -> bytes:
        top = self._stream_rate() or 1.0
        k = sample.seq or 0
        due = [
            d
            for d, f in self.config
            if f == EVERY_PACKET or self._url_rate or k % max(1, round(top / f)) == 0
        ]
        return encode_items(sample, due)

    # -- what it answers ------------------------------------------------------------------
    def receive(self, data: bytes, now: float) -> None:
        self._buf += data
        frames = split_frames(self._buf)
        if frames:
            del self._buf[: frames[-1].end]
        elif len(self._buf) > 4096:
            del self._buf[:-2048]
        for frame in frames:
            if now >= self._booted_at:  # a rebooting unit hears nothing
                self._answer(frame.mid, frame.data, now)

    def _ack(self, mid: int, data: bytes, at: float) -> None:
        self.send(xbus_frame(mid + 1, data), at)

    def _error(self, code: int, at: float) -> None:
        self.send(xbus_frame(ERROR, bytes((code,))), at)

    def _store(self, key: str, value) -> None:
        if not self.flags & DISABLE_AUTO_STORE:
            self.nvm[key] = value
            self.nvm_writes += 1

    def _answer(self, mid: int, data: bytes, now: float) -> None:
        at = now + REPLY_DELAY
        config = self.state == "config"
        if mid == GO_TO_CONFIG:
            self.state = "config"
            self.set_stream("data", None, now)
            self._ack(mid, b"", at)
        elif mid == GO_TO_MEASUREMENT:
            self._ack(mid, b"", at)
            if config:
                self._measure(at)
        elif mid == SET_OUTPUT_CONFIGURATION and not data:
            self._ack(mid, encode_output_configuration(self.config), at)
        elif mid == SET_OUTPUT_CONFIGURATION:
            items = decode_output_configuration(data) if config else None
            if not config:
                self._error(4, at)
            elif items is None or not 0 < len(items) <= 32:
                self._error(33, at)
            else:
                self.config = [(d, self._frequency(d, f)) for d, f in items]
                self._url_rate = False
                self._store("config", list(self.config))
                self._ack(mid, encode_output_configuration(self.config), at)
        elif mid == SET_OPTION_FLAGS:
            if self.old_firmware or not config:
                self._error(4, at)
            elif len(data) != 8:
                self._error(33, at)
            else:
                set_flags, clear_flags = struct.unpack(">II", data)
                flags = (self.flags | set_flags) & ~clear_flags
                if flags != self.flags:  # the option flags are a stored setting
                    self.flags = self.nvm["flags"] = flags
                    self.nvm_writes += 1
                self._ack(mid, b"", at)
        elif mid == SET_BAUDRATE and not data:
            self._ack(mid, bytes((self.baud_code,)), at)
        elif mid == SET_BAUDRATE:
            if not config:
                self._error(4, at)
            elif len(data) != 1 or data[0] not in BAUD_OF_CODE:
                self._error(32, at)
            else:
                self.baud_code = data[0]  # taken at the next reset
                self._store("baud", data[0])
                self._ack(mid, b"", at)
        elif mid == RESET:
            self._ack(mid, b"", at)
            self._reboot(at + BOOT_S)
        elif mid == REQ_DID:
            self._ack(mid, struct.pack(">I", DEVICE_ID), at)
        elif mid == REQ_FW_REV:
            self._ack(mid, FIRMWARE_REV, at)
        elif mid == REQ_PRODUCT_CODE:
            self._ack(mid, PRODUCT_CODE, at)
        elif mid == WAKE_UP + 1:  # WakeUpAck from the host: nothing to answer
            pass
        else:
            self._error(4, at)

    def _frequency(self, data_id: int, freq: int) -> int:
        """The frequency the unit uses for an item asked at ``freq`` (the nearest of its
        series; the documents do not say which way it rounds)."""
        kind = data_id & 0xFFF0
        if kind in _EVERY_PACKET_KINDS or freq in (0, EVERY_PACKET):
            return EVERY_PACKET
        rates = [r for r in self.rates if kind != MAGNETIC_FIELD or r <= _MAG_MAX]
        return min(rates, key=lambda r: (abs(r - freq), -r))

    def _reboot(self, at: float) -> None:
        """A Reset: the settings come back from non-volatile memory, at the stored baud rate."""
        self.set_stream("data", None, at - BOOT_S)
        self._booted_at = at
        self.config = list(self.nvm["config"])
        self.flags = self.nvm["flags"]
        self.baud_code = self.nvm["baud"]
        self._url_rate = False
        self.set_baud(BAUD_OF_CODE[self.baud_code], at - BOOT_S + 2 * REPLY_DELAY)
        self.send(xbus_frame(WAKE_UP), at)
        self._measure(at)
