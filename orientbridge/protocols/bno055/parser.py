"""Bosch BNO055 in UART mode: a register protocol that never streams, and the driver that polls it.

The host writes ``AA 00 reg len data`` (answered ``EE status``) and reads ``AA 01 reg len``
(answered ``BB len data`` or ``EE status``). Replies carry neither register nor checksum, so the
parser must see the requests too: the rx bytes go to `Bno055Parser.feed`, the tx bytes to
`Bno055Parser.feed_tx` (the driver calls it for what it writes; the log layer calls it for the tx
records of a recorded two-way stream when no driver runs). A read reply that covers the
quaternion registers 0x20..0x27 (int16 LE, w first, 1 = 2^14 LSB) becomes a Sample; accel, mag,
gyro, Euler, temperature and calibration registers in the same or earlier replies ride along,
scaled by the units the parser learnt from UNIT_SEL. `driver.Bno055Driver` sets the chip up (CONFIG
mode, then NDOF) and polls at a chosen rate. See ``firmware_protocols/bno055/SPEC.md``.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

from orientbridge.protocols.base import Parser, Sample

__all__ = [
    "Bno055Parser",
    "Reply",
    "Request",
    "read_request",
    "write_request",
]

START = 0xAA
WRITE, READ = 0x00, 0x01
REPLY_DATA = 0xBB
REPLY_STATUS = 0xEE
MAX_LENGTH = 128

#: Status codes of ``EE xx`` replies (datasheet, UART interface).
STATUS = {
    0x01: "WRITE_SUCCESS",
    0x02: "READ_FAIL",
    0x03: "WRITE_FAIL",
    0x04: "REGMAP_INVALID_ADDRESS",
    0x05: "REGMAP_WRITE_DISABLED",
    0x06: "WRONG_START_BYTE",
    0x07: "BUS_OVER_RUN_ERROR",
    0x08: "MAX_LENGTH_ERROR",
    0x09: "MIN_LENGTH_ERROR",
    0x0A: "RECEIVE_CHARACTER_TIMEOUT",
}
WRITE_SUCCESS = 0x01
BUS_OVER_RUN = 0x07

# Page-0 registers.
REG_CHIP_ID = 0x00
REG_PAGE_ID = 0x07
REG_ACC = 0x08
REG_MAG = 0x0E
REG_GYR = 0x14
REG_EUL = 0x1A
REG_QUA = 0x20
REG_LIA = 0x28
REG_GRV = 0x2E
REG_TEMP = 0x34
REG_CALIB_STAT = 0x35
REG_UNIT_SEL = 0x3B
REG_OPR_MODE = 0x3D
CHIP_ID = 0xA0
UNIT_SEL_RESET = 0x80  # m/s^2, dps, degrees, Celsius, Android orientation

MODES = {
    "CONFIG": 0x00,
    "ACCONLY": 0x01,
    "MAGONLY": 0x02,
    "GYROONLY": 0x03,
    "ACCMAG": 0x04,
    "ACCGYRO": 0x05,
    "MAGGYRO": 0x06,
    "AMG": 0x07,
    "IMU": 0x08,
    "COMPASS": 0x09,
    "M4G": 0x0A,
    "NDOF_FMC_OFF": 0x0B,
    "NDOF": 0x0C,
}
#: Fusion modes: the only ones whose quaternion registers hold an orientation.
FUSION_MODES = {"IMU", "COMPASS", "M4G", "NDOF_FMC_OFF", "NDOF"}
#: Datasheet mode-switching times: any mode -> CONFIG 19 ms, CONFIG -> any mode 7 ms.
TO_CONFIG_S = 0.019
FROM_CONFIG_S = 0.007
#: Power-on reset to CONFIG mode (the chip answers nothing useful before).
POWER_ON_S = 0.65

#: Optional fields the driver can read beside the quaternion, with their register spans.
FIELDS = {
    "accel": (REG_ACC, 6),
    "mag": (REG_MAG, 6),
    "gyro": (REG_GYR, 6),
    "euler": (REG_EUL, 6),
    "quaternion": (REG_QUA, 8),
    "temp": (REG_TEMP, 1),
    "calib": (REG_CALIB_STAT, 1),
}
Q14 = 1.0 / (1 << 14)
G = 9.80665


class Request(NamedTuple):
    """A host request seen on tx: ``kind`` READ or WRITE, register, length, written data."""

    kind: int
    reg: int
    length: int
    data: bytes = b""


class Reply(NamedTuple):
    """The device's answer to ``request``: ``status`` (an EE code, or None for data) and data."""

    request: Request | None
    status: int | None
    data: bytes
    t_ns: int


def read_request(reg: int, length: int) -> bytes:
    """Bytes of a register read: ``AA 01 reg len``."""
    if not 1 <= length <= MAX_LENGTH:
        raise ValueError(f"BNO055 reads 1..{MAX_LENGTH} registers, not {length}")
    return bytes((START, READ, reg, length))


