"""MCAP files written record by record, as the MCAP specification lays them out: magic,
header, schemas and channels, then chunks (zstd-compressed, each with its message indexes),
metadata, the summary (schemas, channels, statistics, chunk and metadata indexes, summary
offsets) and the footer. The caller hands over each chunk's messages already encoded.

Chunks are compressed with zstd at a fast ("negative") level: on 1 KB of JSON per IMU sample
the compressor is the largest single cost of an export, and level -3 runs at ~1.7x the speed
of level 1 for files ~1.5x larger (ratio ~3 instead of ~4.5 on xsens logs). Each chunk's
zstd frame carries its own checksum (xxhash, which every zstd decoder checks) in place of the
chunk record's CRC-32 of the uncompressed data, which costs ~10x more; the CRC field is then
0, which the specification defines as "not computed". The data section's CRC is written."""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

import numpy as np

from orientbridge.extras import require

__all__ = ["MAGIC", "MESSAGE_HEAD_BYTES", "McapFile", "messages_blob"]

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 7, 8, 11, 12
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 13, 14, 15
_MESSAGE_HEAD = np.dtype(
    [("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"), ("log", "<u8"),
     ("pub", "<u8")]
)  # fmt: skip
_HEAD_BYTES = np.dtype((np.void, _MESSAGE_HEAD.itemsize))
MESSAGE_HEAD_BYTES = _MESSAGE_HEAD.itemsize  #: a Message record's bytes before its data
#: zstd level of the chunks (see the module docstring)
ZSTD_LEVEL = -3


def _string(text: str) -> bytes:
    raw = text.encode("utf-8")
    return struct.pack("<I", len(raw)) + raw


