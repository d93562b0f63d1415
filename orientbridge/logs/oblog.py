"""The native log format ``.oblog``: append-only, length-prefixed, CRC-checked binary records.

Layout (all integers little-endian)::

    file    := MAGIC  header  record*
    MAGIC   := 89 4F 42 4C 0D 0A 1A 0A            ("\\x89OBL\\r\\n\\x1a\\n", PNG-style)
    header  := u32 n, n bytes of UTF-8 JSON (LogHeader fields + "format_version"), u32 crc32(json)
    record  := SYNC u8 kind, u8 flags, u32 length, i64 t_ns, length bytes, u32 crc32
    SYNC    := B0 1B
    kind    := 0 rx | 1 tx | 2 note (UTF-8 text);  flags := 0 (reserved)
    crc32   := zlib CRC-32 of the 16 bytes from SYNC to t_ns followed by the payload

``t_ns`` is nanoseconds since the log started (host monotonic clock). Each record goes to the
file in one write and is flushed, so a recorder killed at any moment leaves every complete record
readable; the reader reports a torn or corrupt stretch (`LogDamage`) and, inside the file,
resynchronises on the next SYNC whose record checks out. See firmware_protocols/README.md.
"""

from __future__ import annotations

import functools
import itertools
import json
import os
import struct
import time
import zlib
from collections.abc import Iterator
from datetime import UTC, datetime

import numpy as np

from orientbridge.logs.base import (
    NOTE,
    RX,
    TX,
    LogDamage,
    LogHeader,
    LogReader,
    LogWriter,
    Record,
    RecordBlock,
)

MAGIC = b"\x89OBL\r\n\x1a\n"
SYNC = b"\xb0\x1b"
FORMAT_VERSION = 1
_REC = struct.Struct("<2sBBIq")  # sync, kind, flags, length, t_ns
_U32 = struct.Struct("<I")
_KINDS = {RX: 0, TX: 1, NOTE: 2}
_DIRECTIONS = {v: k for k, v in _KINDS.items()}
#: Longest payload of one record; longer writes are split (a read never returns more).
MAX_PAYLOAD = 1 << 20
RECORD_OVERHEAD = _REC.size + _U32.size
#: Bytes read from the file at a time (a record longer than this is read whole, up to
#: MAX_PAYLOAD: a corrupt length field never makes a reader take more).
READ_BLOCK = 1 << 18


def encode_record(direction: str, data: bytes, t_ns: int) -> bytes:
    """The bytes of one record (``len(data) <= MAX_PAYLOAD``)."""
    head = _REC.pack(SYNC, _KINDS[direction], 0, len(data), t_ns)
    return head + data + _U32.pack(zlib.crc32(data, zlib.crc32(head)))


def encode_header(header: LogHeader) -> bytes:
    """MAGIC plus the header block for ``header``."""
    body = dict(header.as_dict(), format="oblog", format_version=FORMAT_VERSION)
    js = json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
    return MAGIC + _U32.pack(len(js)) + js + _U32.pack(zlib.crc32(js))


def new_header(**fields) -> LogHeader:
    """A header stamped with the current wall time and orientbridge version."""
    from orientbridge import __version__

    now_ns = time.time_ns()
    stamp = datetime.fromtimestamp(now_ns / 1e9, UTC).isoformat(timespec="microseconds")
    fields.setdefault("start_wall", stamp.replace("+00:00", "Z"))
    fields.setdefault("start_wall_ns", now_ns)
    fields.setdefault("orientbridge_version", __version__)
    return LogHeader(**fields)


class OblogWriter(LogWriter):
    """Write a ``.oblog``: header at once, then one flushed write per record.

    ``t_ns=None`` in `write` means "now" on the host monotonic clock, measured from the moment
    the writer was created (``start_ns``). ``fsync=True`` also forces each record to disk
    (survives power loss, costs a disk round trip per record).
    """

    def __init__(self, path: str | os.PathLike, header: LogHeader | None = None, fsync=False):
        super().__init__(path, header or new_header())
        self.start_ns = time.monotonic_ns()
        self.fsync = fsync
        self.records = 0
        self._file = open(self.path, "wb")  # noqa: SIM115 (kept open for appending records)
        self._emit(encode_header(self.header))

    def _emit(self, blob: bytes) -> None:
        self._file.write(blob)
        self._file.flush()
        if self.fsync:
            os.fsync(self._file.fileno())

    def write(self, direction: str, data: bytes, t_ns: int | None = None) -> None:
        if direction not in _KINDS:
            raise ValueError(f"direction must be one of {', '.join(_KINDS)}, not {direction!r}")
        if self._file.closed:
            raise ValueError(f"log {self.path} is closed")
        if t_ns is None:
            t_ns = time.monotonic_ns() - self.start_ns
        data = bytes(data)
        for i in range(0, max(len(data), 1), MAX_PAYLOAD):
            self._emit(encode_record(direction, data[i : i + MAX_PAYLOAD], t_ns))
            self.records += 1

    def flush(self) -> None:
        if not self._file.closed:
            self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def is_oblog(path: str | os.PathLike) -> bool:
    """True when the file starts with the ``.oblog`` magic."""
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


