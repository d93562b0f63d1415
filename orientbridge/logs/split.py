"""Recordings split into several files, and several files read as one log.

`SplitLogWriter` writes ``run.oblog`` as ``run_000.oblog``, ``run_001.oblog``, ... (binding
names), starting a new file before a record that would make the current one larger than
``max_bytes`` or span more than ``max_seconds``. Files are cut between records only, so nothing
is lost or doubled, and each is a complete log that replays alone: its own header (the
recording's header, with ``start_wall`` moved to the file's first record), records timed from
that first record, and ``extra["split"]`` = {"part": k, "offset_ns": time of the file's start
since the recording started}. A file is created by its first record, so none is ever written
without one. Raw captures (``.bin``) split the same way (no header, no time).

`MultiLogReader` reads several files in the order given as one log, with time continuous:
the parts of one split recording are placed by their ``offset_ns`` (gaps kept), other files
by their wall-clock starts when both headers know them and that keeps time increasing, else
each file 1 ms after the end of the one before.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

from orientbridge.logs.base import LogDamage, LogHeader, LogReader, LogWriter, Record

#: ``100M``, ``1.5G``, ``500k``, ``1048576``: K, M, G (optionally followed by B or iB) are
#: powers of 1024
_SIZE = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*$")
_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_size(text: str) -> int:
    """Bytes of a size such as ``100M`` (K/M/G/T = powers of 1024); ValueError if not > 0."""
    match = _SIZE.match(str(text))
    if not match:
        raise ValueError(f"{text!r} is not a size")
    size = int(float(match.group(1)) * _UNITS[match.group(2).lower()])
    if size <= 0:
        raise ValueError(f"{text!r} is not a size above 0")
    return size


def part_path(path: str | os.PathLike, index: int) -> str:
    """``run.oblog`` -> ``run_000.oblog`` (index 0), ``run_001.oblog`` ..."""
    p = Path(path)
    return str(p.with_name(f"{p.stem}_{index:03d}{p.suffix}"))


def existing_parts(path: str | os.PathLike) -> list[str]:
    """Files already there that a split recording to ``path`` would write (``run_NNN.oblog``)."""
    p = Path(path)
    pattern = re.compile(re.escape(p.stem) + r"_\d{3,}" + re.escape(p.suffix) + "$")
    if not p.parent.is_dir():
        return []
    return sorted(str(q) for q in p.parent.iterdir() if pattern.match(q.name))


class SplitLogWriter(LogWriter):
    """A recording split into files (see the module docstring); ``make(path, header)`` opens
    one file (e.g. `OblogWriter`)."""

    def __init__(
        self,
        path: str | os.PathLike,
        header: LogHeader,
        make,
        max_bytes: int | None = None,
        max_seconds: float | None = None,
        overhead: int = 0,
    ):
        super().__init__(path, header)
        if max_bytes is None and max_seconds is None:
            raise ValueError("a split recording needs a size or a duration")
        self.make = make
        self.max_bytes = max_bytes
        self.max_ns = None if max_seconds is None else round(max_seconds * 1e9)
        self.overhead = overhead  #: bytes a record costs beyond its payload
        self.paths: list[str] = []
        self.records = 0
        self._writer: LogWriter | None = None
        self._size = 0
        self._start_ns = 0  # the current file's first record time
        self._last_ns = 0
        self._clock_start: int | None = None

    def write(self, direction: str, data: bytes, t_ns: int | None = None) -> None:
        if t_ns is None:  # "now", on the recording's clock (as OblogWriter does)
            import time

            now = time.monotonic_ns()
            self._clock_start = now if self._clock_start is None else self._clock_start
            t_ns = now - self._clock_start
        cost = len(data) + self.overhead
        w = self._writer
        if (
            w is not None
            and self._size > 0
            and (
                (self.max_bytes is not None and self._size + cost > self.max_bytes)
                or (self.max_ns is not None and t_ns - self._start_ns >= self.max_ns)
            )
        ):
            w.close()
            w = self._writer = None
        if w is None:
            w = self._writer = self._open(t_ns)
        w.write(direction, data, t_ns - self._start_ns)
        self._size += cost
        self._last_ns = t_ns
        self.records += 1

    def _open(self, t_ns: int) -> LogWriter:
        index = len(self.paths)
        path = part_path(self.path, index)
        header = _part_header(self.header, index, t_ns)
        writer = self.make(path, header)
        self.paths.append(path)
        self._start_ns = t_ns
        self._size = os.path.getsize(path) if os.path.exists(path) else 0
        return writer

    def flush(self) -> None:
        if self._writer is not None:
            self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def _part_header(header: LogHeader, index: int, offset_ns: int) -> LogHeader:
    extra = dict(header.extra)
    extra["split"] = {"part": index, "offset_ns": int(offset_ns)}
    part = replace(header, extra=extra)
    if header.start_wall_ns is not None:
        ns = int(header.start_wall_ns) + int(offset_ns)
        stamp = datetime.fromtimestamp(ns / 1e9, UTC).isoformat(timespec="microseconds")
        part.start_wall, part.start_wall_ns = stamp.replace("+00:00", "Z"), ns
    return part


class MultiLogReader(LogReader):
    """Several log files read as one (see the module docstring); ``open_one(path)`` opens
    each (`orientbridge.logs.open_log`)."""

    def __init__(self, paths: list[str], open_one):
        self.paths = [os.fspath(p) for p in paths]
        self._open_one = open_one
        self._first = open_one(self.paths[0])
        super().__init__(self.paths[0])
        self.header = self._first.header
        self.timed = self._first.timed
        self.size = sum(os.path.getsize(p) for p in self.paths)

    def _measure(self) -> int:
        return 0  # set once all paths are known

    def __iter__(self) -> Iterator[Record]:
        for block in self.blocks():
            yield from block.records()

    def blocks(self, size: int = 4096, max_bytes: int = 1 << 16):
        done = 0
        end_ns: int | None = None
        first_split = _split_of(self.header)
        first_wall = self.header.start_wall_ns
        for k, path in enumerate(self.paths):
            reader = self._first if k == 0 else self._open_one(path)
            if k and reader.timed != self.timed:
                raise ValueError(
                    f"{path} is {'a timed log' if reader.timed else 'a raw capture'} and "
                    f"{self.paths[0]} is not: give files of one kind"
                )
            shift = self._shift(reader.header, first_split, first_wall, end_ns) if k else 0
            last = None
            for block in reader.blocks(size, max_bytes):
                if block.t_ns is not None and len(block):
                    if shift:
                        block.t_ns = block.t_ns + shift
                    top = int(block.t_ns.max())
                    last = top if last is None else max(last, top)
                self.offset = done + reader.offset
                yield block
            for damage in reader.damage:
                self._add_damage(
                    LogDamage(
                        done + damage.offset,
                        damage.length,
                        f"{os.path.basename(path)}: {damage.reason}",
                        None if damage.after_ns is None else damage.after_ns + shift,
                        None if damage.before_ns is None else damage.before_ns + shift,
                    )
                )
            done += os.path.getsize(path)
            if last is not None:
                end_ns = last if end_ns is None else max(end_ns, last)
            reader.close()
        self.offset = self.size

    @staticmethod
    def _shift(header: LogHeader, first_split, first_wall, end_ns: int | None) -> int:
        """How far this file's times move to follow the files before it."""
        end = end_ns if end_ns is not None else 0
        split = _split_of(header)
        if split is not None and first_split is not None:
            shift = split["offset_ns"] - first_split["offset_ns"]
            if shift >= end:
                return shift
        if header.start_wall_ns is not None and first_wall is not None:
            shift = int(header.start_wall_ns) - int(first_wall)
            if shift >= end:
                return shift
        return end + 1_000_000 if end_ns is not None else 0


def _split_of(header: LogHeader) -> dict | None:
    split = header.extra.get("split") if isinstance(header.extra, dict) else None
    if isinstance(split, dict) and isinstance(split.get("offset_ns"), int):
        return split
    return None
