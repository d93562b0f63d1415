"""VectorNav VN-100 / VN-200 / VN-300: ASCII ``$VN...`` sentences and binary 0xFA output.

Both forms may be mixed in one stream (a unit streaming binary still answers ASCII commands).
Frame: attitude of the body (x forward, y right, z down: FRD) relative to local North-East-Down,
so samples carry ``frame="NED"``, ``body="FRD"``. Yaw, pitch, roll are the 3-2-1 (intrinsic ZYX)
sequence; VectorNav sends quaternions scalar LAST (x, y, z, w) and we reorder them to (w, x, y, z).
Units as sent: accel m/s^2, gyro rad/s, mag gauss, temperature deg C.
Wire details and sources: ``firmware_protocols/vectornav/SPEC.md``.
"""

from __future__ import annotations

import binascii
import math
import re
import struct
from dataclasses import dataclass, field
from typing import Any, ClassVar

from orientbridge.protocols.base import Sample, with_common_bauds
from orientbridge.protocols.checksums import xor8
from orientbridge.protocols.conversions import zyx_to_quat
from orientbridge.protocols.scanning import ScanningParser

__all__ = ["VectorNavParser", "crc16_xmodem", "encode_ascii"]

#: Longest ASCII sentence we wait for before giving up on a ``$`` (the longest VN output is ~200).
MAX_SENTENCE = 512

_DEG = math.pi / 180.0
_START = re.compile(rb"[$\xfa]")
_NOT_PRINTABLE = re.compile(rb"[^\x20-\x7e]")
_HEX = frozenset(b"0123456789abcdefABCDEF")


def crc16_xmodem(data: bytes | bytearray, crc: int = 0) -> int:
    """CRC-16/XMODEM (CCITT polynomial 0x1021, init 0, no reflection): VectorNav's 16-bit CRC."""
    return binascii.crc_hqx(data, crc)