def write_request(reg: int, data: bytes) -> bytes:
    """Bytes of a register write: ``AA 00 reg len data``."""
    if not 1 <= len(data) <= MAX_LENGTH:
        raise ValueError(f"BNO055 writes 1..{MAX_LENGTH} registers, not {len(data)}")
    return bytes((START, WRITE, reg, len(data))) + bytes(data)


@dataclass
class Bno055Parser(Parser):
    """Passive BNO055 UART decoder: rx through `feed`, the host's requests through `feed_tx`.

    One request is outstanding at a time (the chip handles one at a time; a new request replaces
    an unanswered one, counted in ``unanswered``). ``status_counts`` counts EE replies by name;
    ``replies`` counts all replies and ``last_reply`` is the latest (the driver watches both).
    ``max_norm_error`` refuses quaternions whose Q14 norm is further than this from 1 (the
    protocol has no checksum). Samples: ``q`` in ENU (see SPEC), accel m/s^2, gyro rad/s, mag uT,
    temp_c, ``status`` = CALIB_STAT (sys, gyr, acc, mag 2 bits each), ``extra["euler_deg"]`` =
    the chip's heading, roll, pitch in its own sign conventions.
    """

    option_help: ClassVar[dict[str, str]] = {
        "max_norm_error": (
            "refuse a quaternion whose norm is further than this from 1 (the protocol has no "
            "checksum)"
        ),
    }

    name: ClassVar[str] = "bno055"

    devices: ClassVar[str] = "Bosch BNO055 in UART mode (polled)"
    frame: ClassVar[str] = "ENU"
    body: ClassVar[str] = "FLU"
    default_baud: ClassVar[int] = 115200
    baud_rates: ClassVar[tuple[int, ...]] = (115200,)

    max_norm_error: float = 0.05

    replies: int = field(default=0, init=False)
    unanswered: int = field(default=0, init=False)
    unsolicited: int = field(default=0, init=False)
    tx_skipped_bytes: int = field(default=0, init=False)
    last_reply: Reply | None = field(default=None, init=False)
    status_counts: Counter = field(default_factory=Counter, init=False, repr=False)
    unit_sel: int = field(default=UNIT_SEL_RESET, init=False)
    mode: int = field(default=MODES["CONFIG"], init=False)
    page: int = field(default=0, init=False)
    _pending: Request | None = field(default=None, init=False, repr=False)
    _txbuf: bytearray = field(default_factory=bytearray, init=False, repr=False)
    _latest: dict[str, Any] = field(default_factory=dict, init=False, repr=False)
    _in_sync: bool = field(default=False, init=False, repr=False)

    def reset(self) -> None:
        """Forget buffered bytes both ways and the outstanding request (counters are kept)."""
        super().reset()
        self._txbuf.clear()
        self._pending = None

    # -- host to device --------------------------------------------------------------------------

    def feed_tx(self, data: bytes, t_ns: int | None = None) -> None:
        """Tell the parser what the host wrote (requests are parsed, other bytes counted)."""
        buf = self._txbuf
        buf += data
        i, n = 0, len(buf)
        while i < n:
            if buf[i] != START:
                self.tx_skipped_bytes += 1
                i += 1
                continue
            if n - i < 4:
                break
            kind, reg, length = buf[i + 1], buf[i + 2], buf[i + 3]
            if kind not in (READ, WRITE) or not 1 <= length <= MAX_LENGTH:
                self.tx_skipped_bytes += 1
                i += 1
                continue
            if kind == READ:
                self._request(Request(READ, reg, length))
                i += 4
                continue
            if n - i < 4 + length:
                break
            self._request(Request(WRITE, reg, length, bytes(buf[i + 4 : i + 4 + length])))
            i += 4 + length
        del buf[:i]

    def _request(self, request: Request) -> None:
        if self._pending is not None:
            self.unanswered += 1
        self._pending = request
        if self._buf:  # a reply only follows its request: rx bytes still buffered are stale
            self._skip(len(self._buf))
            self._buf.clear()

    def expire_request(self) -> None:
        """Forget the outstanding request (its answer is not coming); counted as unanswered."""
        if self._pending is not None:
            self.unanswered += 1
            self._pending = None

    @property
    def pending(self) -> Request | None:
        """The request awaiting its reply, if any."""
        return self._pending

    # -- device to host --------------------------------------------------------------------------

    def _skip(self, n: int) -> None:
        self.stats.skipped_bytes += n
        if self._in_sync:
            self._in_sync = False
            self.stats.resyncs += 1

    def _scan(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        i, n = 0, len(buf)
        while i < n:
            head = buf[i]
            if head not in (REPLY_STATUS, REPLY_DATA):
                self._skip(1)
                i += 1
                continue
            if n - i < 2:
                return i
            second = buf[i + 1]
            if head == REPLY_STATUS:
                if second not in STATUS:
                    self.stats.checksum_errors += 1  # not a status code: not a reply
                    self._skip(1)
                    i += 1
                    continue
                self._reply(second, b"", t_ns, out)
                i += 2
                continue
            request = self._pending
            if request is not None and request.kind == READ and second != request.length:
                self.stats.checksum_errors += 1  # length differs from what was asked
                self._skip(1)
                i += 1
                continue
            if not 1 <= second <= MAX_LENGTH:
                self._skip(1)
                i += 1
                continue
            if n - i < 2 + second:
                return i
            self._reply(None, bytes(buf[i + 2 : i + 2 + second]), t_ns, out)
            i += 2 + second
        return i

    def _reply(self, status: int | None, data: bytes, t_ns: int, out: list[Sample]) -> None:
        request = self._pending
        self._pending = None
        if self._txbuf:  # the chip answered: a partial request on tx was never one
            self.tx_skipped_bytes += len(self._txbuf)
            self._txbuf.clear()
        self.stats.frames += 1
        self._in_sync = True
        self.replies += 1
        self.last_reply = Reply(request, status, data, t_ns)
        if status is not None:
            self.status_counts[STATUS[status]] += 1
            if status == WRITE_SUCCESS and request is not None and request.kind == WRITE:
                self._registers(request.reg, request.data, None, None)
            return
        if request is None or request.kind != READ:
            self.unsolicited += 1  # data we cannot place: no read was asked
            self.stats.unknown_frames += 1
            return
        self._registers(request.reg, data, t_ns, out)

    # -- register contents -----------------------------------------------------------------------

    def _registers(self, reg: int, data: bytes, t_ns: int | None, out: list[Sample] | None) -> None:
        """Apply a block of page-0 register values (read back, or successfully written)."""
        end = reg + len(data)

        def has(addr: int, size: int) -> bool:
            return reg <= addr and addr + size <= end

        # Configuration is learnt from acknowledged writes, and from reads that start at the
        # register itself (a block read mislabelled by a corrupted request must not switch the
        # page or the units for good).
        def learns(addr: int) -> bool:
            return has(addr, 1) and (out is None or reg == addr)

        if learns(REG_PAGE_ID):
            self.page = data[REG_PAGE_ID - reg] & 0x01
        if self.page != 0:
            return
        if learns(REG_UNIT_SEL):
            self.unit_sel = data[REG_UNIT_SEL - reg]
        if learns(REG_OPR_MODE):
            self.mode = data[REG_OPR_MODE - reg] & 0x0F
        if out is None:
            return
        latest = self._latest
        units = self.unit_sel

        def vec(addr: int, scale: float) -> tuple[float, float, float]:
            x, y, z = struct.unpack_from("<3h", data, addr - reg)
            return (x * scale, y * scale, z * scale)

        if has(REG_ACC, 6):
            latest["accel"] = vec(REG_ACC, G / 1000 if units & 0x01 else 0.01)
        if has(REG_MAG, 6):
            latest["mag"] = vec(REG_MAG, 1 / 16)
        if has(REG_GYR, 6):
            latest["gyro"] = vec(REG_GYR, 1 / 900 if units & 0x02 else math.radians(1 / 16))
        if has(REG_EUL, 6):
            scale = math.degrees(1 / 900) if units & 0x04 else 1 / 16
            latest["euler_deg"] = vec(REG_EUL, scale)  # heading, roll, pitch
        if has(REG_TEMP, 1):
            raw = struct.unpack_from("<b", data, REG_TEMP - reg)[0]
            latest["temp_c"] = (raw * 2 - 32) / 1.8 if units & 0x10 else float(raw)  # 2 F = 1 LSB
        if has(REG_CALIB_STAT, 1):
            latest["calib"] = data[REG_CALIB_STAT - reg]
        if not has(REG_QUA, 8):
            return
        w, x, y, z = struct.unpack_from("<4h", data, REG_QUA - reg)
        unit = self.unit_quaternion(w * Q14, x * Q14, y * Q14, z * Q14)
        if unit is None:
            return
        if self.max_norm_error and abs(unit[1] - 1.0) > self.max_norm_error:
            self.stats.bad_quaternions += 1
            return
        extra = {"mode": _mode_name(self.mode)}
        if "euler_deg" in latest:
            extra["euler_deg"] = latest["euler_deg"]
        out.append(
            Sample(
                self.name,
                unit[0],
                t_ns,
                q_norm=unit[1],
                frame=self.frame,
                body=self.body,
                accel=latest.get("accel"),
                gyro=latest.get("gyro"),
                mag=latest.get("mag"),
                temp_c=latest.get("temp_c"),
                status=latest.get("calib"),
                extra=extra,
            )
        )


def _mode_name(mode: int) -> str:
    return next((k for k, v in MODES.items() if v == mode), f"0x{mode:02X}")
