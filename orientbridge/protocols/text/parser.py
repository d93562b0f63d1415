"""Plain text quaternion lines from hobby firmware: ``w,x,y,z`` or ``t,w,x,y,z`` per line.

Fields are separated by commas, semicolons or whitespace. A line may start with ``$`` and end
with an NMEA-style ``*HH`` checksum: the XOR of every byte after the ``$`` (or from the line
start) up to the ``*``. ``#`` starts a comment. A header line naming the columns (``t,w,x,y,z``,
``time_ms qx qy qz qw`` ...) sets the column order and time unit. The quaternion is whatever the
firmware computes; by default samples say ``frame="ENU"``, ``body="FLU"`` (override with the
``world``/``body_frame`` options). ``t`` is the device clock, in seconds unless told otherwise.
Format and sources: ``firmware_protocols/text/SPEC.md``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import ClassVar

from orientbridge.protocols.base import Sample, with_common_bauds
from orientbridge.protocols.checksums import xor8
from orientbridge.protocols.frames import axes_matrix
from orientbridge.protocols.scanning import ScanningParser

__all__ = ["TextParser", "parse_columns"]

#: A line longer than this (bytes) is not a quaternion line; it is dropped as garbage.
MAX_LINE = 256

_SPLIT = re.compile(rb"[,;\s]+")
_NOT_TEXT = re.compile(rb"[^\x20-\x7e\t]")
_NOT_TEXT_OR_LF = re.compile(rb"[^\x20-\x7e\t\n]")
_LAST_NOT_TEXT = re.compile(rb"[^\x20-\x7e\t][\x20-\x7e\t]*\Z")
_HEX = frozenset(b"0123456789abcdefABCDEF")
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
_NAMES = {
    "w": ("w", "qw", "q0", "qr", "real", "quat_w", "q_w", "r"),
    "x": ("x", "qx", "q1", "i", "qi", "quat_x", "q_x"),
    "y": ("y", "qy", "q2", "j", "qj", "quat_y", "q_y"),
    "z": ("z", "qz", "q3", "k", "qk", "quat_z", "q_z"),
    "t": ("t", "time", "timestamp", "ts", "t_s", "time_s", "sec", "seconds"),
    "t_ms": ("ms", "millis", "t_ms", "time_ms", "timestamp_ms"),
    "t_us": ("us", "micros", "t_us", "time_us", "timestamp_us"),
}
_COLUMN_OF = {name: col for col, names in _NAMES.items() for name in names}


def parse_columns(header: str | bytes) -> tuple[tuple[int, int, int, int], int | None, str] | None:
    """Column indices of (w, x, y, z), of t (or None) and the time unit, from a header line.

    Returns None unless the names are exactly w, x, y, z in some order plus at most one time.
    """
    if isinstance(header, str):
        header = header.encode("ascii", "replace")
    names = [n.decode("ascii", "replace").lower() for n in _SPLIT.split(header.strip()) if n]
    cols = [_COLUMN_OF.get(n) for n in names]
    if None in cols or len(set(cols)) != len(cols):
        return None
    times = [c for c in cols if c.startswith("t")]
    if sorted(c for c in cols if not c.startswith("t")) != ["w", "x", "y", "z"] or len(times) > 1:
        return None
    index = {c: i for i, c in enumerate(cols)}
    quat = (index["w"], index["x"], index["y"], index["z"])
    if not times:
        return quat, None, "s"
    unit = {"t": "s", "t_ms": "ms", "t_us": "us"}[times[0]]
    return quat, index[times[0]], unit


@dataclass
class TextParser(ScanningParser):
    """Parser for quaternion text lines.

    Options: ``columns`` (a header such as ``"t,x,y,z,w"``; default: 4 numbers are w,x,y,z and
    5 are t,w,x,y,z, unless a header line in the stream says otherwise), ``time_unit`` ("s",
    "ms" or "us"; default: from the header's time name, else seconds), ``checksum`` ("auto":
    required once a line with a valid checksum has been seen; "required"; "optional"),
    ``world``/``body_frame`` (frame names put on the samples).
    """

    option_help: ClassVar[dict[str, str]] = {
        "columns": "column names, e.g. t,x,y,z,w (default: 4 numbers w,x,y,z; 5 are t,w,x,y,z)",
        "time_unit": "s, ms or us (default: from the header, else s)",
        "checksum": "auto, required or optional",
        "world": "world frame of the samples: ENU or NED",
        "body_frame": "body frame of the samples: FLU or FRD",
    }

    name: ClassVar[str] = "text"

    devices: ClassVar[str] = "hobby firmware printing w,x,y,z lines"
    vector_min_bytes: ClassVar[int | None] = None  # lines: split() is the fast path
    frame: ClassVar[str] = "ENU"
    body: ClassVar[str] = "FLU"
    default_baud: ClassVar[int] = 115200
    baud_rates: ClassVar[tuple[int, ...]] = with_common_bauds(250000, 500000, 1000000, 2000000)

    columns: str | None = None
    time_unit: str | None = None
    checksum: str = "auto"
    world: str = "ENU"
    body_frame: str = "FLU"
    #: The header line seen in the stream, if any (decoded text).
    header: str | None = field(default=None, init=False)
    _layout: dict = field(default_factory=dict, init=False, repr=False)
    _checked: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        axes_matrix(self.world, world=True)  # refuses a frame name that is no frame
        axes_matrix(self.body_frame, world=False)
        if self.time_unit is not None and self.time_unit not in _TIME_UNITS:
            raise ValueError(f"time_unit must be 's', 'ms' or 'us', not {self.time_unit!r}")
        if self.checksum not in ("auto", "required", "optional"):
            raise ValueError(
                f"checksum must be 'auto', 'required' or 'optional', not {self.checksum!r}"
            )
        self._checked = self.checksum == "required"
        scale = _TIME_UNITS[self.time_unit or "s"]
        self._layout = {4: ((0, 1, 2, 3), None, scale), 5: ((1, 2, 3, 4), 0, scale)}
        if self.columns is not None:
            parsed = parse_columns(self.columns)
            if parsed is None:
                raise ValueError(
                    f"columns {self.columns!r} must name w, x, y, z and at most one time column, "
                    "for example 't,w,x,y,z' or 'time_ms,qx,qy,qz,qw'"
                )
            self._set_layout(parsed)

    def _set_layout(self, parsed) -> None:
        quat, t_col, unit = parsed
        scale = _TIME_UNITS[self.time_unit or unit]
        self._layout = {len(quat) + (t_col is not None): (quat, t_col, scale)}

    def _scan_bytes(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        end = max(buf.rfind(b"\n"), buf.rfind(b"\r")) + 1
        if end:
            region = bytes(buf[:end])
            if b"\r" in region:
                region = region.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
            clean = _NOT_TEXT_OR_LF.search(region) is None  # one check for the whole read
            for line in region.split(b"\n")[:-1]:
                self._line(line, t_ns, out, clean)
        if len(buf) - end > MAX_LINE:  # no line is that long: drop the unterminated rest
            self._skip(len(buf) - end)
            return len(buf)
        return end

    def _line(self, line: bytes, t_ns: int, out: list[Sample], clean: bool = False) -> None:
        hash_at = line.find(b"#")
        if hash_at >= 0:
            line = line[:hash_at]
        line = line.strip()
        if not line:
            return
        if len(line) > MAX_LINE:
            self._skip(len(line))
            return
        if not clean and _NOT_TEXT.search(line):
            # Bytes no text line holds (noise, a baud mismatch): a sentence may start at the
            # first "$" after the last of them; anything else on this line is garbage. (A "$"
            # inside clean text is never a start: one flipped bit, "," -> "$", could then pass
            # the XOR with the rest of the line.)
            start = line.find(b"$", _LAST_NOT_TEXT.search(line).start() + 1)
            if start < 0:
                self._skip(len(line))
                return
            self._skip(start)
            line = line[start:]
        sentence = line[:1] == b"$"
        if sentence:
            line = line[1:]
        star = line.rfind(b"*")
        if star >= 0:
            check = line[star + 1 :].strip()
            payload = line[:star]
            if len(check) != 2 or not _HEX.issuperset(check):
                self.stats.unknown_frames += 1
                return
            if xor8(payload) != int(check, 16):
                self.stats.checksum_errors += 1
                return
            if self.checksum == "auto":
                self._checked = True
            line = payload
        elif self._checked or (sentence and self.checksum != "optional"):
            # checksums are on, or a "$" sentence came without its "*HH" (a cut line)
            self.stats.unknown_frames += 1
            return
        try:
            # float() ignores the spaces around a value, so "a, b" splits on commas alone
            values = [float(tok) for tok in line.split(b",")]
        except ValueError:
            values = None
        if values is None or len(values) == 1:
            try:
                values = [float(tok) for tok in _SPLIT.split(line.strip())]
            except ValueError:
                values = None
        if values is None:
            parsed = parse_columns(line)
            if parsed is not None and self.columns is None:
                self.header = line.decode("ascii")
                self._set_layout(parsed)
            else:
                self.stats.unknown_frames += 1
            return
        self.stats.frames += 1
        self._in_garbage = False
        layout = self._layout.get(len(values))
        if layout is None:
            self.stats.unknown_frames += 1
            return
        (iw, ix, iy, iz), t_col, scale = layout
        w, x, y, z = values[iw], values[ix], values[iy], values[iz]
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not (norm > 1e-9 and norm - norm == 0.0):  # zero, NaN or infinite
            self.stats.bad_quaternions += 1
            return
        device_t = None
        if t_col is not None:
            device_t = values[t_col] * scale
            if device_t - device_t != 0.0:
                device_t = None
        out.append(
            Sample(
                "text",
                (w / norm, x / norm, y / norm, z / norm),
                t_ns,
                norm,
                self.world,
                self.body_frame,
                device_t,
            )
        )
