"""CEVA/Hillcrest BNO08x (BNO080/085/086) over SHTP: rotation vector reports to samples.

Bytes in, samples out. On UART (PS1 high, PS0 low; 3 000 000 baud) every SHTP packet travels in
a frame ``7E <protocol id> <byte-stuffed packet> 7E``; over SPI or I2C (``transport="spi"``) the
packets come bare. Each packet is a 4-byte header (length with a continuation bit, channel,
sequence) and a cargo of reports. Rotation vectors 0x05, 0x08, 0x09, 0x28, 0x29 (channels 3/4)
and the gyro-integrated rotation vector 0x2A (channel 5) become Samples; their quaternion is
sent i, j, k, real (**w last**) and converted to (w, x, y, z). The orientation is of the chip's
axes (x, y, z as printed on the package) in an East-North-Up world (game vectors: arbitrary
heading). ``device_t`` is the report's measurement time from the SH-2 time stamps, in seconds
relative to the packet's arrival. See ``firmware_protocols/bno08x-shtp/SPEC.md``.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, ClassVar

from orientbridge.protocols.base import Parser, Sample

__all__ = [
    "ROTATION_VECTOR_REPORTS",
    "Bno08xShtpParser",
    "shtp_packet",
    "uart_escape",
    "uart_frame",
    "uart_unescape",
]

FLAG = 0x7E
ESCAPE = 0x7D
UART_BUFFER_STATUS = 0x00  # UART protocol id: buffer status query/response
UART_SHTP = 0x01  # UART protocol id: an SHTP packet

CH_COMMAND, CH_EXECUTABLE, CH_CONTROL, CH_INPUT, CH_WAKE, CH_GYRO_RV = range(6)
CONTINUATION = 0x8000

REPORT_BASE_TIMESTAMP = 0xFB
REPORT_TIMESTAMP_REBASE = 0xFA
REPORT_SET_FEATURE = 0xFD
REPORT_GET_FEATURE_RESPONSE = 0xFC
REPORT_PRODUCT_ID_REQUEST = 0xF9
REPORT_PRODUCT_ID_RESPONSE = 0xF8
REPORT_COMMAND_RESPONSE = 0xF1
REPORT_GYRO_INTEGRATED_RV = 0x2A
EXEC_RESET_COMPLETE = 0x01

#: Lengths (bytes, report id included) of the reports the sensor hub sends, from the SH-2 manual.
REPORT_LENGTHS: dict[int, int] = {
    0x01: 10, 0x02: 10, 0x03: 10, 0x04: 10, 0x05: 14, 0x06: 10, 0x07: 16, 0x08: 12,
    0x09: 14, 0x0A: 8, 0x0B: 8, 0x0C: 6, 0x0D: 6, 0x0E: 6, 0x0F: 16, 0x10: 5, 0x11: 12,
    0x12: 6, 0x13: 6, 0x14: 16, 0x15: 16, 0x16: 16, 0x18: 8, 0x19: 6, 0x1A: 6, 0x1B: 8,
    0x1C: 6, 0x1E: 16, 0x1F: 6, 0x20: 6, 0x21: 6, 0x22: 6, 0x23: 6, 0x28: 14, 0x29: 12,
    0x2A: 14, 0x2B: 6, 0xEF: 2, 0xF1: 16, 0xF3: 16, 0xF5: 4, 0xF8: 16, 0xFA: 5, 0xFB: 5,
    0xFC: 17,
}  # fmt: skip

#: Rotation-vector report id -> (name, has a Q12 accuracy estimate in radians).
ROTATION_VECTOR_REPORTS: dict[int, tuple[str, bool]] = {
    0x05: ("rotation_vector", True),
    0x08: ("game_rotation_vector", False),
    0x09: ("geomagnetic_rotation_vector", True),
    0x28: ("arvr_rotation_vector", True),
    0x29: ("arvr_game_rotation_vector", False),
}
REPORT_IDS: dict[str, int] = {name: rid for rid, (name, _) in ROTATION_VECTOR_REPORTS.items()}
REPORT_IDS["gyro_integrated_rotation_vector"] = REPORT_GYRO_INTEGRATED_RV
REPORT_IDS.update(accelerometer=0x01, gyroscope=0x02, magnetometer=0x03)

Q14 = 1.0 / (1 << 14)
Q12 = 1.0 / (1 << 12)
Q10 = 1.0 / (1 << 10)
_VECTOR3 = struct.Struct("<3h")
_RV_HEADER_QUAT = struct.Struct("<4B4h")  # id, seq, status, delay, then i, j, k, real
_I16 = struct.Struct("<h")
_GIRV = struct.Struct("<7h")
_I32 = struct.Struct("<i")
#: Q points of the 3-axis reports kept beside the orientation: accel m/s^2, gyro rad/s, mag uT.
_IMU_SCALES = {0x01: ("accel", 1.0 / 256), 0x02: ("gyro", 1.0 / 512), 0x03: ("mag", 1.0 / 16)}


def uart_escape(data: bytes) -> bytes:
    """Byte-stuff ``data`` for the UART: 0x7E -> 7D 5E, 0x7D -> 7D 5D."""
    return data.replace(b"\x7d", b"\x7d\x5d").replace(b"\x7e", b"\x7d\x5e")


def uart_unescape(data: bytes) -> bytes | None:
    """Undo `uart_escape`; None if an escape is not followed by 0x5D or 0x5E."""
    if ESCAPE not in data:
        return bytes(data)
    out = bytearray()
    it = iter(data)
    for b in it:
        if b == ESCAPE:
            nxt = next(it, None)
            if nxt not in (0x5D, 0x5E):
                return None
            out.append(nxt ^ 0x20)
        else:
            out.append(b)
    return bytes(out)


def shtp_packet(channel: int, seq: int, cargo: bytes, *, continuation: bool = False) -> bytes:
    """An SHTP packet: u16 LE length (header included, bit 15 continuation), channel, seq."""
    length = 4 + len(cargo)
    if length > 0x7FFF:
        raise ValueError("SHTP packets hold at most 32763 cargo bytes")
    word = length | (CONTINUATION if continuation else 0)
    return struct.pack("<HBB", word, channel, seq & 0xFF) + bytes(cargo)


def uart_frame(packet: bytes, protocol: int = UART_SHTP) -> bytes:
    """The UART frame of an SHTP ``packet``: 7E, protocol id, stuffed packet, 7E."""
    return bytes((FLAG, protocol)) + uart_escape(packet) + bytes((FLAG,))


@dataclass
class Bno08xShtpParser(Parser):
    """Streaming SHTP parser. ``transport``: ``"uart"`` (0x7E frames) or ``"spi"`` (bare packets).

    Counters beyond ``stats``: ``resets`` (reset-complete notices), ``product_id`` (last Product
    ID response), ``features`` (report id -> interval in us from Get Feature responses),
    ``other_reports`` (by report id), ``buffer_status`` (UART buffer-status frames). Options:
    ``max_norm_error`` refuses Q14 quaternions whose norm is further than this from 1 (the UART
    has no checksum; this catches most corrupted reports), ``imu=True`` attaches the latest
    accelerometer/gyroscope/magnetometer report to each sample.
    """

    option_help: ClassVar[dict[str, str]] = {
        "transport": "uart (0x7E frames), spi or i2c (bare packets)",
        "max_norm_error": (
            "refuse a quaternion whose norm is further than this from 1 (UART has no checksum)"
        ),
        "imu": "attach the latest accelerometer, gyroscope, magnetometer report to each sample",
    }

    name: ClassVar[str] = "bno08x-shtp"
    devices: ClassVar[str] = "BNO080/085/086 over UART SHTP"
    frame: ClassVar[str] = "ENU"
    body: ClassVar[str] = "FLU"
    default_baud: ClassVar[int] = 3_000_000
    baud_rates: ClassVar[tuple[int, ...]] = (3_000_000,)
    max_packet: ClassVar[int] = 1024

    transport: str = "uart"
    max_norm_error: float = 0.05
    imu: bool = True

    resets: int = field(default=0, init=False)
    buffer_status: int = field(default=0, init=False)
    incomplete_packets: int = field(default=0, init=False)
    product_id: dict[str, Any] | None = field(default=None, init=False)
    features: dict[int, int] = field(default_factory=dict, init=False)
    other_reports: Counter = field(default_factory=Counter, init=False, repr=False)
    _pending: dict[int, tuple[bytearray, int]] = field(default_factory=dict, init=False, repr=False)
    _latest: dict[str, tuple[float, float, float]] = field(
        default_factory=dict, init=False, repr=False
    )
    _in_sync: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.transport not in ("uart", "spi", "i2c"):
            raise ValueError(f"transport must be uart, spi or i2c, not {self.transport!r}")

    def reset(self) -> None:
        """Forget buffered bytes and half-assembled packets (counters are kept)."""
        super().reset()
        self._pending.clear()

    # -- framing -------------------------------------------------------------------------------

    def _skip(self, n: int) -> None:
        if n > 0:
            self.stats.skipped_bytes += n
            if self._in_sync:
                self._in_sync = False
                self.stats.resyncs += 1

    def _scan(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        if self.transport == "uart":
            return self._scan_uart(buf, t_ns, out)
        return self._scan_bare(buf, t_ns, out)

    def _scan_uart(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        n = len(buf)
        i = 0
        limit = 2 * self.max_packet + 2  # a stuffed packet at most doubles
        while True:
            start = buf.find(FLAG, i)
            if start < 0:
                self._skip(n - i)
                return n
            self._skip(start - i)
            end = buf.find(FLAG, start + 1)
            if end < 0:
                if n - start > limit:  # no closing flag within any frame's length: lost
                    self.stats.checksum_errors += 1
                    self._skip(n - start)
                    return n
                return start
            if end > start + 1:  # two flags back to back delimit nothing
                content = bytes(buf[start + 1 : end])
                # Fast path: an unstuffed, whole input-report packet (the usual frame).
                if (
                    content[0] == UART_SHTP
                    and len(content) > 5
                    and ESCAPE not in content
                    and content[1] | content[2] << 8 == len(content) - 1
                    and content[3] in (CH_INPUT, CH_WAKE)
                    and content[3] not in self._pending
                ):
                    self.stats.frames += 1
                    self._in_sync = True
                    self._reports(content[3], content[5:], t_ns, out)
                else:
                    self._uart_frame(content, t_ns, out)
            i = end  # the closing flag may also open the next frame

    def _uart_frame(self, content: bytes, t_ns: int, out: list[Sample]) -> None:
        data = uart_unescape(content)
        if data is None or len(data) < 2:
            self.stats.checksum_errors += 1
            self._skip(len(content) + 1)  # the frame and its opening flag were garbage
            return
        if data[0] == UART_BUFFER_STATUS:
            self.buffer_status += 1
            self.stats.frames += 1
            self._in_sync = True
        elif data[0] == UART_SHTP:
            self._packet(data[1:], t_ns, out)
        else:
            self.stats.unknown_frames += 1

    def _scan_bare(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        n = len(buf)
        i = 0
        while n - i >= 4:
            length = (buf[i] | buf[i + 1] << 8) & 0x7FFF
            if length <= 4 or length > self.max_packet or buf[i + 2] > CH_GYRO_RV:
                self._skip(1)  # idle bytes, or not a header: slide one byte
                i += 1
                continue
            if n - i < length:
                return i
            self._packet(bytes(buf[i : i + length]), t_ns, out)
            i += length
        return i

    # -- SHTP packets --------------------------------------------------------------------------

    def _packet(self, pkt: bytes, t_ns: int, out: list[Sample]) -> None:
        """One SHTP transfer: a whole packet, or a fragment shorter than its header's length."""
        stats = self.stats
        if len(pkt) < 4:
            stats.checksum_errors += 1
            return
        word, channel, seq = struct.unpack_from("<HBB", pkt)
        length = word & 0x7FFF
        if length < 4 or len(pkt) > length or channel > CH_GYRO_RV:
            stats.checksum_errors += 1  # the only integrity check SHTP-over-UART offers
            self._skip(len(pkt))
            return
        stats.frames += 1
        self._in_sync = True
        cargo = bytearray(pkt[4:])
        remaining = length - len(pkt)
        pending = self._pending.pop(channel, None)
        if word & CONTINUATION:
            if pending is None or pending[1] != length - 4:
                self.incomplete_packets += 1  # a fragment without its beginning
                return
            cargo = pending[0] + cargo
        elif pending is not None:
            self.incomplete_packets += 1  # the previous packet never got its continuation
        if remaining > 0:
            self._pending[channel] = (cargo, remaining)
            return
        self._cargo(channel, bytes(cargo), seq, t_ns, out)

    def _cargo(self, channel: int, cargo: bytes, seq: int, t_ns: int, out: list[Sample]) -> None:
        if channel in (CH_INPUT, CH_WAKE, CH_CONTROL):
            self._reports(channel, cargo, t_ns, out)
        elif channel == CH_GYRO_RV:
            self._gyro_integrated(cargo, seq, t_ns, out)
        elif channel == CH_EXECUTABLE:
            if cargo[:1] == bytes((EXEC_RESET_COMPLETE,)):
                self.resets += 1
            else:
                self.other_reports[("executable", cargo[:1].hex())] += 1
        else:
            self.other_reports["advertisement"] += 1

    def _reports(self, channel: int, cargo: bytes, t_ns: int, out: list[Sample]) -> None:
        reference = 0  # 100 us ticks from the transport's reference to the reports' base
        k = 0
        n = len(cargo)
        while k < n:
            rid = cargo[k]
            size = REPORT_LENGTHS.get(rid)
            if size is None:  # unknown report: the rest of the cargo cannot be walked
                self.stats.unknown_frames += 1
                self.other_reports[rid] += 1
                return
            if k + size > n:
                self.stats.checksum_errors += 1  # cargo ends inside a report
                return
            if rid == REPORT_BASE_TIMESTAMP:
                reference = -_I32.unpack_from(cargo, k + 1)[0]
            elif rid == REPORT_TIMESTAMP_REBASE:
                reference += _I32.unpack_from(cargo, k + 1)[0]
            elif rid in ROTATION_VECTOR_REPORTS:
                sample = self._rotation_vector(cargo, k, rid, reference, channel, t_ns)
                if sample is not None:
                    out.append(sample)
            elif rid in _IMU_SCALES:
                name, scale = _IMU_SCALES[rid]
                x, y, z = _VECTOR3.unpack_from(cargo, k + 4)
                self._latest[name] = (x * scale, y * scale, z * scale)
            else:
                self._control_report(rid, cargo[k : k + size])
            k += size

    def _control_report(self, rid: int, report: bytes) -> None:
        if rid == REPORT_PRODUCT_ID_RESPONSE:
            reset_cause, major, minor, part, build, patch = struct.unpack_from("<BBBIIH", report, 1)
            self.product_id = {
                "reset_cause": reset_cause,
                "version": f"{major}.{minor}.{patch}",
                "part_number": part,
                "build": build,
            }
        elif rid == REPORT_GET_FEATURE_RESPONSE:
            self.features[report[1]] = struct.unpack_from("<I", report, 5)[0]
        self.other_reports[rid] += 1

    def _unit(self, w: float, x: float, y: float, z: float):
        unit = self.unit_quaternion(w, x, y, z)
        if unit is not None and self.max_norm_error and abs(unit[1] - 1.0) > self.max_norm_error:
            self.stats.bad_quaternions += 1
            return None
        return unit

    def _rotation_vector(
        self, cargo: bytes, k: int, rid: int, reference: int, channel: int, t_ns: int
    ) -> Sample | None:
        name, has_accuracy = ROTATION_VECTOR_REPORTS[rid]
        _, seq, status, delay_lsb, i, j, kk, real = _RV_HEADER_QUAT.unpack_from(cargo, k)
        norm = math.sqrt(real * real + i * i + j * j + kk * kk) * Q14
        if not norm > 1e-9 or (self.max_norm_error and abs(norm - 1.0) > self.max_norm_error):
            self.stats.bad_quaternions += 1  # zero, or too far from unit to be a rotation
            return None
        scale = Q14 / norm
        delay = (status & 0xFC) << 6 | delay_lsb  # 14 bits, 100 us ticks
        accuracy = status & 0x03
        extra: dict[str, Any] = {"report": name, "accuracy": accuracy, "channel": channel}
        if has_accuracy:
            extra["accuracy_rad"] = _I16.unpack_from(cargo, k + 12)[0] * Q12
        latest = self._latest if self.imu else {}
        return Sample(
            self.name,
            (real * scale, i * scale, j * scale, kk * scale),
            t_ns,
            norm,
            self.frame,
            self.body,
            (reference + delay) * 1e-4,
            seq,
            None,
            None,
            latest.get("accel"),
            latest.get("gyro"),
            latest.get("mag"),
            None,
            accuracy,
            extra,
        )

    def _gyro_integrated(self, cargo: bytes, seq: int, t_ns: int, out: list[Sample]) -> None:
        """Channel 5: bare 14-byte reports (no id, no time stamp): i, j, k, real Q14, w Q10."""
        whole = len(cargo) - len(cargo) % 14
        if whole != len(cargo):
            self.stats.checksum_errors += 1
        for k in range(0, whole, 14):
            i, j, kk, real, wx, wy, wz = _GIRV.unpack_from(cargo, k)
            unit = self._unit(real * Q14, i * Q14, j * Q14, kk * Q14)
            if unit is None:
                continue
            out.append(
                Sample(
                    self.name,
                    unit[0],
                    t_ns,
                    q_norm=unit[1],
                    frame=self.frame,
                    body=self.body,
                    seq=seq,
                    gyro=(wx * Q10, wy * Q10, wz * Q10),
                    extra={"report": "gyro_integrated_rotation_vector", "channel": CH_GYRO_RV},
                )
            )
