"""WitMotion "standard protocol" (WT901, JY901, HWT905, WT61...): 11-byte 0x55 packets.

Packet: ``55 TYPE D0..D7 SUM``; four little-endian int16 words; SUM is the low byte of the sum of
the ten bytes before it, 0x55 included. A `Sample` is emitted per quaternion (0x59) or angle (0x53)
packet and carries the latest accel (0x51), gyro (0x52), magnetometer (0x54) and time (0x50).

Frame: the device reports in ENU ("north-east-sky" in the vendor's words) with the Euler sequence
Z-Y'-X''; the body axes are those printed on the case (x forward, y left, z up on most models; the
WT901 prints x right, y forward: see firmware_protocols/witmotion/SPEC.md). ``mag`` is in raw LSB.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from orientbridge.protocols import batch
from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import DEG, G, zyx_to_quat
from orientbridge.protocols.scanning import ScanningParser

FRAME_LEN = 11
HEADER = 0x55
TIME, ACCEL, GYRO, ANGLE, MAG, QUAT = 0x50, 0x51, 0x52, 0x53, 0x54, 0x59

ACCEL_SCALE = 16.0 * G / 32768.0  #: LSB -> m/s^2 (+-16 g full scale)
GYRO_SCALE = 2000.0 * DEG / 32768.0  #: LSB -> rad/s (+-2000 deg/s)
ANGLE_SCALE = 180.0 * DEG / 32768.0  #: LSB -> rad
QUAT_SCALE = 1.0 / 32768.0
TEMP_SCALE = 0.01  #: LSB -> deg C

_WORDS = struct.Struct("<hhhh")
_KNOWN = np.zeros(256, dtype=bool)
_KNOWN[[TIME, ACCEL, GYRO, ANGLE, MAG, QUAT]] = True
_SAMPLE_KINDS = np.zeros(256, dtype=bool)
_SAMPLE_KINDS[[ANGLE, QUAT]] = True


@dataclass
class WitMotionParser(ScanningParser):
    """Streaming parser of the WitMotion 0x55 protocol (TTL/RS232/USB)."""

    name = "witmotion"

    devices = "WitMotion WT901, JY901, HWT905, WT61"
    frame = "ENU"
    body = "FLU"
    default_baud = 9600
    baud_rates = (2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)

    #: numpy's per-call cost only pays off for large reads (replay at full speed)
    vector_min_bytes = 16384

    accel: tuple[float, float, float] | None = field(default=None, init=False)
    gyro: tuple[float, float, float] | None = field(default=None, init=False)
    mag: tuple[float, float, float] | None = field(default=None, init=False)
    temp_c: float | None = field(default=None, init=False)
    device_t: float | None = field(default=None, init=False)

    def _scan_bytes(self, buf, t_ns, out):
        n = len(buf)
        i = 0
        find = buf.find
        unpack = _WORDS.unpack_from
        stats = self.stats
        sqrt, isfinite = math.sqrt, math.isfinite
        name, world, body = self.name, self.frame, self.body
        # the carried state lives in locals inside the loop and is stored back on return
        accel, gyro, mag, temp_c, device_t = (
            self.accel,
            self.gyro,
            self.mag,
            self.temp_c,
            self.device_t,
        )
        frames = 0
        try:
            while True:
                if i < n and buf[i] == 0x55:
                    j = i
                else:
                    j = find(b"\x55", i)
                    if j < 0:
                        self._skip(n - i)
                        return n
                    if j > i:
                        self._skip(j - i)
                if j + FRAME_LEN > n:
                    if j + 1 < n and not 0x50 <= buf[j + 1] <= 0x5F:
                        self._skip(1)
                        i = j + 1
                        continue
                    return j
                kind = buf[j + 1]
                if not 0x50 <= kind <= 0x5F:
                    self._skip(1)
                    i = j + 1
                    continue
                if sum(buf[j : j + 10]) & 0xFF != buf[j + 10]:
                    stats.checksum_errors += 1
                    self._skip(1)
                    i = j + 1
                    continue
                self._in_garbage = False
                frames += 1
                i = j + FRAME_LEN
                a, b, c, d = unpack(buf, j + 2)
                if kind == ACCEL:
                    accel = (a * ACCEL_SCALE, b * ACCEL_SCALE, c * ACCEL_SCALE)
                    temp_c = d * TEMP_SCALE
                elif kind == GYRO:
                    gyro = (a * GYRO_SCALE, b * GYRO_SCALE, c * GYRO_SCALE)
                elif kind == MAG:
                    mag = (float(a), float(b), float(c))
                elif kind in (QUAT, ANGLE):
                    if kind == QUAT:
                        w, x, y, z = a * QUAT_SCALE, b * QUAT_SCALE, c * QUAT_SCALE, d * QUAT_SCALE
                        euler = order = None
                    else:
                        euler = (c * ANGLE_SCALE, b * ANGLE_SCALE, a * ANGLE_SCALE)
                        w, x, y, z = zyx_to_quat(*euler)
                        order = "ZYX"
                    norm = sqrt(w * w + x * x + y * y + z * z)
                    if not (norm > 1e-9 and isfinite(norm)):
                        stats.bad_quaternions += 1
                        continue
                    q = (w / norm, x / norm, y / norm, z / norm)
                    out.append(
                        Sample(
                            name,
                            q,
                            t_ns,
                            norm,
                            world,
                            body,
                            device_t,
                            None,
                            euler,
                            order,
                            accel,
                            gyro,
                            mag,
                            temp_c,
                        )
                    )
                elif kind == TIME:
                    device_t = _time_of_day(buf, j + 2)
                else:
                    stats.unknown_frames += 1
        finally:
            stats.frames += frames
            self.accel, self.gyro, self.mag, self.temp_c = accel, gyro, mag, temp_c
            self.device_t = device_t

    def _sample(self, q, norm, t_ns, euler):
        return Sample(
            self.name,
            q,
            t_ns,
            q_norm=norm,
            frame=self.frame,
            body=self.body,
            device_t=self.device_t,
            euler=euler,
            euler_seq="ZYX" if euler is not None else None,
            accel=self.accel,
            gyro=self.gyro,
            mag=self.mag,
            temp_c=self.temp_c,
        )

    @staticmethod
    def find_frames(arr: np.ndarray) -> batch.Selection:
        """The packets the streaming scan accepts in ``arr`` (vectorised)."""
        n = len(arr)
        heads = batch.pair_positions(arr, HEADER)
        kind_ok = np.zeros(len(heads), dtype=bool)
        has_kind = heads + 1 < n
        kinds = arr[heads[has_kind] + 1]
        kind_ok[has_kind] = (kinds >= 0x50) & (kinds <= 0x5F)
        complete = heads[kind_ok & (heads + FRAME_LEN <= n)]
        valid = batch.window_sums(arr, 10)[complete] == arr[complete + 10]
        waiting = heads[(heads + FRAME_LEN > n) & (kind_ok | ~has_kind)]
        return batch.select_frames(n, complete, complete + FRAME_LEN, valid, waiting)

    @staticmethod
    def _decode(arr, sel):
        """Arrays of the samples in the selected packets, and each kind's latest packet values.

        Returns (offsets, q, norm, euler, carried, last, counts): ``carried[key]`` holds per
        sample the value of the latest packet of that kind before it (NaN where none in this
        range), ``last[key]`` the value of the last such packet (None if none).
        """
        block = batch.rows(arr, sel.starts, FRAME_LEN)
        kind = block[:, 1]
        words = block[:, 2:10].view("<i2")  # (N, 4), a view: rows are picked from it below
        unknown = int(np.count_nonzero(~_KNOWN[kind]))

        picks = np.flatnonzero(_SAMPLE_KINDS[kind])
        is_angle = kind[picks] == ANGLE
        w = words[picks].astype(np.float64)
        q_raw = w * QUAT_SCALE
        euler = np.full((len(picks), 3), np.nan)
        if is_angle.any():
            e = w[is_angle][:, 2::-1] * ANGLE_SCALE
            euler[is_angle] = e
            q_raw[is_angle] = batch.zyx_to_quat(e[:, 0], e[:, 1], e[:, 2])
        q, norm, ok = batch.normalise(q_raw)
        bad = int(np.count_nonzero(~ok))
        picks = picks[ok]

        def seconds(rows):
            t = block[rows]
            return (
                t[:, 5] * 3600.0
                + t[:, 6] * 60.0
                + t[:, 7]
                + (t[:, 8] | t[:, 9].astype(np.int64) << 8) / 1000.0
            )

        sources = {
            "device_t": (TIME, seconds),
            "accel": (ACCEL, lambda r: words[r, :3] * ACCEL_SCALE),
            "gyro": (GYRO, lambda r: words[r, :3] * GYRO_SCALE),
            "mag": (MAG, lambda r: words[r, :3].astype(np.float64)),
            "temp_c": (ACCEL, lambda r: words[r, 3] * TEMP_SCALE),
        }
        carried, last = {}, {}
        latest_rows = {}  # per packet kind: the row of the latest such packet before each sample
        rows = np.arange(len(kind))
        for key, (code, values) in sources.items():
            if code not in latest_rows:
                latest = np.maximum.accumulate(np.where(kind == code, rows, -1))
                latest_rows[code] = (latest[picks], int(latest[-1]) if len(latest) else -1)
            src, final = latest_rows[code]
            have = src >= 0
            got = values(src[have])
            col = np.full((len(picks), *got.shape[1:]), np.nan)
            col[have] = got
            carried[key] = col
            last[key] = values(np.array([final]))[0] if final >= 0 else None
        return sel.starts[picks], q, norm, euler[ok], carried, last, (unknown, bad)

    def _scan_array(self, data, arr, t_ns, out):
        sel = self.find_frames(arr)
        self._account(sel)
        _, q, norm, euler, carried, last, (unknown, bad) = self._decode(arr, sel)
        self.stats.unknown_frames += unknown
        self.stats.bad_quaternions += bad
        before = {
            "device_t": self.device_t,
            "accel": self.accel,
            "gyro": self.gyro,
            "mag": self.mag,
            "temp_c": self.temp_c,
        }
        cols = []
        for key in ("device_t", "accel", "gyro", "mag", "temp_c"):
            cols.append(_fill(carried[key].tolist(), before[key]))
        name, world, body = self.name, self.frame, self.body
        for qq, nn, e, dt, ac, gy, mg, tc in zip(
            q.tolist(), norm.tolist(), euler.tolist(), *cols, strict=True
        ):
            if e[0] != e[0]:
                e, order = None, None
            else:
                e, order = tuple(e), "ZYX"
            out.append(
                Sample(name, tuple(qq), t_ns, nn, world, body, dt, None, e, order, ac, gy, mg, tc)
            )
        for key, value in last.items():
            if value is not None:
                setattr(
                    self,
                    key,
                    tuple(value.tolist()) if isinstance(value, np.ndarray) else float(value),
                )
        return sel.consumed

    @classmethod
    def decode_batch(cls, data: bytes, carry: dict | None = None) -> batch.SampleBatch:
        """Decode a whole log at once (vectorised); the same samples and counters as `feed`.

        Each sample carries the accel/gyro/mag/time of the latest such packet before it;
        ``carry`` (the ``carry`` of the batch of the bytes before ``data``) holds those of the
        packets before ``data``, so a log decoded in chunks gives the same samples.
        """
        arr = batch.as_array(data)
        sel = cls.find_frames(arr)
        offsets, q, norm, euler, carried, last, (unknown, bad) = cls._decode(arr, sel)
        carry = dict(carry or {})
        for key, column in carried.items():
            before = carry.get(key)
            if before is not None:  # rows without a packet of that kind in ``data``
                missing = np.isnan(column if column.ndim == 1 else column[:, 0])
                column[missing] = before
            if last[key] is not None:
                carry[key] = last[key]
        sel.stats.unknown_frames = unknown
        sel.stats.bad_quaternions = bad
        sel.stats.samples = len(q)
        return batch.SampleBatch(
            cls.name,
            q,
            norm,
            offsets,
            ends=offsets + FRAME_LEN,
            frame=cls.frame,
            body=cls.body,
            euler=euler,
            euler_seq="ZYX",
            stats=sel.stats,
            **batch.chunk_fields(sel),
            carry=carry,
            **carried,
        )


def _fill(column: list, prior):
    """Rows of a carried column as Python values: tuples for vectors, None/``prior`` for NaN."""
    out = []
    for value in column:
        if isinstance(value, list):
            out.append(prior if value[0] != value[0] else tuple(value))
        else:
            out.append(prior if value != value else value)
    return out


def _time_of_day(buf, offset: int) -> float:
    """Seconds since midnight from a 0x50 time packet (YY MM DD hh mm ss, then ms u16)."""
    hh, mm, ss = buf[offset + 3], buf[offset + 4], buf[offset + 5]
    ms = buf[offset + 6] | buf[offset + 7] << 8
    return hh * 3600.0 + mm * 60.0 + ss + ms / 1000.0
