"""Raw captures: a plain file of received bytes, no header, no timing (``t_ns`` is None)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import numpy as np

from orientbridge.logs.base import RX, LogHeader, LogReader, LogWriter, Record, RecordBlock

#: Bytes per record when a raw capture is read (the size of one port read, roughly).
CHUNK = 4096


class RawReader(LogReader):
    """Read any file as received bytes in chunks of `CHUNK`, without timestamps."""

    timed = False

    def __init__(self, path: str | os.PathLike, chunk: int = CHUNK):
        super().__init__(path)
        self.chunk = chunk
        #: byte offset the next iteration starts at (`seek_offset`)
        self.start = 0

    def seek_offset(self, offset: int) -> int:
        """Start the next iteration at byte ``offset`` (a raw capture has no time of its own:
        a time window becomes a byte range at the wire rate)."""
        self.start = max(0, min(int(offset), self.size))
        return self.start

    def _open(self):
        """The capture's bytes as a file object (a compressed capture's: decompressed)."""
        return open(self.path, "rb")

    def __iter__(self) -> Iterator[Record]:
        self.offset = self.start
        with self._open() as f:
            f.seek(self.start)
            while block := f.read(self.chunk):
                self.offset += len(block)
                yield Record(None, RX, block)

    def blocks(self, size: int = 16, max_bytes: int = 0) -> Iterator[RecordBlock]:
        """The records (of `chunk` bytes, as iterating gives them) in `RecordBlock` s of
        ``size`` records, each read from the file at once."""
        self.offset = self.start
        step = self.chunk
        with self._open() as f:
            f.seek(self.start)
            while data := f.read(step * max(size, 1)):
                self.offset += len(data)
                bounds = np.minimum(np.arange(0, len(data) + step, step), len(data))
                kinds = np.zeros(len(bounds) - 1, dtype=np.uint8)
                yield RecordBlock(data, bounds.astype(np.int64), kinds, None)


class RawWriter(LogWriter):
    """Write received bytes only, flushed per write; tx and notes are counted, not stored."""

    def __init__(self, path: str | os.PathLike, header: LogHeader | None = None):
        super().__init__(path, header or LogHeader())
        self.dropped = 0
        self._file = open(self.path, "wb")  # noqa: SIM115 (kept open for appending)

    def write(self, direction: str, data: bytes, t_ns: int | None = None) -> None:
        if direction != RX:
            self.dropped += 1
            return
        self._file.write(data)
        self._file.flush()

    def flush(self) -> None:
        if not self._file.closed:
            self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