# ----------------------------------------------------------------------------------------------
# Binary output: field sizes per (group, bit). The payload length is not sent: it follows from
# the selected fields, so a field we cannot size makes the whole frame unparseable.
# Groups: 1 common, 2 time, 3 IMU, 4 GNSS1, 5 attitude, 6 INS, 7 GNSS2. Each entry is
# (key or None, struct format); None fields are skipped as padding.
_GNSS = {
    0: (None, "8x"),  # UTC
    1: (None, "8x"),  # Tow
    2: (None, "2x"),  # Week
    3: (None, "1x"),  # NumSats
    4: (None, "1x"),  # Fix
    5: (None, "24x"),  # PosLla
    6: (None, "24x"),  # PosEcef
    7: (None, "12x"),  # VelNed
    8: (None, "12x"),  # VelEcef
    9: (None, "12x"),  # PosU
    10: (None, "4x"),  # VelU
    11: (None, "4x"),  # TimeU
    12: (None, "2x"),  # TimeInfo
    13: (None, "28x"),  # DOP
    # 14 SatInfo and 15 RawMeas have a variable length: unsupported.
}
BINARY_FIELDS: dict[int, dict[int, tuple[str | None, str]]] = {
    1: {
        0: ("time_startup", "Q"),  # ns since power-on
        1: (None, "8x"),  # TimeGps
        2: (None, "8x"),  # TimeSyncIn
        3: ("ypr", "3f"),  # deg
        4: ("quat", "4f"),  # x, y, z, w
        5: ("gyro", "3f"),  # rad/s, bias compensated
        6: (None, "24x"),  # Position LLA (3 doubles)
        7: (None, "12x"),  # Velocity NED
        8: ("accel", "3f"),  # m/s^2
        9: (None, "24x"),  # Imu: uncompensated accel + gyro
        10: ("magpres", "5f"),  # mag (gauss) x3, temp (deg C), pressure (kPa)
        11: (None, "28x"),  # DeltaTheta: dtime, dtheta x3, dvel x3
        12: ("status", "H"),  # InsStatus / VpeStatus
        13: ("sync_in_cnt", "I"),
        14: (None, "8x"),  # TimeGpsPps
    },
    2: {
        0: ("time_startup", "Q"),
        1: (None, "8x"),  # TimeGps
        2: (None, "8x"),  # GpsTow
        3: (None, "2x"),  # GpsWeek
        4: (None, "8x"),  # TimeSyncIn
        5: (None, "8x"),  # TimeGpsPps
        6: (None, "8x"),  # TimeUTC
        7: ("sync_in_cnt", "I"),
        8: (None, "4x"),  # SyncOutCnt
        9: (None, "1x"),  # TimeStatus
    },
    3: {
        0: ("imu_status", "H"),
        1: (None, "12x"),  # UncompMag
        2: (None, "12x"),  # UncompAccel
        3: (None, "12x"),  # UncompGyro
        4: ("temp", "f"),  # deg C
        5: ("pres", "f"),  # kPa
        6: (None, "16x"),  # DeltaTheta: dtime + 3
        7: (None, "12x"),  # DeltaVel
        8: ("mag", "3f"),  # gauss, compensated
        9: ("accel", "3f"),
        10: ("gyro", "3f"),
        11: (None, "2x"),  # SensSat
    },
    4: _GNSS,
    5: {
        0: ("status", "H"),  # VpeStatus
        1: ("ypr", "3f"),
        2: ("quat", "4f"),
        3: (None, "36x"),  # DCM
        4: (None, "12x"),  # MagNed
        5: (None, "12x"),  # AccelNed
        6: (None, "12x"),  # LinearAccelBody
        7: (None, "12x"),  # LinearAccelNed
        8: (None, "12x"),  # YprU
        12: (None, "12x"),  # Heave
        13: (None, "12x"),  # AttU
    },
    6: {
        0: ("status", "H"),  # InsStatus
        1: (None, "24x"),  # PosLla
        2: (None, "24x"),  # PosEcef
        3: (None, "12x"),  # VelBody
        4: (None, "12x"),  # VelNed
        5: (None, "12x"),  # VelEcef
        6: (None, "12x"),  # MagEcef
        7: (None, "12x"),  # AccelEcef
        8: (None, "12x"),  # LinearAccelEcef
        9: (None, "4x"),  # PosU
        10: (None, "4x"),  # VelU
    },
    7: _GNSS,
}


@dataclass(frozen=True, slots=True)
class _Plan:
    """How to decode the payload selected by one header: its size and where each field lands
    (index of its first value in the unpacked tuple, -1 if absent)."""

    header_len: int  # bytes after the 0xFA sync, up to the payload
    payload_len: int
    unpack: Any  # struct.Struct.unpack_from
    time_startup: int = -1
    ypr: int = -1
    quat: int = -1
    gyro: int = -1
    accel: int = -1
    mag: int = -1
    temp: int = -1
    magpres: int = -1
    status: int = -1
    imu_status: int = -1
    pres: int = -1
    sync_in_cnt: int = -1


def _plan_for(groups: list[int], words: list[list[int]], header_len: int) -> _Plan | None:
    """The decode plan of the selected (group, field-words) or None if a field has no known size."""
    fmt = ["<"]
    at: dict[str, int] = {}
    index = 0
    for group, group_words in zip(groups, words, strict=True):
        table = BINARY_FIELDS.get(group)
        if table is None:
            return None
        for w, word in enumerate(group_words):
            bits = word & 0x7FFF
            if w and bits:
                return None  # fields 16+ of a group: none is defined on these devices
            for bit in range(15):
                if not bits >> bit & 1:
                    continue
                entry = table.get(bit)
                if entry is None:
                    return None
                key, code = entry
                fmt.append(code)
                if key is not None:
                    at[key] = index
                    index += int(code[:-1] or 1)
    packer = struct.Struct("".join(fmt))
    return _Plan(header_len, packer.size, packer.unpack_from, **at)


