"""MPU6050 DMP "teapot" frames of the I2Cdev MPU6050_DMP6 sketch (OUTPUT_TEAPOT), 115200 baud.

Frame (14 bytes): ``'$' 0x02 | w x y z int16 big-endian Q14 | 0x00 | count u8 | CR LF``.
There is no checksum: a frame is accepted when its fixed bytes match and its quaternion norm is
within `NORM_TOLERANCE` of 1 (the DMP sends unit quaternions; a corrupted byte almost always breaks
the norm). The text the sketch prints before the binary stream is skipped as garbage.

Frame: the DMP's 6-axis fusion has no magnetometer: z up, heading relative to power-up ("ENU" with
an arbitrary heading); body axes are the chip's x, y, z. ``seq`` is the packet count (wraps at 256).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from orientbridge.protocols import batch
from orientbridge.protocols.base import Sample
from orientbridge.protocols.scanning import ScanningParser

FRAME_LEN = 14
HEADER = b"$\x02"
TAIL = b"\r\n"
Q14 = 1.0 / 16384.0
NORM_TOLERANCE = 0.05  #: |norm - 1| accepted; Q14 truncation of a DMP quaternion stays well inside

_QUAT = struct.Struct(">4h")

__all__ = ["Mpu6050DmpParser"]


@dataclass
class Mpu6050DmpParser(ScanningParser):
    """Streaming parser of MPU6050 DMP teapot frames."""

    name = "mpu6050-dmp"
    devices = "MPU6050 DMP teapot sketch"
    frame = "ENU"
    body = "FLU"
    default_baud = 115200
    baud_rates = (38400, 57600, 115200, 230400, 250000, 460800, 500000, 921600, 1000000)

    def _scan_bytes(self, buf, t_ns, out):
        n = len(buf)
        i = 0
        find = buf.find
        unpack = _QUAT.unpack_from
        stats = self.stats
        while True:
            j = find(HEADER, i)
            if j < 0:
                keep = n - 1 if n > i and buf[n - 1] == 0x24 else n
                self._skip(keep - i)
                return keep
            if j > i:
                self._skip(j - i)
            if j + FRAME_LEN > n:
                return j
            w, x, y, z = unpack(buf, j + 2)
            if buf[j + 10] != 0 or buf[j + 12] != 0x0D or buf[j + 13] != 0x0A:
                stats.checksum_errors += 1
                self._skip(1)
                i = j + 1
                continue
            norm2 = (w * w + x * x + y * y + z * z) * (Q14 * Q14)
            if norm2 == 0.0:
                stats.frames += 1
                stats.bad_quaternions += 1
                self._in_garbage = False
                i = j + FRAME_LEN
                continue
            if abs(math.sqrt(norm2) - 1.0) > NORM_TOLERANCE:
                stats.checksum_errors += 1
                self._skip(1)
                i = j + 1
                continue
            self._in_garbage = False
            stats.frames += 1
            i = j + FRAME_LEN
            unit = self.unit_quaternion(w * Q14, x * Q14, y * Q14, z * Q14)
            out.append(
                Sample(
                    self.name,
                    unit[0],
                    t_ns,
                    q_norm=unit[1],
                    frame=self.frame,
                    body=self.body,
                    seq=buf[j + 11],
                )
            )

    @staticmethod
    def find_frames(arr: np.ndarray) -> batch.Selection:
        """The frames the streaming scan accepts in ``arr`` (vectorised)."""
        n = len(arr)
        heads = batch.pair_positions(arr, 0x24, 0x02)
        complete = heads[heads + FRAME_LEN <= n]
        block = batch.rows(arr, complete, FRAME_LEN)
        framed = (block[:, 10] == 0) & (block[:, 12] == 0x0D) & (block[:, 13] == 0x0A)
        raw = batch.field_view(block, 2, ">i2", 4).astype(np.int64)
        norm2 = (raw * raw).sum(axis=1) * (Q14 * Q14)
        zero = norm2 == 0.0
        valid = framed & (zero | (np.abs(np.sqrt(norm2) - 1.0) <= NORM_TOLERANCE))
        waiting = heads[heads + FRAME_LEN > n]
        if n and arr[n - 1] == 0x24:
            waiting = np.append(waiting, n - 1)
        return batch.select_frames(n, complete, complete + FRAME_LEN, valid, waiting)

    @staticmethod
    def _decode(arr, sel):
        block = batch.rows(arr, sel.starts, FRAME_LEN)
        q, norm, ok = batch.normalise(batch.field_view(block, 2, ">i2", 4) * Q14)
        return block[ok, 11], q, norm, ok

    def _scan_array(self, data, arr, t_ns, out):
        sel = self.find_frames(arr)
        self._account(sel)
        seq, q, norm, ok = self._decode(arr, sel)
        self.stats.bad_quaternions += int(np.count_nonzero(~ok))
        name, world, body = self.name, self.frame, self.body
        for qq, nn, count in zip(q.tolist(), norm.tolist(), seq.tolist(), strict=True):
            out.append(Sample(name, tuple(qq), t_ns, nn, world, body, None, count))
        return sel.consumed

    @classmethod
    def decode_batch(cls, data: bytes) -> batch.SampleBatch:
        """Decode a whole log at once (vectorised); the same samples and counters as `feed`."""
        arr = batch.as_array(data)
        sel = cls.find_frames(arr)
        seq, q, norm, ok = cls._decode(arr, sel)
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
            seq=seq.astype(np.int64),
            stats=sel.stats,
            **batch.chunk_fields(sel),
        )
