"""The simulated BNO08x on its two UART interfaces: the frames it sends and how it answers the
host, written from the BNO080 datasheet and the SH-2 reference manual.

`SimulatedBno08xRvc` is the device ``imusim://bno08x-rvc`` hosts: in UART-RVC mode the chip only
streams (`encode_rvc` is its frame as a function, `frame` builds any one).

`SimulatedBno08xShtp` is the device ``imusim://bno08x-shtp`` hosts. Like the chip it starts with
every sensor off: at power-on (and after a reset command) it sends the SHTP advertisement
(channel 0), the executable's reset-complete (channel 1) and the sensor hub's unsolicited
Initialize response (channel 2), then waits for the host. It answers an advertise request with
the advertisement, a Product ID Request (0xF9) with a Product ID Response (0xF8), Set Feature
(0xFD) with a Get Feature Response (0xFC) carrying the interval it uses and then reports at that
interval (interval 0 switches one off; it offers the rotation vectors, accelerometer, gyroscope,
magnetometer, linear acceleration and gravity), Get Feature Request (0xFE) with 0xFC, a UART
buffer-status query with the buffer status. Host frames may come stuffed (as CEVA's driver sends
them) or not (Adafruit's), split across writes anywhere; what it cannot read it ignores, as the
chip does. `encode_rotation_vector` is its rotation-vector frame as a function.
"""

from __future__ import annotations

import struct

from orientbridge.protocols.base import Sample
from orientbridge.protocols.bno08x.rvc import ACCEL_SCALE, ANGLE_SCALE, HEADER
from orientbridge.protocols.bno08x.shtp import (
    CH_COMMAND,
    CH_CONTROL,
    CH_EXECUTABLE,
    CH_INPUT,
    ESCAPE,
    FLAG,
    REPORT_BASE_TIMESTAMP,
    REPORT_COMMAND_RESPONSE,
    REPORT_GET_FEATURE_RESPONSE,
    REPORT_LENGTHS,
    REPORT_PRODUCT_ID_REQUEST,
    REPORT_PRODUCT_ID_RESPONSE,
    REPORT_SET_FEATURE,
    ROTATION_VECTOR_REPORTS,
    UART_BUFFER_STATUS,
    UART_SHTP,
    shtp_packet,
    uart_frame,
)
from orientbridge.protocols.conversions import G, clamp_i16, quat_to_zyx
from orientbridge.protocols.simulated import SimulatedDevice

__all__ = [
    "FASTEST_US",
    "SimulatedBno08xRvc",
    "SimulatedBno08xShtp",
    "advertisement",
    "encode_rotation_vector",
    "encode_rvc",
    "encode_vector_report",
    "frame",
]

_I32 = struct.Struct("<i")
_FEATURE = struct.Struct("<BBBHIII")  # id, feature, flags, sensitivity, interval, batch, specific
REPORT_GET_FEATURE_REQUEST = 0xFE
EXEC_RESET, EXEC_ON, EXEC_SLEEP = 1, 2, 3
#: The shortest report interval (us) of each sensor the simulator offers: the maximum rates of
#: the BNO080 datasheet (rotation vectors 400 Hz, geomagnetic 90 Hz, accelerometer 500 Hz,
#: gyroscope 400 Hz, magnetometer 100 Hz, linear acceleration and gravity 400 Hz). A faster
#: request is served at this interval.
FASTEST_US = {
    0x01: 2000, 0x02: 2500, 0x03: 10000, 0x04: 2500, 0x05: 2500, 0x06: 2500, 0x08: 2500,
    0x09: 11112, 0x28: 2500, 0x29: 2500,
}  # fmt: skip
#: The Product ID the simulated hub reports: reset cause, SW version major, minor, part
#: number, build, patch (an example; the part number is the one the datasheet's RVC banner
#: prints for this firmware family).
PRODUCT_ID = (1, 3, 2, 10003608, 7, 0)
#: Seconds from a reset command to the chip's first message (its boot; not documented).
BOOT_S = 0.05
#: Free space the hub says its receive buffer has, in reply to a buffer-status query.
RX_BUFFER_FREE = 256