class OblogReader(LogReader):
    """Read a ``.oblog`` record by record; damage is reported in ``damage``, not raised."""

    def __init__(self, path: str | os.PathLike):
        super().__init__(path)
        self._data_start = len(MAGIC)
        self._seek_to: int | None = None  # set by seek_time: where the next iteration starts
        self._header_damage: str | None = None  # reported by the record scan that skips it
        with self._open() as f:
            head = f.read(len(MAGIC) + 4)
            if len(head) < len(MAGIC) and MAGIC.startswith(head):  # torn at creation
                self.damage.append(LogDamage(0, len(head), "damaged tail: header cut short"))
                self._data_start = self.size
                self.header_damage = "header cut short"
                return
            if head[: len(MAGIC)] != MAGIC:
                raise ValueError(
                    f"{self.path} is not an orientbridge log (the .oblog magic is missing); "
                    "rename it to .bin to read it as a raw capture"
                )
            self._read_header(f, head)

    def _read_header(self, f, head: bytes) -> None:
        if len(head) < len(MAGIC) + 4:
            self.damage.append(LogDamage(len(MAGIC), self.size - len(MAGIC), "header cut short"))
            self._data_start = self.size
            self.header_damage = "header cut short"
            return
        (n,) = _U32.unpack_from(head, len(MAGIC))
        js = f.read(n) if n <= MAX_PAYLOAD else b""
        crc = f.read(4)
        end = len(MAGIC) + 4 + n + 4
        if len(js) == n and len(crc) == 4 and _U32.unpack(crc)[0] == zlib.crc32(js):
            body = json.loads(js)
            body.pop("format", None)
            version = body.pop("format_version", FORMAT_VERSION)
            if version > FORMAT_VERSION:
                raise ValueError(
                    f"{self.path} is format version {version}; this orientbridge reads up to "
                    f"{FORMAT_VERSION}: upgrade orientbridge"
                )
            self.header = LogHeader.from_dict(body)
            self._data_start = end
        else:
            # the length itself may be what is damaged: look for records right after MAGIC
            self._header_damage = (
                "header cut short" if end > self.size else "header checksum mismatch"
            )
            self.header_damage = self._header_damage

    def __iter__(self) -> Iterator[Record]:
        if self.size <= self._data_start:
            self.offset = self.size
            return
        for block in self.blocks():
            yield from block.records()

    def blocks(self, size: int = 0, max_bytes: int = 0) -> Iterator[RecordBlock]:
        """The records as `RecordBlock` s: runs of valid records found at once with numpy,
        damaged stretches record by record."""
        if self.size <= self._data_start:
            self.offset = self.size
            return
        with self._open() as f:
            start = self._data_start if self._seek_to is None else self._seek_to
            f.seek(start)
            yield from self._records(f, start)

    def seek_time(self, t_ns: int) -> int:
        """Start the next iteration near log time ``t_ns`` (ns): at a record boundary no later
        than the first record at or after that time. Returns the byte offset chosen.

        Records delimit themselves (SYNC, length, CRC) and their times increase, so the file
        is its own index: a bisection over byte offsets, each probe resynchronising on the
        first record that checks out (and is followed by another), finds the place in about
        log2(size / 64 KiB) reads. A damaged probe moves on to the next good record.
        """
        lo, hi = self._data_start, self.size
        if self.size <= lo or t_ns <= 0:
            self._seek_to = None
            return lo
        with self._open() as f:
            while hi - lo > _SEEK_SLACK:
                mid = (lo + hi) // 2
                found = _record_at_or_after(f, mid, hi)
                if found is None:
                    hi = mid
                    continue
                offset, t = found
                if t < t_ns:
                    lo = offset
                else:
                    hi = mid
        self._seek_to = lo if lo > self._data_start else None
        return lo

    def _open(self):
        """The file (decompressed, for a compressed log), positioned at its start."""
        return open(self.path, "rb")

    def _records(self, f, start: int) -> Iterator[RecordBlock]:
        """The records from ``start`` (``f``'s position) on, read in blocks of `READ_BLOCK`
        bytes (memory stays bounded by a block and the longest record, whatever the file's
        length)."""
        buf, base, pos = b"", start, 0  # base: file offset of buf[0]
        eof = False
        bad_from: int | None = None  # start of a stretch being skipped
        bad_after: int | None = None  # time of the last good record before it
        first_reason = ""
        last_t: int | None = None
        if self._header_damage is not None and start == self._data_start:
            bad_from, first_reason = base, self._header_damage
        unpack, crc32, head_size = _REC.unpack_from, zlib.crc32, _REC.size
        while True:
            avail = len(buf) - pos
            if bad_from is None and avail >= _RUN_MIN:
                run, end = _valid_run(buf, pos)
                if run is not None:
                    self.offset = base + end
                    last_t = int(run.t_ns[-1])
                    yield run
                    pos = end
                    continue
            need = head_size + 4
            if avail >= need:
                sync, kind, _flags, length, t_ns = unpack(buf, pos)
                plausible = sync == SYNC and kind in _DIRECTIONS and length <= MAX_PAYLOAD
                need = head_size + length + 4 if plausible else 0
            if avail < need and not eof:  # read on: this record may be complete in the file
                buf, base, pos = buf[pos:], base + pos, 0
                block = f.read(max(READ_BLOCK, need - len(buf)))
                eof = not block
                buf += block
                continue
            if avail == 0:
                break
            end = pos + need
            if (
                need
                and avail >= need
                and _U32.unpack_from(buf, end - 4)[0] == crc32(memoryview(buf)[pos : end - 4])
            ):
                if bad_from is not None:
                    skipped = base + pos - bad_from
                    self._add_damage(
                        LogDamage(bad_from, skipped, f"skipped: {first_reason}", bad_after, t_ns)
                    )
                    bad_from = None
                self.offset = base + end
                last_t = t_ns
                yield _single(t_ns, kind, buf[pos + head_size : end - 4])
                pos = end
                continue
            if bad_from is None:  # eof, or a complete record that fails its check
                bad_from, bad_after = base + pos, last_t
                first_reason = self._failure(buf, pos, len(buf))
            nxt = buf.find(SYNC, pos + 1)
            if nxt >= 0:
                pos = nxt
            elif eof:
                pos = len(buf)
            else:  # keep the last byte: it may be the first of a SYNC
                pos = max(pos + 1, len(buf) - 1)
        if bad_from is not None:
            reason = "last record cut short" if first_reason == "cut short" else first_reason
            size = base + len(buf)
            self._add_damage(
                LogDamage(bad_from, size - bad_from, f"damaged tail: {reason}", bad_after, None)
            )
        self.offset = base + len(buf)

    @staticmethod
    def _failure(m, pos: int, size: int) -> str:
        """Why the bytes at ``pos`` are not a valid record."""
        if size - pos < _REC.size:
            return "cut short" if m[pos : pos + 2] == SYNC[: size - pos] else "bad sync"
        sync, kind, _flags, length, _t = _REC.unpack_from(m, pos)
        if sync != SYNC or kind not in _DIRECTIONS or length > MAX_PAYLOAD:
            return "bad sync"
        if pos + _REC.size + length + 4 > size:
            return "cut short"
        return "bad crc"