def _map(entries: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in entries.items())
    return struct.pack("<I", len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def messages_blob(
    channels, sequences, times, datas: list[bytes], lengths: np.ndarray | None = None
) -> tuple[bytes, np.ndarray]:
    """The Message records of one chunk in order, and where each starts in the blob
    (``lengths``: of ``datas``, when known)."""
    n = len(datas)
    if lengths is None:
        lengths = np.fromiter(map(len, datas), dtype=np.int64, count=n)
    head = np.empty(n, dtype=_MESSAGE_HEAD)
    head["op"] = OP_MESSAGE
    head["len"] = lengths + 22
    head["channel"], head["seq"] = channels, sequences
    head["log"] = head["pub"] = times
    size = lengths + _MESSAGE_HEAD.itemsize
    starts = np.zeros(n, dtype=np.int64)
    np.cumsum(size[:-1], out=starts[1:])
    parts: list[bytes] = [b""] * (2 * n)
    parts[0::2] = head.view(_HEAD_BYTES).tolist()  # one bytes object per head, made in C
    parts[1::2] = datas
    return b"".join(parts), starts


class McapFile:
    """An MCAP file written record by record (see the module docstring)."""

    def __init__(self, stream: BinaryIO, library: str):
        zstd = require("zstandard", "mcap", "MCAP export")
        self._zstd = zstd.ZstdCompressor(level=ZSTD_LEVEL, write_checksum=True)
        self.stream = stream
        self.pos = 0
        self.crc = 0  # of the data section
        self.schemas: list[bytes] = []
        self.channels: list[bytes] = []
        self.chunk_indexes: list[bytes] = []
        self.metadata_indexes: list[bytes] = []
        self.counts: dict[int, int] = {}
        self.first: int | None = None
        self.last = 0
        self.messages = 0
        self.metadata = 0
        self._emit(MAGIC)
        self._emit(_record(OP_HEADER, _string("") + _string(library)))

    def _emit(self, blob: bytes) -> None:
        self.stream.write(blob)
        self.crc = zlib.crc32(blob, self.crc)
        self.pos += len(blob)

    def schema(self, sid: int, name: str, data: bytes) -> None:
        body = struct.pack("<H", sid) + _string(name) + _string("jsonschema")
        record = _record(OP_SCHEMA, body + struct.pack("<I", len(data)) + data)
        self.schemas.append(record)
        self._emit(record)

    def channel(self, cid: int, sid: int, topic: str) -> None:
        body = struct.pack("<HH", cid, sid) + _string(topic) + _string("json") + _map({})
        record = _record(OP_CHANNEL, body)
        self.channels.append(record)
        self.counts[cid] = 0
        self._emit(record)

    def chunk(
        self, channels: np.ndarray, times: np.ndarray, datas: list[bytes], lengths=None
    ) -> None:
        """One chunk of messages (in this order; ``lengths`` of ``datas`` when known);
        sequences count per channel."""
        if not datas:
            return
        sequences = np.empty(len(datas), dtype=np.int64)
        mine = {}  # channel id -> its messages' indexes in the chunk
        for cid in np.flatnonzero(np.bincount(channels)).tolist():
            mine[cid] = at = np.flatnonzero(channels == cid)
            sequences[at] = np.arange(self.counts[cid], self.counts[cid] + len(at))
            self.counts[cid] += len(at)
        blob, starts = messages_blob(channels, sequences & 0xFFFFFFFF, times, datas, lengths)
        lo, hi = int(times.min()), int(times.max())
        packed = self._zstd.compress(blob)
        # CRC 0: not computed (the zstd frame's checksum covers the data)
        body = struct.pack("<QQQI", lo, hi, len(blob), 0) + _string("zstd")
        record = _record(OP_CHUNK, body + struct.pack("<Q", len(packed)) + packed)
        chunk_start = self.pos
        self._emit(record)
        index_start = self.pos
        offsets = {}
        for cid, at in mine.items():
            entries = np.empty(len(at), dtype=[("t", "<u8"), ("o", "<u8")])
            entries["t"], entries["o"] = times[at], starts[at]
            raw = entries.tobytes()
            offsets[cid] = self.pos
            self._emit(_record(OP_MESSAGE_INDEX, struct.pack("<HI", cid, len(raw)) + raw))
        offset_map = b"".join(struct.pack("<HQ", c, o) for c, o in offsets.items())
        self.chunk_indexes.append(
            _record(
                OP_CHUNK_INDEX,
                struct.pack("<QQQQ", lo, hi, chunk_start, len(record))
                + struct.pack("<I", len(offset_map)) + offset_map
                + struct.pack("<Q", self.pos - index_start) + _string("zstd")
                + struct.pack("<QQ", len(packed), len(blob)),
            )
        )  # fmt: skip
        self.first = lo if self.first is None else min(self.first, lo)
        self.last = max(self.last, hi)
        self.messages += len(datas)

    def add_metadata(self, name: str, entries: dict[str, str]) -> None:
        record = _record(OP_METADATA, _string(name) + _map(entries))
        self.metadata_indexes.append(
            _record(OP_METADATA_INDEX, struct.pack("<QQ", self.pos, len(record)) + _string(name))
        )
        self.metadata += 1
        self._emit(record)

    def finish(self) -> None:
        self._emit(_record(OP_DATA_END, struct.pack("<I", self.crc)))
        summary_start = self.pos
        groups = []
        stats = struct.pack(
            "<QHIIIIQQ", self.messages, len(self.schemas), len(self.channels), 0,
            self.metadata, len(self.chunk_indexes), self.first or 0, self.last,
        )  # fmt: skip
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self.counts.items())
        statistics = [_record(OP_STATISTICS, stats + struct.pack("<I", len(counts)) + counts)]
        summary = b""
        for op, records in (
            (OP_SCHEMA, self.schemas),
            (OP_CHANNEL, self.channels),
            (OP_STATISTICS, statistics),
            (OP_CHUNK_INDEX, self.chunk_indexes),
            (OP_METADATA_INDEX, self.metadata_indexes),
        ):
            if records:
                block = b"".join(records)
                groups.append(struct.pack("<BQQ", op, summary_start + len(summary), len(block)))
                summary += block
        offsets_start = summary_start + len(summary)
        summary += b"".join(_record(OP_SUMMARY_OFFSET, g) for g in groups)
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, offsets_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self.stream.write(summary + footer_head + struct.pack("<I", crc) + MAGIC)