def _tlv(tag: int, value: bytes) -> bytes:
    return bytes((tag, len(value))) + value


def advertisement() -> bytes:
    """The cargo of the SHTP advertisement (channel 0): response 0, then tag-length-value
    records per application: SHTP (GUID 0, the transfer sizes, its version), the executable
    (GUID 1, channel 1) and the sensor hub (GUID 2, channels 2-5 and its report lengths)."""

    def app(guid: int, name: str, *records: bytes) -> bytes:
        return _tlv(1, struct.pack("<I", guid)) + _tlv(8, name.encode() + b"\0") + b"".join(records)

    def channel(number: int, name: str, wake: bool = False) -> bytes:
        return _tlv(7 if wake else 6, bytes((number,))) + _tlv(9, name.encode() + b"\0")

    lengths = b"".join(bytes((rid, n)) for rid, n in sorted(REPORT_LENGTHS.items()) if rid < 0xF0)
    return b"\0" + b"".join(
        (
            app(
                0,
                "SHTP",
                _tlv(2, struct.pack("<H", 256)),
                _tlv(3, struct.pack("<H", 1024)),
                _tlv(4, struct.pack("<H", 256)),
                _tlv(5, struct.pack("<H", 1024)),
                _tlv(0x80, b"1.0.0\0"),
                channel(CH_COMMAND, "command"),
            ),
            app(1, "executable", channel(CH_EXECUTABLE, "device")),
            app(
                2,
                "sensorhub",
                _tlv(0x80, b"1.0.1\0"),
                channel(CH_CONTROL, "control"),
                channel(CH_INPUT, "inputNormal"),
                channel(4, "inputWake", wake=True),
                channel(5, "inputGyroRv"),
                _tlv(0x81, lengths),
            ),
        )
    )


def _host_unstuff(content: bytes) -> bytes:
    """Undo the UART byte stuffing where the host stuffed (7D 5E, 7D 5D); a 7D followed by any
    other byte is taken as a raw 7D (hosts that do not stuff, as Adafruit's driver)."""
    out = bytearray()
    i = 0
    while i < len(content):
        b = content[i]
        if b == ESCAPE and i + 1 < len(content) and content[i + 1] in (0x5D, 0x5E):
            out.append(content[i + 1] ^ 0x20)
            i += 2
            continue
        out.append(b)
        i += 1
    return bytes(out)