#: A seek stops bisecting when the range is this small (then reads on from its start).
_SEEK_SLACK = 1 << 16


def _record_at_or_after(f, offset: int, limit: int) -> tuple[int, int] | None:
    """(offset, t_ns) of the first record starting at or after ``offset`` (before ``limit``)
    that checks out and is followed by another that does (or by the end of the file): a SYNC
    inside a payload is not taken for a record. Reads 64 KiB at a time, as far as needed."""
    f.seek(offset)
    buf = f.read(_SEEK_SLACK)
    pos = buf.find(SYNC)
    while True:
        while pos >= 0 and offset + pos < limit:
            first = _check(buf, pos)
            if first == "more" or (first is not None and _check(buf, first) == "more"):
                break  # the pair reaches past what was read
            if first is not None and (first == len(buf) or _check(buf, first) is not None):
                return offset + pos, _REC.unpack_from(buf, pos)[4]
            pos = buf.find(SYNC, pos + 1)
        if pos < 0 or offset + pos >= limit:
            if offset + len(buf) >= limit:
                return None
            pos = max(len(buf) - 1, 0)  # go on from the last byte read (half a SYNC?)
        more = f.read(_SEEK_SLACK)
        if not more:
            first = _check(buf, pos)
            if first not in (None, "more") and first == len(buf):
                return offset + pos, _REC.unpack_from(buf, pos)[4]
            return None
        buf += more
        pos = buf.find(SYNC, pos)