def _parse_header(buf: bytearray, start: int, end: int) -> tuple[bytes, list, list] | int | None:
    """Read group bytes and field words after the sync at ``start``.

    Returns (header bytes, groups, words per group), None if more bytes are needed, or -1 if this
    cannot be a frame (no group selected).
    """
    i = start + 1
    groups: list[int] = []
    base = 1
    while True:
        if i >= end:
            return None
        b = buf[i]
        i += 1
        groups.extend(base + bit for bit in range(7) if b >> bit & 1)
        base += 7
        if not b & 0x80:
            break
    if not groups:
        return -1
    words: list[list[int]] = []
    for _ in groups:
        group_words = []
        while True:
            if i + 2 > end:
                return None
            word = buf[i] | buf[i + 1] << 8
            i += 2
            group_words.append(word)
            if not word & 0x8000:
                break
        words.append(group_words)
    return bytes(buf[start + 1 : i]), groups, words


# ----------------------------------------------------------------------------------------------
# ASCII sentences carrying an attitude: header -> (kind, number of numeric fields).
_ASCII_KINDS = {b"YPR": ("ypr", 3), b"QTN": ("qtn", 4), b"QMR": ("qmr", 13), b"YMR": ("ymr", 12)}
#: Read-register replies ($VNRRG,<id>,...) with the same payload as an async sentence.
_REGISTERS = {8: b"YPR", 9: b"QTN", 15: b"QMR", 27: b"YMR"}