class SimulatedBno08xShtp(SimulatedDevice):
    """A BNO08x on UART-SHTP: sensors off until the host enables them (see the module)."""

    name = "bno08x-shtp"

    def configure(self, options: dict[str, str]) -> None:
        self._rx = bytearray()
        self._seq = [0] * 6
        self.features: dict[int, int] = {}  # report id -> interval (us) in use
        self.host_packets = 0
        self.ignored = 0

    def power_on(self, now: float) -> None:
        self._boot(now)

    def encode(self, sample: Sample) -> bytes:
        return encode_rotation_vector(sample)

    # -- what the chip sends ----------------------------------------------------------------

    def _packet(self, channel: int, cargo: bytes, at: float) -> None:
        self.send(uart_frame(shtp_packet(channel, self._seq[channel], cargo)), at)
        self._seq[channel] = (self._seq[channel] + 1) & 0xFF

    def _boot(self, at: float) -> None:
        """After power-up or reset: all sensors off, then the three start-up messages."""
        for rid in list(self.features):
            self.set_stream(f"report-{rid:02x}", None, at)
        self.features.clear()
        self._packet(CH_COMMAND, advertisement(), at)
        self._packet(CH_EXECUTABLE, b"\x01", at)  # reset complete
        # the hub's unsolicited Initialize response: command 0x84 (4 | unsolicited), system
        init = bytes((REPORT_COMMAND_RESPONSE, 0, 0x84, 0, 0, 0, 1)) + bytes(9)
        self._packet(CH_CONTROL, init, at)

    def _feature_response(self, rid: int, at: float) -> None:
        interval = self.features.get(rid, 0)
        report = _FEATURE.pack(REPORT_GET_FEATURE_RESPONSE, rid, 0, 0, interval, 0, 0)
        self._packet(CH_CONTROL, report, at)

    def _set_feature(self, rid: int, interval_us: int, now: float) -> None:
        if rid not in FASTEST_US:
            interval_us = 0  # a sensor this hub does not offer stays off
        elif interval_us:
            interval_us = max(interval_us, FASTEST_US[rid])
        name = f"report-{rid:02x}"
        if interval_us:
            self.features[rid] = interval_us
            encode = self._reporter(rid)
            self.set_stream(name, 1e6 / interval_us, now, encode)
        else:
            self.features.pop(rid, None)
            self.set_stream(name, None, now)
        self._feature_response(rid, now)

    def _reporter(self, rid: int):
        if rid in ROTATION_VECTOR_REPORTS:
            return lambda sample: encode_rotation_vector(sample, rid)
        return lambda sample: encode_vector_report(sample, rid)

    # -- what the host sends ----------------------------------------------------------------

    def receive(self, data: bytes, now: float) -> None:
        self._rx += data
        while True:
            start = self._rx.find(FLAG)
            if start < 0:
                self._rx.clear()
                return
            end = self._rx.find(FLAG, start + 1)
            if end < 0:
                del self._rx[:start]
                return
            content = bytes(self._rx[start + 1 : end])
            del self._rx[:end]  # the closing flag may open the next frame
            if content:
                self._host_frame(content, now)

    def _host_frame(self, content: bytes, now: float) -> None:
        if content[0] == UART_BUFFER_STATUS:
            self.send(
                bytes((FLAG, UART_BUFFER_STATUS)) + struct.pack("<H", RX_BUFFER_FREE) + b"~", now
            )
            return
        packet = _host_unstuff(content[1:])
        if content[0] != UART_SHTP or len(packet) < 4:
            self.ignored += 1
            return
        length = (packet[0] | packet[1] << 8) & 0x7FFF
        channel, cargo = packet[2], packet[4:]
        if length != len(packet) or not cargo:
            self.ignored += 1  # the hub does not take fragments; a torn frame is dropped
            return
        self.host_packets += 1
        if channel == CH_COMMAND and cargo[0] == 0:  # advertise request
            self._packet(CH_COMMAND, advertisement(), now)
        elif channel == CH_EXECUTABLE and len(cargo) == 1 and cargo[0] == EXEC_RESET:
            self.drop_replies()
            self._boot(now + BOOT_S)
        elif channel == CH_EXECUTABLE and len(cargo) == 1 and cargo[0] in (EXEC_ON, EXEC_SLEEP):
            pass  # power states: no reply
        elif channel == CH_CONTROL:
            self._control(cargo, now)
        else:
            self.ignored += 1

    def _control(self, cargo: bytes, now: float) -> None:
        rid = cargo[0]
        if rid == REPORT_PRODUCT_ID_REQUEST:
            reset, major, minor, part, build, patch = PRODUCT_ID
            report = struct.pack(
                "<BBBBIIHH", REPORT_PRODUCT_ID_RESPONSE, reset, major, minor, part, build, patch, 0
            )
            self._packet(CH_CONTROL, report, now)
        elif rid == REPORT_SET_FEATURE and len(cargo) >= _FEATURE.size:
            _, feature, _flags, _sens, interval, _batch, _specific = _FEATURE.unpack_from(cargo)
            self._set_feature(feature, interval, now)
        elif rid == REPORT_GET_FEATURE_REQUEST and len(cargo) >= 2:
            self._feature_response(cargo[1], now)
        else:
            self.ignored += 1


def _q14(v: float) -> int:
    return max(-32768, min(32767, round(v * (1 << 14))))


