"""Ground-station MAVLink telemetry logs (``.tlog``): split into (t_ns, frame bytes) records.

A .tlog is what QGroundControl, Mission Planner and MAVProxy write: each MAVLink frame preceded
by the host's Unix time of its arrival, a u64 big-endian count of microseconds. `iter_tlog`
yields ``(t_ns, frame)`` with ``t_ns`` Unix nanoseconds, so the log layer can replay the frames
through the ``mavlink`` parser with those times. A damaged stretch (torn write, garbage) is
skipped up to the next position where a time close to the last one is followed by a frame
start; `TlogStats` counts what was skipped.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime

from orientbridge.logs.base import RX, LogDamage, LogHeader, LogReader, Record

__all__ = ["LOG_READERS", "TlogReader", "TlogStats", "is_tlog", "iter_tlog", "read_tlog"]

_STX_V1 = 0xFE
_STX_V2 = 0xFD
_TIME_LEN = 8
#: Unix times a real log can carry (2000-01-01 .. 2100-01-01), in microseconds.
_MIN_US = 946_684_800 * 1_000_000
_MAX_US = 4_102_444_800 * 1_000_000
#: After a damaged stretch, a candidate record's time must be this close to the last good one.
_MAX_GAP_US = 24 * 3600 * 1_000_000


@dataclass
class TlogStats:
    """What `iter_tlog` found: records yielded, bytes skipped, damaged stretches, torn tail.

    ``damage`` lists each skipped stretch as (file offset, length, reason).
    """

    records: int = 0
    skipped_bytes: int = 0
    resyncs: int = 0
    truncated_tail: int = 0
    damage: list[tuple[int, int, str]] = field(default_factory=list)


def _frame_len(data: bytes, at: int) -> int | None:
    """Length of the MAVLink frame starting at ``at`` (by its header only), or None."""
    if at + 3 > len(data):
        return None
    stx = data[at]
    if stx == _STX_V1:
        return 8 + data[at + 1]
    if stx == _STX_V2:
        return 12 + data[at + 1] + (13 if data[at + 2] & 0x01 else 0)
    return None


def _time_us(data: bytes, at: int) -> int:
    return int.from_bytes(data[at : at + _TIME_LEN], "big")


def _record_at(data: bytes, at: int, last_us: int | None) -> int | None:
    """Frame length if a plausible record starts at ``at``, else None."""
    if at + _TIME_LEN + 3 > len(data):
        return None
    us = _time_us(data, at)
    if not _MIN_US <= us <= _MAX_US:
        return None
    if last_us is not None and abs(us - last_us) > _MAX_GAP_US:
        return None
    return _frame_len(data, at + _TIME_LEN)


def iter_tlog(data: bytes, stats: TlogStats | None = None) -> Iterator[tuple[int, bytes]]:
    """Yield ``(t_ns, frame)`` for each record of the .tlog bytes ``data`` (Unix ns)."""
    stats = stats if stats is not None else TlogStats()
    data = bytes(data)
    n = len(data)
    at = 0
    last_us: int | None = None
    while at < n:
        flen = _record_at(data, at, last_us)
        if flen is not None and at + _TIME_LEN + flen <= n:
            us = _time_us(data, at)
            start = at + _TIME_LEN
            yield us * 1000, data[start : start + flen]
            stats.records += 1
            last_us = us
            at = start + flen
            continue
        if flen is not None:  # a plausible record cut short by the end of the file
            stats.truncated_tail = n - at
            stats.damage.append((at, n - at, "record cut short by the end of the file"))
            return
        # Damaged: slide byte by byte to the next plausible record.
        stats.resyncs += 1
        start = at
        at += 1
        while at < n and _record_at(data, at, last_us) is None:
            at += 1
        stats.skipped_bytes += at - start
        stats.damage.append((start, at - start, "no .tlog record (time stamp + MAVLink frame)"))


def read_tlog(path: str | os.PathLike) -> tuple[list[tuple[int, bytes]], TlogStats]:
    """All records of the .tlog file at ``path`` and the stats of the split."""
    with open(path, "rb") as fh:
        data = fh.read()
    stats = TlogStats()
    return list(iter_tlog(data, stats)), stats


def is_tlog(data: bytes, records: int = 3) -> bool:
    """True if ``data`` starts with ``records`` consecutive plausible .tlog records."""
    at = 0
    last_us = None
    for _ in range(records):
        flen = _record_at(data, at, last_us)
        if flen is None:
            return False
        last_us = _time_us(data, at)
        at += _TIME_LEN + flen
        if at > len(data):
            return False
    return True


class TlogReader(LogReader):
    """The log layer's reader for ``.tlog`` files: rx records timed from the first record.

    ``header.protocol`` is ``"mavlink"``, ``header.start_wall_ns`` the first record's Unix time;
    record times are ns since then. Skipped stretches are reported in ``damage``.
    """

    timed = True

    def __init__(self, path: str | os.PathLike):
        super().__init__(path)
        with open(self.path, "rb") as fh:
            head = fh.read(_TIME_LEN)
        self.header = LogHeader(protocol="mavlink")
        if len(head) == _TIME_LEN and _MIN_US <= _time_us(head, 0) <= _MAX_US:
            start_ns = _time_us(head, 0) * 1000
            self.header.start_wall_ns = start_ns
            when = datetime.fromtimestamp(start_ns / 1e9, tz=UTC)
            self.header.start_wall = when.isoformat().replace("+00:00", "Z")

    def __iter__(self) -> Iterator[Record]:
        with open(self.path, "rb") as fh:
            data = fh.read()
        stats = TlogStats()
        self.damage = []
        self.offset = 0
        t0 = None
        for t_ns, frame in iter_tlog(data, stats):
            t0 = t_ns if t0 is None else t0
            self.offset += _TIME_LEN + len(frame)
            yield Record(t_ns - t0, RX, frame)
        self.offset = self.size
        self.damage = [LogDamage(o, n, why) for o, n, why in stats.damage]


#: Picked up by the log layer for files ending in .tlog (``orientbridge.logs.PLUGIN_MODULES``).
LOG_READERS = {".tlog": TlogReader}
