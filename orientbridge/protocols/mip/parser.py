"""MicroStrain / LORD / HBK MIP packets (3DM-GX3/GX4/GX5, CV5/CV7): AHRS and filter attitude.

Packet ``75 65 | descriptor set | payload length | fields | Fletcher-16`` with fields
``length | descriptor | data`` (big-endian). Samples come from the sensor (AHRS) set 0x80,
field 0x0A quaternion / 0x0C Euler, and the estimation-filter set 0x82, field 0x03 quaternion /
0x05 Euler (these carry a valid flag; invalid estimates are counted, not emitted). ``source``
picks the estimator when a stream carries both: ``auto`` (default) takes the filter from its
first valid attitude on and the sensor set's attitude before that, ``filter`` / ``sensor`` only
that set's; the other set's accel/gyro/mag still ride along. A set-0x80 packet without a used
attitude (GX5-25 style: IMU data in 0x80, attitude in 0x82) gives no sample; its accel/gyro/mag
go on the next attitude sample that lacks its own. The shared-data fields 0xD0-0xD8 of any data
set are read: ``device_t`` is the reference time 0xD5 (s since power-up) when the packet has it,
else its GPS time of week (0x12, 0x11 or 0xD3), else None; they are kept in ``extra``.
Frame: attitude of the sensor frame (x forward, y right, z down) relative to North-East-Down,
``frame="NED"``, ``body="FRD"``; quaternions are scalar first (q0 = w); Euler fields are roll,
pitch, yaw in radians of the 3-2-1 (intrinsic ZYX) sequence. Accel is sent in g by set 0x80
(converted to m/s^2), gyro in rad/s, mag in gauss. Details: ``firmware_protocols/mip/SPEC.md``.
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

__all__ = ["SHARED_FIELDS", "SOURCES", "MIPParser", "encode_packet", "fletcher16"]

SYNC = b"\x75\x65"
STANDARD_GRAVITY = 9.80665

SENSOR_SET = 0x80  # "IMU/AHRS data" on 3DM-GX3/GX4/GX5
FILTER_SET = 0x82  # estimation filter data

_F3 = struct.Struct(">3f")
_F4 = struct.Struct(">4f")
_F4H = struct.Struct(">4fH")
_F3H = struct.Struct(">3fH")
_DHH = struct.Struct(">dHH")
_HHH = struct.Struct(">HHH")
_U8 = struct.Struct(">B")
_U32 = struct.Struct(">I")
_U64 = struct.Struct(">Q")
_F64 = struct.Struct(">d")
_U64H = struct.Struct(">QH")

#: Field descriptors from here up are shared-data fields, valid in every data set.
SHARED_FIRST = 0xD0
#: Shared field -> (extra key, struct, field length incl. its 2 header bytes).
SHARED_FIELDS = {
    0xD0: ("event_source", _U8, 3),
    0xD1: ("ticks", _U32, 6),
    0xD2: ("delta_ticks", _U32, 6),
    0xD3: ("gps_timestamp", _DHH, 14),
    0xD4: ("delta_time_s", _F64, 10),
    0xD5: ("reference_time_ns", _U64, 10),
    0xD6: ("reference_delta_ns", _U64, 10),
    0xD7: ("external_time_ns", _U64H, 12),
    0xD8: ("external_delta_ns", _U64H, 12),
}
#: The estimator choices of ``source``.
SOURCES = ("auto", "filter", "sensor")
_SET_NAMES = {SENSOR_SET: "sensor", FILTER_SET: "filter"}


def fletcher16(data: bytes | bytearray) -> int:
    """MIP's 8-bit Fletcher checksum as a u16: (sum1 << 8) | sum2, both sums mod 256.

    sum1 is the byte sum and sum2 the sum of the running sums. Both come from zlib's Adler-32,
    which is computed in C: for up to 22 bytes its two halves are exactly 1 + sum1 and
    len + sum2 (no reduction mod 65521 happens yet). Longer data goes in 22-byte pieces,
    combined as sum2 = sum2_a + len_b * sum1_a + sum2_b.
    """
    return _fletcher_at(data, 0, len(data))


def _fletcher_at(buf: bytes | bytearray, start: int, stop: int) -> int:
    """`fletcher16` of ``buf[start:stop]``, slicing only the 22-byte pieces."""
    n = stop - start
    if n <= 22:
        a = adler32(buf[start:stop])
        return ((a - 1) & 0xFF) << 8 | (((a >> 16) - n) & 0xFF)
    # the first piece, then the others (a while loop: no range object per packet)
    a = adler32(buf[start : start + 22])
    s1 = (a & 0xFFFF) - 1
    s2 = (a >> 16) - 22
    off = start + 22
    while off < stop:
        size = 22 if off + 22 <= stop else stop - off
        a = adler32(buf[off : off + size])
        s2 += size * s1 + (a >> 16) - size
        s1 += (a & 0xFFFF) - 1
        off += 22
    return (s1 & 0xFF) << 8 | (s2 & 0xFF)


@dataclass
class MIPParser(ScanningParser):
    """Parser for MIP data packets; other descriptor sets (commands, replies) are counted.

    ``source``: ``auto``, ``filter`` or ``sensor`` (see the module). Counters beyond ``stats``:
    ``other_source`` (attitude fields the source policy left out), ``imu_only`` (data packets
    with sensor data and no attitude field).
    """

    name: ClassVar[str] = "mip"

    devices: ClassVar[str] = "MicroStrain 3DM-GX3/4/5, CV5/CV7 (MIP)"
    vector_min_bytes: ClassVar[int | None] = None  # no numpy scan: find() is fast here
    frame: ClassVar[str] = "NED"
    body: ClassVar[str] = "FRD"
    default_baud: ClassVar[int] = 115200
    baud_rates: ClassVar[tuple[int, ...]] = with_common_bauds()

    source: str = "auto"

    other_source: int = field(default=0, init=False)
    imu_only: int = field(default=0, init=False)
    #: (accel, gyro, mag) of the last set-0x80 packet without attitude, for the next sample.
    _sensor: tuple | None = field(default=None, init=False, repr=False)
    #: a valid filter attitude has been seen: ``auto`` takes the filter from then on
    _filter_seen: bool = field(default=False, init=False, repr=False)
    _attitude_sets: set = field(default_factory=set, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {', '.join(SOURCES)}, not {self.source!r}")

    def advice(self) -> list[str]:
        """Why a stream of good packets gave no sample, and what to enable or type instead."""
        if self.stats.samples:
            return []
        other = {FILTER_SET: "filter", SENSOR_SET: "sensor"}
        if self.other_source and self._attitude_sets:
            has = " and ".join(f"0x{s:02X} ({other[s]})" for s in sorted(self._attitude_sets))
            return [
                f"mip: the attitude in this stream is in set {has}, which --option "
                f"source={self.source} leaves out: use --option source=auto"
            ]
        if self.imu_only:
            return [
                f"mip: {self.imu_only} data packets carry IMU data but no attitude field: enable "
                "the estimation filter's attitude (set 0x82, field 0x03 quaternion or 0x05 Euler) "
                "or the sensor set's (set 0x80, field 0x0A quaternion or 0x0C Euler) in the "
                "device's message format (command 0x0C,0x0F)"
            ]
        return []

    def reset(self) -> None:
        """Forget buffered bytes and IMU data waiting for an attitude (counters are kept)."""
        super().reset()
        self._sensor = None

    def _scan_bytes(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        n = len(buf)
        pos = 0
        stats = self.stats
        while True:
            start = buf.find(SYNC, pos)
            if start < 0:
                keep = 1 if buf.endswith(b"\x75") else 0
                self._skip(n - keep - pos)
                return max(pos, n - keep)
            if start > pos:
                self._skip(start - pos)
            if start + 4 > n:
                return start
            end = start + 6 + buf[start + 3]
            if end > n:
                return start
            if _fletcher_at(buf, start, end - 2) != buf[end - 2] << 8 | buf[end - 1]:
                stats.checksum_errors += 1
                self._skip(1)
                pos = start + 1
                continue
            stats.frames += 1
            self._in_garbage = False
            self._packet(buf, start, end, t_ns, out)
            pos = end

    def _packet(self, buf: bytearray, start: int, end: int, t_ns: int, out: list[Sample]) -> None:
        desc_set = buf[start + 2]
        if desc_set != SENSOR_SET and desc_set != FILTER_SET:
            self.stats.unknown_frames += 1
            return
        quat = euler = accel = gyro = mag = gps_t = status = shared = None
        invalid = False
        i = start + 4
        stop = end - 2
        while i < stop:
            flen = buf[i]
            if flen < 2 or i + flen > stop:
                self.stats.unknown_frames += 1  # checksum fine but the fields do not add up
                return
            desc = buf[i + 1]
            d = i + 2
            if desc >= SHARED_FIRST:
                known = SHARED_FIELDS.get(desc)
                if known is not None and flen == known[2]:
                    value = known[1].unpack_from(buf, d)
                    if shared is None:
                        shared = {}
                    shared[known[0]] = value[0] if len(value) == 1 else value
            elif desc_set == SENSOR_SET:
                if desc == 0x0A and flen == 18:
                    quat = _F4.unpack_from(buf, d)
                elif desc == 0x0C and flen == 14:
                    euler = _F3.unpack_from(buf, d)
                elif desc == 0x04 and flen == 14:
                    ax, ay, az = _F3.unpack_from(buf, d)
                    g = STANDARD_GRAVITY
                    accel = (ax * g, ay * g, az * g)
                elif desc == 0x05 and flen == 14:
                    gyro = _F3.unpack_from(buf, d)
                elif desc == 0x06 and flen == 14:
                    mag = _F3.unpack_from(buf, d)
                elif desc == 0x12 and flen == 14:
                    tow, _week, flags = _DHH.unpack_from(buf, d)
                    if flags:
                        gps_t = tow
            else:
                if desc == 0x03 and flen == 20:
                    v = _F4H.unpack_from(buf, d)
                    quat = v[:4]
                    invalid |= not v[4]
                elif desc == 0x05 and flen == 16:
                    v = _F3H.unpack_from(buf, d)
                    euler = v[:3]
                    invalid |= not v[3]
                elif desc == 0x0E and flen == 16:  # 0x0D is linear accel, not a rate
                    v = _F3H.unpack_from(buf, d)
                    if v[3]:
                        gyro = v[:3]
                elif desc == 0x1C and flen == 16:
                    v = _F3H.unpack_from(buf, d)
                    if v[3]:
                        accel = v[:3]
                elif desc == 0x10 and flen == 8:
                    state, _mode, flags = _HHH.unpack_from(buf, d)
                    status = state << 16 | flags
                elif desc == 0x11 and flen == 14:
                    tow, _week, valid = _DHH.unpack_from(buf, d)
                    if valid:
                        gps_t = tow
            i += flen
        if quat is not None or euler is not None:
            self._attitude_sets.add(desc_set)
            if not self._wanted(desc_set, invalid):
                self.other_source += 1
                quat = euler = None
                if desc_set == FILTER_SET:
                    return  # the filter's rates ride along only with the filter's attitude
        if quat is None and euler is None:
            if desc_set == SENSOR_SET and (accel or gyro or mag) is not None:
                if desc_set not in self._attitude_sets:
                    self.imu_only += 1
                # IMU data for the next attitude sample: the latest of each (a GX5 may send
                # accel + gyro and mag in separate packets)
                held = self._sensor
                if held is not None:
                    accel = held[0] if accel is None else accel
                    gyro = held[1] if gyro is None else gyro
                    mag = held[2] if mag is None else mag
                self._sensor = (accel, gyro, mag)
            else:
                self.stats.unknown_frames += 1
            return
        if self._sensor is not None:
            s_accel, s_gyro, s_mag = self._sensor
            self._sensor = None
            accel = s_accel if accel is None else accel
            gyro = s_gyro if gyro is None else gyro
            mag = s_mag if mag is None else mag
        if invalid:
            self.stats.bad_quaternions += 1  # the filter says its attitude is not valid (yet)
            return
        ypr = None
        if euler is not None:
            roll, pitch, yaw = euler
            ypr = (yaw, pitch, roll)
            if not all(map(math.isfinite, ypr)):
                self.stats.bad_quaternions += 1
                return
        unit = self.unit_quaternion(*(quat if quat is not None else zyx_to_quat(*ypr)))
        if unit is None:
            return
        extra = {"set": _SET_NAMES[desc_set]}
        device_t = gps_t
        if shared is not None:
            extra.update(shared)
            ref = shared.get("reference_time_ns")
            if ref is not None:
                device_t = ref * 1e-9
            elif gps_t is None:
                gps = shared.get("gps_timestamp")
                if gps is not None and gps[2] & 1:  # bit 0: time of week valid
                    device_t = gps[0]
        out.append(
            Sample(
                "mip",
                unit[0],
                t_ns,
                unit[1],
                "NED",
                "FRD",
                device_t,
                None,
                ypr,
                "ZYX" if ypr is not None else None,
                accel,
                gyro,
                mag,
                None,
                status,
                extra,
            )
        )

    def _wanted(self, desc_set: int, invalid: bool) -> bool:
        """Does the source policy turn this set's attitude into samples?"""
        if desc_set == FILTER_SET:
            if self.source == "sensor":
                return False
            if not invalid:
                self._filter_seen = True
            return True
        return self.source == "sensor" or (self.source == "auto" and not self._filter_seen)


# ----------------------------------------------------------------------------------------------
# The packet format both ways (the device's data packets in `sim`, the host's commands).


def encode_packet(desc_set: int, fields: list[tuple[int, bytes]]) -> bytes:
    """A packet of descriptor set ``desc_set`` holding ``fields`` as (descriptor, data) pairs."""
    if any(len(data) > 253 for _, data in fields):
        raise ValueError("a MIP field holds at most 253 data bytes (its length byte counts 2 more)")
    payload = b"".join(bytes([len(data) + 2, desc]) + data for desc, data in fields)
    if len(payload) > 255:
        raise ValueError(f"MIP payload is at most 255 bytes, these fields take {len(payload)}")
    body = SYNC + bytes([desc_set, len(payload)]) + payload
    return body + fletcher16(body).to_bytes(2, "big")
