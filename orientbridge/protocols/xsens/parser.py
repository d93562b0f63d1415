"""Xsens MTi Xbus protocol: the streaming parser of MTData2 measurement frames (config and ack
frames are counted). The frame and item formats are in `orientbridge.protocols.xsens.wire`.

Frame: the orientation item's coordinate bits choose ENU (0x0, the default), NED (0x4) or NWU (0x8);
the quaternion rotates the sensor frame into that frame. ``device_t`` = SampleTimeFine / 10 000 s,
``seq`` = PacketCounter, ``status`` = StatusWord (bits 8-14 clipping flags), ``mag`` in the
device's normalised units (1 = the field where it was calibrated).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from orientbridge.protocols import batch
from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import DEG, matrix_to_quat, zyx_to_quat
from orientbridge.protocols.scanning import ScanningParser
from orientbridge.protocols.xsens import batch as xsens_batch
from orientbridge.protocols.xsens.wire import (
    CLIP_FLAGS,
    FRAMES,
    MASTER_BID,
    MAX_EXT_LEN,
    MESSAGE_NAMES,
    MTDATA2,
    Layout,
    compile_layout,
)

__all__ = ["XsensParser", "build_sample"]


@dataclass
class XsensParser(ScanningParser):
    """Streaming parser of Xsens Xbus / MTData2.

    ``bus_id``: the BID a frame must carry (0xFF for an MTi); None accepts any. ``messages`` counts
    the valid non-MTData2 frames by name; ``last_error`` holds the code of the last Error frame.
    """

    option_help: ClassVar[dict[str, str]] = {
        "bus_id": "the BID a frame must carry (255 for an MTi); none accepts any",
    }

    name = "xsens"
    devices = "Xsens MTi (Xbus, MTData2)"
    frame = "ENU"
    body = "FLU"
    default_baud = 115200
    baud_rates = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)

    #: the byte scan is faster than numpy for the reads a live port returns (frames are long)
    vector_min_bytes = 65536

    bus_id: int | None = MASTER_BID
    messages: dict[str, int] = field(default_factory=dict, init=False)
    last_error: int | None = field(default=None, init=False)
    _layouts: dict[int, Layout] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.bus_id is not None and not 0 <= self.bus_id <= 255:
            raise ValueError(f"bus_id is one byte on the wire: 0..255 or none, not {self.bus_id}")

    def _scan_bytes(self, buf, t_ns, out):
        n = len(buf)
        i = 0
        find = buf.find
        stats = self.stats
        bus_id = self.bus_id
        while True:
            j = find(b"\xfa", i)
            if j < 0:
                self._skip(n - i)
                return n
            if j > i:
                self._skip(j - i)
            if j + 4 > n:
                if j + 1 < n and bus_id is not None and buf[j + 1] != bus_id:
                    self._skip(1)
                    i = j + 1
                    continue
                return j
            if bus_id is not None and buf[j + 1] != bus_id:
                self._skip(1)
                i = j + 1
                continue
            length = buf[j + 3]
            start = j + 4
            if length == 0xFF:
                if j + 6 > n:
                    return j
                length = buf[j + 4] << 8 | buf[j + 5]
                start = j + 6
                if length > MAX_EXT_LEN:
                    self._skip(1)
                    i = j + 1
                    continue
            end = start + length + 1
            if end > n:
                return j
            if sum(buf[j + 1 : end]) & 0xFF:
                stats.checksum_errors += 1
                self._skip(1)
                i = j + 1
                continue
            self._in_garbage = False
            stats.frames += 1
            i = end
            mid = buf[j + 2]
            if mid == MTDATA2:
                sample = self._mtdata2(buf, start, end - 1, t_ns)
                if sample is not None:
                    out.append(sample)
            else:
                self._message(mid, buf[start : end - 1])

    def _scan_array(self, data, arr, t_ns, out):
        sel, data_start = xsens_batch.find_frames(arr, self.bus_id)
        self._account(sel)
        for start, frame_start, end in zip(
            data_start.tolist(), sel.starts.tolist(), sel.ends.tolist(), strict=True
        ):
            mid = data[frame_start + 2]
            if mid == MTDATA2:
                sample = self._mtdata2(data, start, end - 1, t_ns)
                if sample is not None:
                    out.append(sample)
            else:
                self._message(mid, data[start : end - 1])
        return sel.consumed

    def _message(self, mid: int, data) -> None:
        name = MESSAGE_NAMES.get(mid)
        if name is None:
            self.stats.unknown_frames += 1
            name = f"0x{mid:02X}"
        elif mid == 0x42 and data:
            self.last_error = data[0]
        self.messages[name] = self.messages.get(name, 0) + 1

    def _mtdata2(self, buf, start: int, end: int, t_ns: int) -> Sample | None:
        """Decode the MTData2 payload ``buf[start:end]`` (cached layout first)."""
        layout = self._layouts.get(end - start)
        fields = layout.fields(buf, start) if layout is not None else None
        if fields is None:
            data = bytes(buf[start:end])
            layout = compile_layout(data)
            if layout is None:
                self.stats.unknown_frames += 1
                return None
            if len(self._layouts) > 64:
                self._layouts.clear()
            self._layouts[end - start] = layout
            fields = layout.fields(data)
        return build_sample(self, fields, t_ns)

    @classmethod
    def decode_batch(cls, data: bytes, bus_id: int | None = MASTER_BID) -> batch.SampleBatch:
        """Decode a whole log at once; the same samples (without ``extra``) and counters as `feed`.

        Frames are found and checked vectorised; MTData2 frames sharing one output configuration
        (same length and item layout, the common case) are decoded column-wise, any others frame
        by frame with the streaming decoder.
        """
        return xsens_batch.decode(cls(bus_id=bus_id), batch.as_array(data))


#: clipping flag names by StatusWord bits 8..14
_CLIPPING = tuple(
    tuple(name for bit, name in CLIP_FLAGS.items() if bits << 8 >> bit & 1) for bits in range(128)
)
_EXTRA_KEYS = frozenset(("pressure", "free_accel", "delta_v", "delta_q"))


def build_sample(parser: XsensParser, fields: dict[str, tuple], t_ns: int) -> Sample | None:
    """The Sample of one MTData2 payload's fields; None (counted) without a usable orientation.

    Orientation from the quaternion, else the rotation matrix (sent column by column), else
    the Euler angles (roll, pitch, yaw in degrees, Z-Y'-X'').
    """
    euler = None
    get = fields.get
    e = get("euler")
    if e is not None:
        roll, pitch, yaw = e[0]
        euler = (yaw * DEG, pitch * DEG, roll * DEG)
    q = get("q")
    if q is not None:
        q_raw, bits = q
    elif "matrix" in fields:
        m, bits = fields["matrix"]
        q_raw = matrix_to_quat(((m[0], m[3], m[6]), (m[1], m[4], m[7]), (m[2], m[5], m[8])))
    elif euler is not None:
        q_raw, bits = zyx_to_quat(*euler), e[1]
    else:
        parser.stats.unknown_frames += 1
        return None
    unit = parser.unit_quaternion(*q_raw)
    if unit is None:
        return None
    world, body = FRAMES.get(bits, ("ENU", "FLU"))
    status = get("status") or get("status_byte")
    extra = None
    if status is not None or not _EXTRA_KEYS.isdisjoint(fields):
        extra = {}
        if "pressure" in fields:
            extra["pressure_pa"] = fields["pressure"][0]
        for key in ("free_accel", "delta_v", "delta_q"):
            if key in fields:
                extra[key] = fields[key][0]
        if status is not None:
            word = status[0]
            extra["clipping"] = list(_CLIPPING[word >> 8 & 0x7F])
            extra["filter_valid"] = bool(word & 0x2)
        extra = extra or None
    stf = get("stf")
    seq = get("seq")
    temp = get("temp")
    accel = get("accel")
    gyro = get("gyro")
    mag = get("mag")
    return Sample(
        parser.name,
        unit[0],
        t_ns,
        unit[1],
        world,
        body,
        stf[0] / 10000.0 if stf is not None else None,
        seq[0] if seq is not None else None,
        euler,
        "ZYX" if euler is not None else None,
        accel[0] if accel is not None else None,
        gyro[0] if gyro is not None else None,
        mag[0] if mag is not None else None,
        temp[0][0] if temp is not None else None,
        status[0] if status is not None else None,
        extra,
    )
