"""Redshift Labs / CH Robotics UM7 binary 'snp' packets: quaternion and Euler registers.

Every packet carries one register (4 bytes) or a batch of consecutive registers, big-endian.
The quaternion (registers 0x6D-0x6F: A=w, B=x, C=y, D=z as int16 / 29789.09091, then its time
as float32 seconds) and the Euler angles (0x70-0x74: roll, pitch, yaw as int16 / 91.02222 deg,
rates, time) each give a sample; the quaternion time becomes ``device_t``.
Frame: the UM7 estimates attitude relative to North-East-Down with aerospace body axes
(x forward, y right, z down), so samples carry ``frame="NED"``, ``body="FRD"``; the Euler angles
are the 3-2-1 (intrinsic ZYX) sequence. Processed gyro (deg/s on the wire, rad/s in the sample),
temperature and the health register are carried on the next sample.
Wire details and sources: ``firmware_protocols/um7/SPEC.md``.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import ClassVar
from zlib import adler32

from orientbridge.protocols.base import Sample, with_common_bauds
from orientbridge.protocols.conversions import zyx_to_quat
from orientbridge.protocols.scanning import ScanningParser

__all__ = ["Packet", "UM7Parser", "encode_packet", "read_request", "split_packets"]

SYNC = b"snp"
QUAT_SCALE = 29789.09091  # int16 counts per unit (2^16 / 2.2)
EULER_SCALE = 91.02222  # int16 counts per degree (2^15 / 360)
RATE_SCALE = 16.0  # Euler-rate counts per deg/s

DREG_HEALTH = 0x55
DREG_TEMPERATURE = 0x5F
DREG_GYRO_PROC_X = 0x61  # X, Y, Z float32 deg/s, then time 0x64
DREG_QUAT_AB = 0x6D
DREG_QUAT_CD = 0x6E
DREG_QUAT_TIME = 0x6F
DREG_EULER_PHI_THETA = 0x70
DREG_EULER_PSI = 0x71
DREG_EULER_TIME = 0x74
DREG_ACCEL_PROC_X = 0x65  # X, Y, Z float32 (m/s^2 per the vendor's register notes), time 0x68
DREG_MAG_PROC_X = 0x69  # X, Y, Z float32 (unit norm), time 0x6C
DREG_TEMPERATURE_TIME = 0x60

# configuration registers (flash-backed) and commands, UM7 datasheet register overview
CREG_COM_SETTINGS = 0x00  # baud code in bits 31:28 (`BAUD_CODES`)
CREG_COM_RATES1 = 0x01  # raw accel, gyro, mag rates (Hz in bits 31:24, 23:16, 15:8)
CREG_COM_RATES2 = 0x02  # temperature rate 31:24; all raw 7:0
CREG_COM_RATES3 = 0x03  # processed accel 31:24, gyro 23:16, mag 15:8
CREG_COM_RATES4 = 0x04  # all processed 7:0
CREG_COM_RATES5 = 0x05  # quaternion 31:24, Euler 23:16, position 15:8, velocity 7:0
CREG_COM_RATES6 = 0x06  # pose 31:24, health code 19:16, gyro bias 15:8
CREG_COM_RATES7 = 0x07  # NMEA-style packets (codes)
CREG_MISC_SETTINGS = 0x08
GET_FW_REVISION = 0xAA
FLASH_COMMIT = 0xAB
RESET_TO_FACTORY = 0xAC
#: error replies named by address (the ros-drivers register header; their PT is undocumented)
ERROR_ADDRESSES = {0xFD: "BAD_CHECKSUM", 0xFE: "UNKNOWN_ADDRESS", 0xFF: "INVALID_BATCH_SIZE"}
#: CREG_COM_SETTINGS baud codes 0..11
BAUD_CODES = (
    9600,
    14400,
    19200,
    38400,
    57600,
    115200,
    128000,
    153600,
    230400,
    256000,
    460800,
    921600,
)

PT_HAS_DATA = 0x80
PT_IS_BATCH = 0x40
PT_HIDDEN = 0x02
PT_COMMAND_FAILED = 0x01

_DEG = math.pi / 180.0
_QUAT_BATCH = struct.Struct(">hhhhf")  # 0x6D, 0x6E, 0x6F
_EULER_BATCH = struct.Struct(">hhh2xhhh2xf")  # 0x70 .. 0x74
_H2 = struct.Struct(">hh")
_F = struct.Struct(">f")
_I = struct.Struct(">I")


def _data_length(pt: int) -> int:
    if not pt & PT_HAS_DATA:
        return 0
    if pt & PT_IS_BATCH:
        return 4 * ((pt >> 2) & 0x0F)
    return 4


#: The registers of "no previous packet" (read only: packets get their own dicts).
_NO_REGISTERS: dict[int, bytes] = {}
_DATA_LENGTH = tuple(_data_length(pt) for pt in range(256))
_PT_QUAT_BATCH = PT_HAS_DATA | PT_IS_BATCH | (3 << 2)


@dataclass
class UM7Parser(ScanningParser):
    """Parser for UM7 packets (broadcast batches and replies to register reads).

    A quaternion needs registers 0x6D and 0x6E, an Euler sample 0x70 and 0x71, each either in one
    packet or in two consecutive ones (two single-register reads). Packets of other registers
    update the latest gyro/temperature/health or are counted as unknown frames.
    """

    name: ClassVar[str] = "um7"

    devices: ClassVar[str] = "Redshift Labs / CH Robotics UM7"
    vector_min_bytes: ClassVar[int | None] = None  # no numpy scan: find() is fast here
    frame: ClassVar[str] = "NED"
    body: ClassVar[str] = "FRD"
    default_baud: ClassVar[int] = 115200
    baud_rates: ClassVar[tuple[int, ...]] = with_common_bauds(14400, 128000, 153600, 256000)

    _prev: dict = field(default_factory=dict, init=False, repr=False)
    _gyro: tuple | None = field(default=None, init=False, repr=False)
    _temp: float | None = field(default=None, init=False, repr=False)
    _health: int | None = field(default=None, init=False, repr=False)

    def reset(self) -> None:
        """Forget buffered bytes and a register read waiting for its pair (counters are kept)."""
        super().reset()
        self._prev = _NO_REGISTERS

    def _scan_bytes(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        n = len(buf)
        pos = 0
        stats = self.stats
        find = buf.find
        append = out.append
        unpack_quat = _QUAT_BATCH.unpack_from
        sqrt = math.sqrt
        frames = 0
        # the carried register values, reloaded whenever _packet may have changed them
        gyro, temp, health = self._gyro, self._temp, self._health
        try:
            while True:
                start = find(SYNC, pos)
                if start < 0:
                    keep = 2 if buf.endswith(b"sn") else 1 if buf.endswith(b"s") else 0
                    self._skip(n - keep - pos)
                    return max(pos, n - keep)
                if start > pos:
                    self._skip(start - pos)
                if start + 5 > n:
                    return start
                pt = buf[start + 3]
                end = start + 7 + _DATA_LENGTH[pt]
                if end > n:
                    return start
                # the byte sum, via zlib's Adler-32: its low half is 1 + sum(bytes) exactly
                # while the sum stays below 65521 (a UM7 packet sums to at most 65 * 255)
                if adler32(buf[start : end - 2]) & 0xFFFF != (buf[end - 2] << 8 | buf[end - 1]) + 1:
                    stats.checksum_errors += 1
                    self._skip(1)
                    pos = start + 1
                    continue
                frames += 1
                self._in_garbage = False
                pos = end
                if pt == _PT_QUAT_BATCH and buf[start + 4] == DREG_QUAT_AB:
                    # the quaternion broadcast, inlined: it is most of a UM7 stream
                    a, b, c, d, qt = unpack_quat(buf, start + 5)
                    norm = sqrt(a * a + b * b + c * c + d * d)
                    self._prev = _NO_REGISTERS
                    if not norm:
                        stats.bad_quaternions += 1
                        continue
                    inv = 1.0 / norm
                    append(
                        Sample(
                            "um7",
                            (a * inv, b * inv, c * inv, d * inv),
                            t_ns,
                            norm / QUAT_SCALE,
                            "NED",
                            "FRD",
                            qt if qt - qt == 0.0 else None,  # NaN/inf time: none
                            None,
                            None,
                            None,
                            None,
                            gyro,
                            None,
                            temp,
                            health,
                        )
                    )
                else:
                    self._packet(buf, start, pt, end, t_ns, out)
                    gyro, temp, health = self._gyro, self._temp, self._health
        finally:
            stats.frames += frames

    def _packet(self, buf: bytearray, start: int, pt: int, end: int, t_ns: int, out) -> None:
        addr = buf[start + 4]
        count = (end - start - 7) >> 2
        if count == 0 or pt & (PT_HIDDEN | PT_COMMAND_FAILED):
            self.stats.unknown_frames += 1  # command reply, failure report or hidden register
            self._prev = _NO_REGISTERS
            return
        data = start + 5
        if addr == DREG_QUAT_AB and count == 3:  # the quaternion broadcast
            a, b, c, d, qt = _QUAT_BATCH.unpack_from(buf, data)
            self._prev = _NO_REGISTERS
            self._emit(t_ns, out, (a, b, c, d), qt, None, None)
            return
        if addr == DREG_EULER_PHI_THETA and count == 5:  # the Euler broadcast
            phi, theta, psi, _, _, _, et = _EULER_BATCH.unpack_from(buf, data)
            self._prev = _NO_REGISTERS
            self._emit(t_ns, out, None, None, (psi, theta, phi), et)
            return
        regs = {addr + i: bytes(buf[data + 4 * i : data + 4 * i + 4]) for i in range(count)}
        prev = self._prev
        self._prev = regs
        used = False
        if DREG_HEALTH in regs:
            self._health = _I.unpack(regs[DREG_HEALTH])[0]
            used = True
        if DREG_TEMPERATURE in regs:
            self._temp = _F.unpack(regs[DREG_TEMPERATURE])[0]
            used = True
        if all(r in regs for r in range(DREG_GYRO_PROC_X, DREG_GYRO_PROC_X + 3)):
            g = [_F.unpack(regs[DREG_GYRO_PROC_X + i])[0] * _DEG for i in range(3)]
            self._gyro = (g[0], g[1], g[2]) if all(map(math.isfinite, g)) else None
            used = True
        quat = euler = None
        qt = et = None
        ab = regs.get(DREG_QUAT_AB) or (prev.get(DREG_QUAT_AB) if DREG_QUAT_CD in regs else None)
        if DREG_QUAT_CD in regs and ab is not None:
            quat = _H2.unpack(ab) + _H2.unpack(regs[DREG_QUAT_CD])
            if DREG_QUAT_TIME in regs:
                qt = _F.unpack(regs[DREG_QUAT_TIME])[0]
        pt_reg = regs.get(DREG_EULER_PHI_THETA) or (
            prev.get(DREG_EULER_PHI_THETA) if DREG_EULER_PSI in regs else None
        )
        if DREG_EULER_PSI in regs and pt_reg is not None:
            phi, theta = _H2.unpack(pt_reg)
            psi = _H2.unpack(regs[DREG_EULER_PSI])[0]
            euler = (psi, theta, phi)
            if DREG_EULER_TIME in regs:
                et = _F.unpack(regs[DREG_EULER_TIME])[0]
        if quat is not None or euler is not None:
            self._emit(t_ns, out, quat, qt, euler, et)
        elif not (used or DREG_QUAT_AB in regs or DREG_EULER_PHI_THETA in regs):
            self.stats.unknown_frames += 1

    def _emit(self, t_ns, out, quat, qt, euler_counts, et) -> None:
        euler = None
        if euler_counts is not None:
            k = _DEG / EULER_SCALE
            euler = (euler_counts[0] * k, euler_counts[1] * k, euler_counts[2] * k)
        if quat is not None:
            unit = self.unit_quaternion(*quat)  # the int16 scale cancels in the normalisation
            q_norm_scale = QUAT_SCALE
        else:
            unit = self.unit_quaternion(*zyx_to_quat(*euler))
            q_norm_scale = 1.0
        if unit is None:
            return
        device_t = qt if qt is not None else et
        if device_t is not None and not math.isfinite(device_t):
            device_t = None
        out.append(
            Sample(
                self.name,
                unit[0],
                t_ns,
                q_norm=unit[1] / q_norm_scale,
                frame="NED",
                body="FRD",
                device_t=device_t,
                euler=euler,
                euler_seq="ZYX" if euler is not None else None,
                gyro=self._gyro,
                temp_c=self._temp,
                status=self._health,
            )
        )


# ----------------------------------------------------------------------------------------------
# The packet format both ways (the device's broadcasts in `sim`, the host's register reads).


def encode_packet(address: int, registers: bytes = b"", *, batch: bool | None = None) -> bytes:
    """A packet for ``registers`` (a multiple of 4 bytes) starting at ``address``.

    ``batch`` defaults to True for more than one register.
    """
    if len(registers) % 4 or len(registers) > 60:
        raise ValueError("registers must be 0 to 15 four-byte registers")
    count = len(registers) // 4
    if batch is None:
        batch = count > 1
    pt = 0
    if count:
        pt |= PT_HAS_DATA
        if batch:
            pt |= PT_IS_BATCH | (count << 2)
        elif count != 1:
            raise ValueError("a packet that is not a batch carries exactly one register")
    body = SYNC + bytes([pt, address]) + registers
    return body + (sum(body) & 0xFFFF).to_bytes(2, "big")


def read_request(address: int, count: int = 1) -> bytes:
    """The host's read of ``count`` registers from ``address`` (a batch read when more than one:
    Is Batch and the batch length set, no data)."""
    if not 1 <= count <= 15:
        raise ValueError("a read covers 1 to 15 registers")
    pt = PT_IS_BATCH | (count << 2) if count > 1 else 0
    body = SYNC + bytes([pt, address])
    return body + (sum(body) & 0xFFFF).to_bytes(2, "big")


@dataclass(frozen=True)
class Packet:
    """One checksummed packet: its type byte, first register address and data (4 bytes per
    register), and where it ends in the buffer it was found in."""

    pt: int
    address: int
    data: bytes
    end: int

    @property
    def failed(self) -> bool:
        return bool(self.pt & PT_COMMAND_FAILED)

    @property
    def count(self) -> int:
        return len(self.data) // 4

    def register(self, address: int) -> int:
        """The u32 value of register ``address`` in this packet."""
        i = 4 * (address - self.address)
        return _I.unpack_from(self.data, i)[0]


def split_packets(buf: bytes | bytearray) -> list[Packet]:
    """The packets with a valid sum in ``buf``, in order (anything else is stepped over)."""
    out = []
    pos = 0
    n = len(buf)
    while True:
        start = buf.find(SYNC, pos)
        if start < 0 or start + 5 > n:
            return out
        end = start + 7 + _DATA_LENGTH[buf[start + 3]]
        if end > n:
            return out
        if sum(buf[start : end - 2]) & 0xFFFF != (buf[end - 2] << 8 | buf[end - 1]):
            pos = start + 1
            continue
        out.append(Packet(buf[start + 3], buf[start + 4], bytes(buf[start + 5 : end - 2]), end))
        pos = end
