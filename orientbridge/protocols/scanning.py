"""Bookkeeping shared by the byte-scanning parsers: skipped bytes, resync events, and the choice
between the byte-by-byte scan and the vectorised scan for large reads."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from orientbridge.protocols.base import Parser


@dataclass
class ScanningParser(Parser):
    """A `Parser` that walks its buffer byte by byte between frames.

    Subclasses implement ``_scan_bytes`` (the byte-by-byte scan) and may implement
    ``_scan_array(data, arr, t_ns, out) -> consumed``, the same scan done with numpy
    (`orientbridge.protocols.batch`); it is used once the buffer holds ``vector_min_bytes`` or
    more, where it is faster. Both give the same frames and counters.

    `_skip` counts garbage: every skipped byte in ``stats.skipped_bytes`` and every run of garbage
    (from the first bad byte until the next good frame, across feeds) as one ``stats.resyncs``.
    """

    vector_min_bytes: ClassVar[int | None] = 1024

    _in_garbage: bool = field(default=False, init=False, repr=False)

    def _scan(self, buf, t_ns, out):
        limit = self.vector_min_bytes
        if limit is not None and len(buf) >= limit and hasattr(self, "_scan_array"):
            data = bytes(buf)
            return self._scan_array(data, np.frombuffer(data, dtype=np.uint8), t_ns, out)
        return self._scan_bytes(buf, t_ns, out)

    def _scan_bytes(self, buf, t_ns, out) -> int:
        raise NotImplementedError

    def _skip(self, count: int) -> None:
        if count <= 0:
            return
        self.stats.skipped_bytes += count
        if not self._in_garbage:
            self._in_garbage = True
            self.stats.resyncs += 1

    def _account(self, sel) -> None:
        """Add a vectorised `batch.Selection`'s counters, continuing a garbage run across feeds."""
        stats, got = self.stats, sel.stats
        stats.frames += got.frames
        stats.checksum_errors += got.checksum_errors
        stats.skipped_bytes += got.skipped_bytes
        resyncs = got.resyncs
        first = int(sel.starts[0]) if len(sel.starts) else sel.consumed
        if first > 0 and self._in_garbage:
            resyncs -= 1
        stats.resyncs += resyncs
        if len(sel.starts):
            self._in_garbage = sel.consumed > int(sel.ends[-1])
        elif sel.consumed > 0:
            self._in_garbage = True