def _check(buf: bytes, pos: int):
    """The end of the valid record at ``buf[pos]``, None if there is none, "more" if the
    bytes read end inside it."""
    if len(buf) - pos < RECORD_OVERHEAD:
        return "more" if pos < len(buf) or pos == len(buf) else None
    sync, kind, _flags, length, _t = _REC.unpack_from(buf, pos)
    end = pos + RECORD_OVERHEAD + length
    if sync != SYNC or kind not in _DIRECTIONS or length > MAX_PAYLOAD:
        return None
    if end > len(buf):
        return "more"
    if _U32.unpack_from(buf, end - 4)[0] != zlib.crc32(memoryview(buf)[pos : end - 4]):
        return None
    return end


#: Bytes from which a run of records is looked for at once (below: one by one).
_RUN_MIN = 4096
_HEAD = np.dtype([("sync", "<u2"), ("kind", "u1"), ("flags", "u1"), ("length", "<u4"),
                  ("t_ns", "<i8")])  # fmt: skip
_SYNC_U16 = int.from_bytes(SYNC, "little")


def _single(t_ns: int, kind: int, payload: bytes) -> RecordBlock:
    return RecordBlock(
        payload,
        np.array([0, len(payload)], dtype=np.int64),
        np.array([kind], dtype=np.uint8),
        np.array([t_ns], dtype=np.int64),
    )


def _valid_run(buf: bytes, pos: int) -> tuple[RecordBlock | None, int]:
    """The valid records chained from ``buf[pos]`` on, found with numpy: (block, end), or
    (None, pos) when the record at ``pos`` is not complete and valid. The run stops before
    the first record that is cut by the end of ``buf`` or fails a check."""
    arr = np.frombuffer(buf, dtype=np.uint8)
    n = len(arr)
    cand = np.flatnonzero(arr[pos : n - _REC.size - 3] == 0xB0) + pos  # room for a record
    cand = cand[arr[cand + 1] == 0x1B]
    if not len(cand) or cand[0] != pos:
        return None, pos
    heads = np.lib.stride_tricks.sliding_window_view(arr, _REC.size)[cand]
    head = np.ascontiguousarray(heads).view(_HEAD)[:, 0]
    length = head["length"].astype(np.int64)
    end = cand + _REC.size + length + 4
    ok = (head["kind"] <= 2) & (length <= MAX_PAYLOAD) & (end <= n)
    # follow the chain: each record's end must be the start of the next
    link = np.searchsorted(cand, end)
    linked = (link < len(cand)) & (cand[np.minimum(link, len(cand) - 1)] == end)
    at = _chain(ok, link, linked)
    if not len(at):
        return None, pos
    starts, stops = cand[at], end[at]
    good = _crc_prefix(buf, arr, starts, stops)
    if good < len(at):
        at, starts, stops = at[:good], starts[:good], stops[:good]
        if not len(at):
            return None, pos
    lengths = length[at]
    bounds = np.zeros(len(at) + 1, dtype=np.int64)
    np.cumsum(lengths, out=bounds[1:])
    data = _payloads(buf, arr, starts, lengths)
    block = RecordBlock(data, bounds, head["kind"][at].astype(np.uint8), head["t_ns"][at])
    return block, int(stops[-1])


