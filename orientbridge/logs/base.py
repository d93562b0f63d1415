"""What every log holds: a header and timed records of bytes in one direction.

A `Record` is one chunk of bytes as it crossed the port: ``t_ns`` is integer nanoseconds since
the log started (``None`` for raw captures, which carry no timing), ``direction`` is ``"rx"``
(device to host), ``"tx"`` (host to device) or ``"note"`` (a UTF-8 remark such as
``"port gone"``, not port traffic).
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import numpy as np

RX = "rx"
TX = "tx"
NOTE = "note"
DIRECTIONS = (RX, TX, NOTE)


class Record(NamedTuple):
    """Bytes that crossed the port: ``t_ns`` ns since the log started (None: unknown)."""

    t_ns: int | None
    direction: str
    data: bytes


KIND_CODES = {RX: 0, TX: 1, NOTE: 2}  #: direction -> the small integer of `RecordBlock.kinds`


@dataclass(slots=True)
class RecordBlock:
    """Consecutive records as arrays: what fast readers hand over instead of `Record` s.

    ``data`` holds the payloads one after the other, record i's at
    ``data[bounds[i]:bounds[i + 1]]``; ``kinds`` are `KIND_CODES` (0 rx, 1 tx, 2 note);
    ``t_ns`` (int64) the times, None for an untimed source.
    """

    data: bytes
    bounds: np.ndarray
    kinds: np.ndarray
    t_ns: np.ndarray | None

    def __len__(self) -> int:
        return len(self.kinds)

    @classmethod
    def of(cls, records: list[Record]) -> RecordBlock:
        """A block of `Record` s."""
        lengths = [len(r.data) for r in records]
        bounds = np.zeros(len(records) + 1, dtype=np.int64)
        np.cumsum(lengths, out=bounds[1:])
        kinds = np.array([KIND_CODES[r.direction] for r in records], dtype=np.uint8)
        untimed = records and records[0].t_ns is None
        times = None if untimed else np.array([r.t_ns for r in records], dtype=np.int64)
        return cls(b"".join(r.data for r in records), bounds, kinds, times)

    def slice(self, a: int, b: int) -> RecordBlock:
        """Records ``a`` to ``b - 1`` of the block."""
        lo, hi = int(self.bounds[a]), int(self.bounds[b])
        times = None if self.t_ns is None else self.t_ns[a:b]
        return RecordBlock(self.data[lo:hi], self.bounds[a : b + 1] - lo, self.kinds[a:b], times)

    def records(self) -> Iterator[Record]:
        """The block's records one by one."""
        data, bounds = self.data, self.bounds.tolist()
        times = [None] * len(self) if self.t_ns is None else self.t_ns.tolist()
        for k, kind in enumerate(self.kinds.tolist()):
            yield Record(times[k], DIRECTIONS[kind], data[bounds[k] : bounds[k + 1]])


@dataclass(slots=True)
class LogHeader:
    """What a log knows about its recording; every field may be unknown (None)."""

    protocol: str | None = None
    baud: int | None = None
    port: str | None = None
    #: Wall-clock start, ISO 8601 UTC, and the same as integer ns since the Unix epoch.
    start_wall: str | None = None
    start_wall_ns: int | None = None
    orientbridge_version: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LogHeader:
        known = {k: d[k] for k in cls.__dataclass_fields__ if k in d and k != "extra"}
        extra = dict(d.get("extra") or {})
        extra.update({k: v for k, v in d.items() if k not in cls.__dataclass_fields__})
        return cls(**known, extra=extra)


@dataclass(frozen=True, slots=True)
class LogDamage:
    """A stretch of a log file that could not be read: byte ``offset``, ``length``, ``reason``;
    ``after_ns``/``before_ns``: the times of the good records around it (None: none, or an
    untimed file)."""

    offset: int
    length: int
    reason: str
    after_ns: int | None = None
    before_ns: int | None = None

    def __str__(self) -> str:
        return f"{self.length} bytes at offset {self.offset}: {self.reason}"

    @property
    def when(self) -> str:
        """The stretch's time range in words ("between 12.300 s and 12.450 s"), or ""."""
        a, b = self.after_ns, self.before_ns
        if a is None and b is None:
            return ""
        if b is None:
            return f"after {a / 1e9:.3f} s"
        if a is None:
            return f"before {b / 1e9:.3f} s"
        return f"between {a / 1e9:.3f} s and {b / 1e9:.3f} s"


#: Damaged stretches a reader lists; more are counted (``damage_dropped``), not kept.
MAX_DAMAGE = 1000


class LogReader(ABC):
    """Base of the log readers: iterate to get `Record` s in file order.

    Damage is reported in ``damage`` (filled while iterating), never raised. ``timed`` is False
    for sources without timestamps (raw captures), whose records have ``t_ns = None``.
    ``offset``/``size`` are bytes read so far / in the file (for progress bars).
    """

    timed: bool = True

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self.header = LogHeader()
        #: why the header could not be read ("header cut short", "header checksum mismatch")
        self.header_damage: str | None = None
        self.damage: list[LogDamage] = []
        self.damage_dropped = 0  #: damaged stretches beyond MAX_DAMAGE (counted, not listed)
        self.offset = 0
        self.size = self._measure()

    def _measure(self) -> int:
        """Bytes of log data (the file size; more for a compressed file)."""
        return os.path.getsize(self.path)

    @abstractmethod
    def __iter__(self) -> Iterator[Record]: ...

    def blocks(self, size: int = 4096, max_bytes: int = 1 << 16) -> Iterator[RecordBlock]:
        """The records in `RecordBlock` s of up to ``size`` records or about ``max_bytes``
        bytes (fast readers override this)."""
        batch: list[Record] = []
        held = 0
        for record in self:
            batch.append(record)
            held += len(record.data)
            if len(batch) >= size or held >= max_bytes:
                yield RecordBlock.of(batch)
                batch, held = [], 0
        if batch:
            yield RecordBlock.of(batch)

    def _add_damage(self, damage: LogDamage) -> None:
        """List ``damage`` (the first MAX_DAMAGE of them; the rest are counted)."""
        if len(self.damage) < MAX_DAMAGE:
            self.damage.append(damage)
        else:
            self.damage_dropped += 1

    @property
    def tail_damaged(self) -> bool:
        """True when the last damage reaches the end of the file (a torn final write)."""
        return bool(self.damage) and self.damage[-1].offset + self.damage[-1].length >= self.size

    def close(self) -> None:  # noqa: B027 (optional hook)
        """Release the file (readers open it per iteration; nothing to do by default)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LogWriter(ABC):
    """Base of the log writers: `write` records as they happen, `close` at the end."""

    def __init__(self, path: str | os.PathLike, header: LogHeader):
        self.path = os.fspath(path)
        self.header = header

    @abstractmethod
    def write(self, direction: str, data: bytes, t_ns: int | None) -> None:
        """Append ``data`` seen in ``direction`` at ``t_ns`` (ns since the log started)."""

    def note(self, text: str, t_ns: int | None = None) -> None:
        """Record a remark (``"port gone"``, ``"reconnected"``) in the log's timeline."""
        self.write(NOTE, text.encode(), t_ns)

    @abstractmethod
    def flush(self) -> None:
        """Push buffered records to the operating system."""

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