@dataclass
class VectorNavParser(ScanningParser):
    """Parser for VectorNav ASCII and binary output (any mix, split at any byte).

    ``allow_unchecked``: accept ASCII sentences ending in the literal ``*XX`` (checksum off on
    the device). Sentences other than YPR/QTN/QMR/YMR and register reads 8/9/15/27 are counted as
    unknown frames; binary frames without an attitude field too.
    """

    option_help: ClassVar[dict[str, str]] = {
        "allow_unchecked": "accept ASCII sentences ending in *XX (checksum off on the device)",
    }

    name: ClassVar[str] = "vectornav"

    devices: ClassVar[str] = "VectorNav VN-100/200/300, ASCII and binary"
    vector_min_bytes: ClassVar[int | None] = None  # no numpy scan: regex search is fast here
    frame: ClassVar[str] = "NED"
    body: ClassVar[str] = "FRD"
    default_baud: ClassVar[int] = 115200
    baud_rates: ClassVar[tuple[int, ...]] = with_common_bauds(128000)

    allow_unchecked: bool = True
    _plans: dict[bytes, _Plan | None] = field(default_factory=dict, init=False, repr=False)

    def _scan_bytes(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        n = len(buf)
        pos = 0
        search = _START.search
        while True:
            m = search(buf, pos)
            if m is None:
                self._skip_between(buf, pos, n)
                return n
            start = m.start()
            if start > pos:
                self._skip_between(buf, pos, start)
            if buf[start] == 0x24:
                r = self._ascii(buf, start, n, t_ns, out)
            else:
                r = self._binary(buf, start, n, t_ns, out)
            if r == 0:
                return start  # incomplete: keep it for the next feed
            if r < 0:
                self._skip_between(buf, start, start + 1)
                pos = start + 1
            else:
                self._in_garbage = False
                pos = r

    def _skip_between(self, buf: bytearray, a: int, b: int) -> None:
        """Account for bytes between frames; line ends between sentences are not garbage."""
        count = b - a
        if count == 2 and buf[a] == 0x0D and buf[a + 1] == 0x0A:
            return
        region = buf[a:b]
        self._skip(count - region.count(b"\r") - region.count(b"\n"))

    # -- ASCII ----------------------------------------------------------------------------------
    def _ascii(self, buf: bytearray, start: int, n: int, t_ns: int, out: list[Sample]) -> int:
        """Decode the sentence at ``start``: end index, 0 if incomplete, -1 if not a sentence."""
        prefix = buf[start + 1 : start + 3]
        if prefix != b"VN"[: len(prefix)]:
            return -1
        m = _NOT_PRINTABLE.search(buf, start + 1, start + MAX_SENTENCE)
        if m is None:
            return 0 if n - start < MAX_SENTENCE else -1
        end = m.start()
        if buf[end] != 0x0D and buf[end] != 0x0A:
            return -1
        line = bytes(buf[start + 1 : end])
        star = line.rfind(b"*")
        if star < 5:
            return -1
        body = line[:star]
        check = line[star + 1 :]
        if len(check) == 2 and check in (b"XX", b"xx"):
            if not self.allow_unchecked:
                return -1
        elif len(check) == 2 and _HEX.issuperset(check):
            if xor8(body) != int(check, 16):
                self.stats.checksum_errors += 1
                return -1
        elif len(check) == 4 and _HEX.issuperset(check):
            if crc16_xmodem(body) != int(check, 16):
                self.stats.checksum_errors += 1
                return -1
        else:
            return -1
        self.stats.frames += 1
        self._decode_sentence(body, t_ns, out)
        return end

    def _decode_sentence(self, body: bytes, t_ns: int, out: list[Sample]) -> None:
        tokens = body.split(b",")
        head = tokens[0]
        values = tokens[1:]
        kind = None
        if head[2:] in _ASCII_KINDS and head[:2] == b"VN":
            kind = _ASCII_KINDS[head[2:]]
        elif head == b"VNRRG" and values:
            try:
                reg = _REGISTERS.get(int(values[0]))
            except ValueError:
                reg = None
            if reg is not None:
                kind = _ASCII_KINDS[reg]
                values = values[1:]
        if kind is None:
            self.stats.unknown_frames += 1
            return
        what, count = kind
        status = None
        extra = None
        try:
            nums = [float(v) for v in values[:count]]
            for token in values[count:]:
                if token[:1] == b"S":
                    status = int(token[1:], 16)
                elif token[:1] == b"T":
                    extra = {"serial_count": int(token[1:])}
                else:
                    raise ValueError(token)
        except ValueError:
            nums = []
        if len(nums) != count:
            self.stats.unknown_frames += 1
            return
        euler = accel = gyro = mag = None
        if what in ("ypr", "ymr"):
            euler = (nums[0] * _DEG, nums[1] * _DEG, nums[2] * _DEG)
            if not all(map(math.isfinite, euler)):
                self.stats.bad_quaternions += 1
                return
            w, x, y, z = zyx_to_quat(*euler)
            rest = nums[3:]
        else:
            x, y, z, w = nums[:4]
            rest = nums[4:]
        if rest:
            mag = (rest[0], rest[1], rest[2])
            accel = (rest[3], rest[4], rest[5])
            gyro = (rest[6], rest[7], rest[8])
        unit = self.unit_quaternion(w, x, y, z)
        if unit is None:
            return
        out.append(
            Sample(
                self.name,
                unit[0],
                t_ns,
                q_norm=unit[1],
                frame="NED",
                body="FRD",
                euler=euler,
                euler_seq="ZYX" if euler is not None else None,
                accel=accel,
                gyro=gyro,
                mag=mag,
                status=status,
                extra=extra,
            )
        )

    # -- binary ---------------------------------------------------------------------------------
    def _binary(self, buf: bytearray, start: int, n: int, t_ns: int, out: list[Sample]) -> int:
        """Decode the binary frame at ``start``: end index, 0 if incomplete, -1 if not a frame."""
        if start + 2 > n:
            return 0
        groups = buf[start + 1]
        plan = _MISSING
        if not groups & 0x80:
            k = _POPCOUNT[groups]
            if k == 0:
                return -1
            if start + 2 + 2 * k > n:
                return 0
            key = bytes(buf[start + 1 : start + 2 + 2 * k])
            plan = self._plans.get(key, _MISSING)
        if plan is None:
            return -1
        if plan is _MISSING or groups & 0x80:
            header = _parse_header(buf, start, n)
            if header is None:
                return 0
            if header == -1:
                return -1
            key, group_list, words = header
            if key in self._plans:
                plan = self._plans[key]
            else:
                plan = _plan_for(group_list, words, len(key))
                if len(self._plans) < 256:
                    self._plans[key] = plan
            if plan is None:
                return -1
        end = start + 1 + plan.header_len + plan.payload_len + 2
        if end > n:
            return 0
        if binascii.crc_hqx(buf[start + 1 : end], 0):
            self.stats.checksum_errors += 1
            return -1
        self.stats.frames += 1
        self._binary_sample(plan, plan.unpack(buf, start + 1 + plan.header_len), t_ns, out)
        return end

    def _binary_sample(self, plan: _Plan, v: tuple, t_ns: int, out: list[Sample]) -> None:
        euler = None
        i = plan.ypr
        if i >= 0:
            euler = (v[i] * _DEG, v[i + 1] * _DEG, v[i + 2] * _DEG)
            if not all(map(math.isfinite, euler)):
                self.stats.bad_quaternions += 1
                return
        i = plan.quat
        if i >= 0:
            unit = self.unit_quaternion(v[i + 3], v[i], v[i + 1], v[i + 2])
        elif euler is not None:
            unit = self.unit_quaternion(*zyx_to_quat(*euler))
        else:
            self.stats.unknown_frames += 1
            return
        if unit is None:
            return
        i = plan.time_startup
        device_t = v[i] * 1e-9 if i >= 0 else None
        i = plan.mag
        mag = v[i : i + 3] if i >= 0 else None
        i = plan.temp
        temp = v[i] if i >= 0 else None
        extra = None
        i = plan.magpres
        if i >= 0:
            mag = mag or v[i : i + 3]
            temp = v[i + 3] if temp is None else temp
            extra = {"pressure_kpa": v[i + 4]}
        if plan.pres >= 0:
            extra = {"pressure_kpa": v[plan.pres]}
        if plan.sync_in_cnt >= 0:
            extra = {**(extra or {}), "sync_in_count": v[plan.sync_in_cnt]}
        i = plan.status if plan.status >= 0 else plan.imu_status
        i_gyro = plan.gyro
        i_accel = plan.accel
        out.append(
            Sample(
                "vectornav",
                unit[0],
                t_ns,
                unit[1],
                "NED",
                "FRD",
                device_t,
                None,
                euler,
                "ZYX" if euler is not None else None,
                v[i_accel : i_accel + 3] if i_accel >= 0 else None,
                v[i_gyro : i_gyro + 3] if i_gyro >= 0 else None,
                mag,
                temp,
                v[i] if i >= 0 else None,
                extra,
            )
        )


_MISSING: Any = object()
_POPCOUNT = bytes(bin(i).count("1") for i in range(256))


# ----------------------------------------------------------------------------------------------
# The sentence format both ways (the device's outputs in `sim`, the host's commands).


def encode_ascii(header: str, values: list[str], checksum: str = "xor") -> bytes:
    """A ``$<header>,<values>*<check>\\r\\n`` sentence; ``checksum`` is "xor", "crc" or "none"."""
    body = ",".join([header, *values]).encode("ascii")
    if checksum == "xor":
        check = b"%02X" % xor8(body)
    elif checksum == "crc":
        check = b"%04X" % crc16_xmodem(body)
    elif checksum == "none":
        check = b"XX"
    else:
        raise ValueError(f"checksum must be 'xor', 'crc' or 'none', not {checksum!r}")
    return b"$" + body + b"*" + check + b"\r\n"