def _chain(ok: np.ndarray, link: np.ndarray, linked: np.ndarray) -> np.ndarray:
    """Indices of the candidates chained from the first one: each is plausible (``ok``) and
    starts where the one before it ends (``link``: the candidate at a record's end, if
    ``linked``); the chain stops at the first that is not plausible or not followed by one.

    The candidates some plausible record points at (and the first) hold the whole chain; a
    sync pair inside a payload is in it only when another such pair happens to point at it,
    which the walk below (the slow path) then sorts out.
    """
    reach = np.zeros(len(ok), dtype=bool)
    reach[0] = True
    reach[link[ok & linked]] = True
    nodes = np.flatnonzero(reach)
    good = ok[nodes]
    steps = linked[nodes[:-1]] & (link[nodes[:-1]] == nodes[1:])
    stop = len(nodes)
    if not good.all():
        stop = int(np.argmin(good))  # the chain ends before the first implausible one
    broken = np.flatnonzero(~steps[:stop])  # a record not followed by the next node
    if len(broken):
        k = int(broken[0])
        if linked[nodes[k]]:  # it points past the next node: not a plain chain
            return _walk(ok, link, linked)
        stop = k + 1
    return nodes[:stop]


def _walk(ok: np.ndarray, link: np.ndarray, linked: np.ndarray) -> np.ndarray:
    """`_chain` one candidate at a time."""
    chain: list[int] = []
    i, links, fine, follows = 0, link.tolist(), ok.tolist(), linked.tolist()
    while fine[i]:
        chain.append(i)
        if not follows[i]:
            break
        i = links[i]
    return np.asarray(chain, dtype=np.int64)


def _crc_prefix(buf: bytes, arr: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> int:
    """How many of the back-to-back records at ``starts``/``stops`` pass their CRC, counted
    up to the first that fails.

    The run is checked with one CRC-32 pass: CRC-32 is affine, and a record followed by its
    own CRC always leaves the register at the same residue, so the CRC of a run of valid
    records depends only on their lengths; it is compared with that of a run of the same
    lengths built of zeros and their CRCs. Damage confined to one record always changes it
    (the same errors its own check catches); on a mismatch each record is checked.
    """
    view = memoryview(buf)
    first, last = int(starts[0]), int(stops[-1])
    if len(starts) > 1 and zlib.crc32(view[first:last]) == _valid_run_crc(stops - starts):
        return len(starts)
    crc32 = zlib.crc32
    stored = np.ascontiguousarray(np.lib.stride_tricks.sliding_window_view(arr, 4)[stops - 4])
    for k, (a, b, want) in enumerate(
        zip(starts.tolist(), (stops - 4).tolist(), stored.view("<u4")[:, 0].tolist(), strict=True)
    ):
        if crc32(view[a:b]) != want:
            return k
    return len(starts)


def _valid_run_crc(sizes: np.ndarray) -> int:
    """The CRC-32 of back-to-back valid records of ``sizes`` bytes each (framing included)."""
    template = np.zeros(int(sizes.sum()), dtype=np.uint8)
    crcs = np.full(len(sizes), _zeros_crc(int(sizes[0]) - 4), dtype=np.uint32)
    odd = np.flatnonzero(sizes != sizes[0])  # records of another size than the first's
    if len(odd):
        unique, inverse = np.unique(sizes[odd], return_inverse=True)
        crcs[odd] = np.array([_zeros_crc(int(s) - 4) for s in unique.tolist()], np.uint32)[inverse]
    tails = np.cumsum(sizes) - 4
    for b in range(4):  # each record's stored CRC, little-endian, in its last 4 bytes
        template[tails + b] = (crcs >> np.uint32(8 * b)).astype(np.uint8)
    return zlib.crc32(template)


@functools.lru_cache(maxsize=4096)
def _zeros_crc(size: int) -> int:
    return zlib.crc32(bytes(size))


def _payloads(buf: bytes, arr: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> bytes:
    """The payloads of the back-to-back records at ``starts``, one after the other.

    Runs of records of one length are cut out of a (records, size) view of the bytes at once;
    records of ever-changing lengths are sliced one by one.
    """
    n = len(starts)
    breaks = np.flatnonzero(np.diff(lengths)) + 1
    if len(breaks) > n // 8:
        heads = (starts + _REC.size).tolist()
        tails = (starts + _REC.size + lengths).tolist()
        return b"".join([buf[a:b] for a, b in zip(heads, tails, strict=True)])
    out = np.empty(int(lengths.sum()), dtype=np.uint8)
    done = 0
    for a, b in itertools.pairwise([0, *breaks.tolist(), n]):
        length = int(lengths[a])
        size = length + RECORD_OVERHEAD
        first = int(starts[a])
        rows = arr[first : first + (b - a) * size].reshape(b - a, size)
        out[done : done + (b - a) * length].reshape(b - a, length)[:] = rows[
            :, _REC.size : _REC.size + length
        ]
        done += (b - a) * length
    return out.tobytes()
