"""BNO08x (BNO080/085/086) UART-RVC mode: 19-byte frames streamed at 100 Hz, 115200 baud.

Frame: ``AA AA | index u8 | yaw pitch roll i16 (0.01 deg) | ax ay az i16 (mg) | 3 reserved | csum``,
little-endian; csum is the low byte of the sum of bytes 2..17 (the AA AA header excluded).
The datasheet says to apply yaw, then pitch, then roll: q = Rz(yaw) Ry(pitch) Rx(roll).

Frame: z up (gravity), heading relative to the yaw at reset ("ENU" with an arbitrary heading);
body axes as printed on the breakout. ``seq`` is the frame index (wraps at 256).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from orientbridge.protocols import batch
from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import DEG, G, zyx_to_quat
from orientbridge.protocols.scanning import ScanningParser

FRAME_LEN = 19
HEADER = b"\xaa\xaa"
ANGLE_SCALE = 0.01 * DEG  #: LSB -> rad
ACCEL_SCALE = 0.001 * G  #: mg -> m/s^2

_BODY = struct.Struct("<B6h3B")

__all__ = ["Bno08xRvcParser"]


@dataclass
class Bno08xRvcParser(ScanningParser):
    """Streaming parser of BNO08x UART-RVC frames."""

    name = "bno08x-rvc"
    devices = "BNO080/085/086 in UART-RVC mode"
    frame = "ENU"
    body = "FLU"
    default_baud = 115200
    baud_rates = (115200,)
    setup_note = (
        "in UART-RVC mode the chip only transmits (100 Hz, 115200 baud, fixed by the mode) and "
        "reads nothing from the host; for rates and reports wire it for UART-SHTP "
        "(--protocol bno08x-shtp)"
    )

    def _scan_bytes(self, buf, t_ns, out):
        n = len(buf)
        i = 0
        find = buf.find
        unpack = _BODY.unpack_from
        stats = self.stats
        while True:
            j = find(HEADER, i)
            if j < 0:
                # a lone trailing AA may start the next header
                keep = n - 1 if n > i and buf[n - 1] == 0xAA else n
                self._skip(keep - i)
                return keep
            if j > i:
                self._skip(j - i)
            if j + FRAME_LEN > n:
                return j
            if sum(buf[j + 2 : j + 18]) & 0xFF != buf[j + 18]:
                stats.checksum_errors += 1
                self._skip(1)
                i = j + 1
                continue
            self._in_garbage = False
            stats.frames += 1
            i = j + FRAME_LEN
            index, yaw, pitch, roll, ax, ay, az, mi, mr, _ = unpack(buf, j + 2)
            yaw, pitch, roll = yaw * ANGLE_SCALE, pitch * ANGLE_SCALE, roll * ANGLE_SCALE
            unit = self.unit_quaternion(*zyx_to_quat(yaw, pitch, roll))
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
                    seq=index,
                    euler=(yaw, pitch, roll),
                    euler_seq="ZYX",
                    accel=(ax * ACCEL_SCALE, ay * ACCEL_SCALE, az * ACCEL_SCALE),
                    extra={"motion_intent": mi, "motion_request": mr} if mi or mr else None,
                )
            )

    @staticmethod
    def find_frames(arr: np.ndarray) -> batch.Selection:
        """The frames the streaming scan accepts in ``arr`` (vectorised)."""
        n = len(arr)
        heads = batch.pair_positions(arr, 0xAA, 0xAA)
        complete = heads[heads + FRAME_LEN <= n]
        sums = batch.window_sums(arr, 16)  # the 16 bytes after the header
        valid = sums[complete + 2] == arr[complete + 18]
        waiting = heads[heads + FRAME_LEN > n]
        if n and arr[n - 1] == 0xAA:
            waiting = np.append(waiting, n - 1)
        return batch.select_frames(n, complete, complete + FRAME_LEN, valid, waiting)

    @staticmethod
    def _decode(arr, sel):
        block = batch.rows(arr, sel.starts, FRAME_LEN)
        ypr = batch.field_view(block, 3, "<i2", 3) * ANGLE_SCALE
        accel = batch.field_view(block, 9, "<i2", 3) * ACCEL_SCALE
        q, norm, ok = batch.normalise(batch.zyx_to_quat(ypr[:, 0], ypr[:, 1], ypr[:, 2]))
        return block[ok], ypr[ok], accel[ok], q, norm, ok

    def _scan_array(self, data, arr, t_ns, out):
        sel = self.find_frames(arr)
        self._account(sel)
        block, ypr, accel, q, norm, ok = self._decode(arr, sel)
        self.stats.bad_quaternions += int(np.count_nonzero(~ok))
        name, world, body = self.name, self.frame, self.body
        cols = zip(
            q.tolist(),
            norm.tolist(),
            block[:, 2].tolist(),
            ypr.tolist(),
            accel.tolist(),
            block[:, 15].tolist(),
            block[:, 16].tolist(),
            strict=True,
        )
        for qq, nn, seq, e, a, mi, mr in cols:
            extra = {"motion_intent": mi, "motion_request": mr} if mi or mr else None
            out.append(
                Sample(
                    name,
                    tuple(qq),
                    t_ns,
                    nn,
                    world,
                    body,
                    None,
                    seq,
                    tuple(e),
                    "ZYX",
                    tuple(a),
                    None,
                    None,
                    None,
                    None,
                    extra,
                )
            )
        return sel.consumed

    @classmethod
    def decode_batch(cls, data: bytes) -> batch.SampleBatch:
        """Decode a whole log at once (vectorised); the same samples and counters as `feed`."""
        arr = batch.as_array(data)
        sel = cls.find_frames(arr)
        block, ypr, accel, q, norm, ok = cls._decode(arr, sel)
        sel.stats.bad_quaternions = int(np.count_nonzero(~ok))
        sel.stats.samples = len(q)
        return batch.SampleBatch(
            cls.name,
            q,
            norm,
            sel.starts[ok],
            ends=sel.ends[ok],
            frame=cls.frame,
            body=cls.body,
            seq=block[:, 2].astype(np.int64),
            euler=ypr,
            euler_seq="ZYX",
            accel=accel,
            stats=sel.stats,
            **batch.chunk_fields(sel),
        )