def encode_rotation_vector(sample: Sample, report_id: int = 0x05, status: int = 3) -> bytes:
    """A UART frame holding a base timestamp and one rotation-vector report for ``sample``."""
    w, x, y, z = sample.q
    seq = (sample.seq or 0) & 0xFF
    report = struct.pack("<BBBB4h", report_id, seq, status & 3, 0, *map(_q14, (x, y, z, w)))
    if ROTATION_VECTOR_REPORTS[report_id][1]:
        accuracy = (sample.extra or {}).get("accuracy_rad") or 0.0
        report += struct.pack("<h", _q14(accuracy / 4))  # Q12
    cargo = bytes((REPORT_BASE_TIMESTAMP,)) + _I32.pack(0) + report
    return uart_frame(shtp_packet(CH_INPUT, seq, cargo))


#: Q points of the 3-axis reports: accelerometer m/s^2 (Q8), gyroscope rad/s (Q9),
#: magnetometer uT (Q4), linear acceleration and gravity m/s^2 (Q8).
_VECTOR_Q = {0x01: 8, 0x02: 9, 0x03: 4, 0x04: 8, 0x06: 8}


def _vector(sample: Sample, report_id: int) -> tuple[float, float, float]:
    """The 3-axis value a report holds for ``sample``, in chip axes: its accel, gyro or mag
    (zeros when absent); gravity, the world's up (g) seen from the chip, as an accelerometer at
    rest reads it; linear acceleration, the accelerometer's reading less gravity."""
    if report_id in (0x04, 0x06):
        w, x, y, z = sample.q  # chip axes to the world (z up)
        gravity = (2 * (x * z - w * y) * G, 2 * (y * z + w * x) * G, (1 - 2 * (x * x + y * y)) * G)
        if report_id == 0x06:
            return gravity
        accel = sample.accel if sample.accel is not None else gravity
        return tuple(a - g for a, g in zip(accel, gravity, strict=True))
    name = {0x01: "accel", 0x02: "gyro", 0x03: "mag"}[report_id]
    return getattr(sample, name) or (0.0, 0.0, 0.0)


def encode_vector_report(sample: Sample, report_id: int) -> bytes:
    """A UART frame holding a base timestamp and one accelerometer (0x01), gyroscope (0x02),
    magnetometer (0x03), linear acceleration (0x04) or gravity (0x06) report for ``sample``."""
    q = _VECTOR_Q[report_id]
    vector = _vector(sample, report_id)
    seq = (sample.seq or 0) & 0xFF
    values = (max(-32768, min(32767, round(v * (1 << q)))) for v in vector)
    report = struct.pack("<BBBB3h", report_id, seq, 3, 0, *values)
    cargo = bytes((REPORT_BASE_TIMESTAMP,)) + _I32.pack(0) + report
    return uart_frame(shtp_packet(CH_INPUT, seq, cargo))


# -- UART-RVC ----------------------------------------------------------------------------------

_RVC_BODY = struct.Struct("<B6h3B")


class SimulatedBno08xRvc(SimulatedDevice):
    """A BNO08x in UART-RVC mode sending one frame per sample."""

    name = "bno08x-rvc"
    #: it answers nothing (RVC has no input), so at speed=max its output may run ahead of reads
    max_ahead = None

    def encode(self, sample: Sample) -> bytes:
        return encode_rvc(sample)


def frame(index: int, yaw_cdeg: int, pitch_cdeg: int, roll_cdeg: int, accel_mg, reserved=(0, 0, 0)):
    """One 19-byte RVC frame from raw field values (angles in 0.01 deg, accel in mg)."""
    body = _RVC_BODY.pack(index & 0xFF, yaw_cdeg, pitch_cdeg, roll_cdeg, *accel_mg, *reserved)
    return HEADER + body + bytes((sum(body) & 0xFF,))


def encode_rvc(sample: Sample) -> bytes:
    """The RVC frame the sensor would send for ``sample`` (index = seq mod 256)."""
    yaw, pitch, roll = quat_to_zyx(*sample.q)
    accel = sample.accel if sample.accel is not None else (0.0, 0.0, G)
    return frame(
        sample.seq or 0,
        clamp_i16(yaw / ANGLE_SCALE),
        clamp_i16(pitch / ANGLE_SCALE),
        clamp_i16(roll / ANGLE_SCALE),
        [clamp_i16(v / ACCEL_SCALE) for v in accel],
    )
