"""A log decoded chunk by chunk, in bounded memory: what replay, export and plot are built on.

`LogChunks(path, protocol)` reads the log's records, gathers about ``chunk_bytes`` of received
bytes, decodes them (the protocol's batch decoder through a `ChunkDecoder` when it has one,
else its streaming parser record by record), yields a `Chunk` and lets it go. A frame cut by a
chunk's edge is completed by the next chunk, so the samples, times and counters are those of
decoding the whole log at once. Times are integer ns since the log started; a raw capture has
none (``timed`` False): its samples get the wire time of their frame's last byte at the log's
baud rate (8N1: 10 bits per byte), which plots and MCAP need as a time axis, and ``t`` null in
JSONL/CSV.

    with LogChunks("run.oblog") as log:
        for chunk in log:
            chunk.batch.q  # (N, 4), w first
    log.stats, log.damage  # complete once iterated
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from orientbridge.logs import RX, TX, LogReader, Record, open_log
from orientbridge.logs.base import RecordBlock
from orientbridge.protocols import ParserStats, ResolvedProtocol, Sample, resolve
from orientbridge.protocols.batch import ChunkDecoder, SampleBatch

__all__ = ["CHUNK_BYTES", "Chunk", "ErrorEvent", "LogChunks", "samples_to_batch"]

#: Received bytes decoded at a time (a few MB of arrays per chunk, whatever the log's length).
CHUNK_BYTES = 1 << 20
#: The same for a protocol decoded by its streaming parser: its samples are Python objects
#: (about 1 KB each), so a chunk holds fewer bytes (a 1 MB chunk of small frames: 60 MB).
STREAM_CHUNK_BYTES = 1 << 17

#: Bytes a raw capture's window starts early (a frame cut by the start is then skipped).
_FRAME_SLACK = 1024

#: Bytes fed at a time from an untimed capture (the resolution of its wire-time estimate).
UNTIMED_SLICE = 32


@dataclass(frozen=True, slots=True)
class ErrorEvent:
    """Counters that grew while one record was decoded, at that record's time (ns)."""

    t_ns: int
    checksum_errors: int
    skipped_bytes: int


@dataclass
class Chunk:
    """Samples of one stretch of a log: ``batch`` (arrays) or, from a protocol without a batch
    decoder, ``samples``; ``t_ns`` per sample (ns since the log started; the wire-time
    estimate for a raw capture); ``blocks`` (when records are kept): the raw records of the
    stretch as (log time ns per record, `RecordBlock`) pairs (``records``: the same one by
    one); ``errors``: where counters grew (at the time of the record holding the bad frame's
    last byte, or the last skipped byte)."""

    t_ns: np.ndarray
    timed: bool
    batch: SampleBatch | None = None
    samples: list[Sample] | None = None
    blocks: list[tuple[np.ndarray, RecordBlock]] = field(default_factory=list)
    errors: list[ErrorEvent] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t_ns)

    @property
    def records(self) -> list[tuple[int, Record]]:
        """The raw records kept, one by one: (log time ns, `Record`)."""
        return [
            pair for at, block in self.blocks
            for pair in zip(at.tolist(), block.records(), strict=True)
        ]  # fmt: skip

    def seconds(self) -> np.ndarray | None:
        """The JSONL/CSV ``t`` of each sample: s since the log started (None if untimed)."""
        return self.t_ns / 1e9 if self.timed else None

    def as_samples(self) -> list[Sample]:
        """The samples as `Sample` objects with ``t_ns`` set."""
        if self.samples is not None:
            return self.samples
        out = self.batch.to_samples()
        for sample, t in zip(out, self.t_ns.tolist(), strict=True):
            sample.t_ns = t
        return out

    def as_batch(self, protocol: str) -> SampleBatch | None:
        """The samples as arrays (streaming samples converted), or None when arrays would not
        say the same (a NaN where a value is present, several Euler sequences)."""
        if self.batch is not None:
            return self.batch
        return samples_to_batch(protocol, self.samples or [])

    def take(self, keep: np.ndarray) -> Chunk:
        """The chunk with only the samples where ``keep`` (a boolean mask) is true."""
        batch = self.batch.take(keep) if self.batch is not None else None
        samples = None
        if self.samples is not None:
            samples = [s for s, k in zip(self.samples, keep.tolist(), strict=True) if k]
        return Chunk(self.t_ns[keep], self.timed, batch, samples, self.blocks, self.errors)


class LogChunks:
    """The log at ``path`` decoded with ``protocol`` (a `ResolvedProtocol` or a name; default:
    the one its header names), in chunks of about ``chunk_bytes`` received bytes (see the module
    docstring). ``self.protocol`` is its name, ``self.resolved`` the resolved protocol.

    ``options``: parser options (they need the streaming parser); ``batch=False`` forces the
    streaming parser (per-record error events, as plots want); ``keep_records`` hands over
    each chunk's raw records with their log time (ns; wire estimate when untimed);
    ``start_ns``/``stop_ns``: only samples (and records) in that window of log time.
    ``progress(done_bytes, total_bytes)`` is called as the file is read. Raises
    FileNotFoundError / ValueError (unreadable file, no protocol known).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        protocol: str | ResolvedProtocol | None = None,
        *,
        options: dict | None = None,
        batch: bool = True,
        keep_records: bool = False,
        chunk_bytes: int | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        progress: Callable[[int, int], None] | None = None,
        reader: LogReader | None = None,
    ):
        self.path = os.fspath(path)
        self.log = reader if reader is not None else open_log(path)
        self.header = self.log.header
        protocol = protocol or self.header.protocol
        if protocol is None:
            self.log.close()
            raise ValueError(
                f"{path} does not say which protocol it holds; type --protocol NAME or "
                "--protocol auto"
            )
        try:
            self.resolved = resolve(protocol)
        except ValueError:
            self.log.close()
            raise
        self.protocol = self.resolved.name
        cls = self.resolved.parser_class
        self.parser = self.resolved.parser(**(options or {}))
        self.baud = int(self.header.baud or cls.default_baud)
        self.timed = self.log.timed
        decode_batch = getattr(cls, "decode_batch", None)
        two_way = hasattr(self.parser, "feed_tx")  # a polled device: the host's bytes count
        self.batched = batch and decode_batch is not None and not options and not two_way
        self.first_position = self._seek(start_ns)  # received bytes skipped (raw captures)
        self._decoder = (
            ChunkDecoder(decode_batch, self.timed, self.first_position) if self.batched else None
        )
        self.keep_records = keep_records
        default = CHUNK_BYTES if self.batched else STREAM_CHUNK_BYTES
        self.chunk_bytes = max(1, chunk_bytes or default)
        self.start_ns, self.stop_ns = start_ns, stop_ns
        self.progress = progress
        self.last_ns = 0  #: latest record (or sample) time seen, ns since the start
        #: time of the latest record read (a raw capture: the wire time of its end)
        self.read_ns = 0
        self.samples = 0  #: samples handed over (inside the window)

    # ------------------------------------------------------------------ results

    @property
    def stats(self) -> ParserStats:
        """The decoder's counters (complete once iterated)."""
        return self._decoder.stats if self._decoder is not None else self.parser.stats

    @property
    def damage(self):
        return self.log.damage

    @property
    def duration_ns(self) -> int:
        """Time span of the log read so far (its latest record or sample; for a raw capture
        its latest sample), ns."""
        return self.last_ns

    def _seek(self, start_ns: int | None) -> int:
        """Skip the part of the log before ``start_ns`` where the reader can: a ``.oblog``
        bisects its records by time, a raw capture starts at the byte of that wire time (a
        frame early). Returns the received-byte position reading starts at."""
        if not start_ns or start_ns <= 0:
            return 0
        if self.timed and hasattr(self.log, "seek_time"):
            self.log.seek_time(start_ns)
        elif not self.timed and hasattr(self.log, "seek_offset"):
            offset = max(0, start_ns * self.baud // (10 * 1_000_000_000) - _FRAME_SLACK)
            return self.log.seek_offset(offset)
        return 0

    def wire_ns(self, position) -> np.ndarray | int:
        """Wire time (ns) of the byte ``position`` of an untimed capture at the log's baud."""
        return position * 10 * 1_000_000_000 // self.baud

    def absolute_ns(self, t_ns):
        """``t_ns`` as ns since the Unix epoch when the header knows the start, else as is."""
        start = self.header.start_wall_ns
        return t_ns + (int(start) if start is not None else 0)

    # ------------------------------------------------------------------ iteration

    def __iter__(self) -> Iterator[Chunk]:
        try:
            yield from self._chunks()
        finally:
            self.log.close()

    def _chunks(self) -> Iterator[Chunk]:
        self._joined: list[bytes] = []  # received payloads of the chunk being gathered ...
        self._lengths: list[np.ndarray] = []  # ... their lengths ...
        self._times: list[np.ndarray] = []  # ... and times
        self._records: list[tuple[np.ndarray, RecordBlock]] = []
        self._stream: list = []  # streaming decode: (samples, times, error) per record
        self._size = 0
        self._position = self.first_position  # received bytes so far (untimed: wire clock)
        for whole in self.log.blocks():
            past = False
            for block in self._split(whole):
                past = self._take(block)
                if past:
                    break  # past the window
                if self._size >= self.chunk_bytes:
                    yield from self._emit()
            if past:
                break
        if self._size or self._records or self._stream:
            yield from self._emit()

    def _split(self, block) -> Iterator:
        """``block`` cut where the chunk being gathered reaches ``chunk_bytes``."""
        rx = np.where(block.kinds == 0, np.diff(block.bounds), 0)
        if self._size + int(rx.sum()) < self.chunk_bytes:
            yield block
            return
        ends = np.cumsum(rx) + self._size
        a, n, room = 0, len(block), self.chunk_bytes
        while a < n:
            # the first record from a on that fills the chunk (the chunk is then emitted)
            b = int(np.searchsorted(ends, room, side="left")) + 1
            b = min(max(b, a + 1), n)
            yield block.slice(a, b)
            base = int(ends[b - 1])
            room = base + self.chunk_bytes if base >= room else room
            a = b

    def _take(self, block) -> bool:
        """Gather one `RecordBlock`; True when the window's end was passed."""
        kinds = block.kinds
        lengths = np.diff(block.bounds)
        rx = (kinds == 0) & (lengths > 0)
        if self.timed:
            at = first = block.t_ns
        else:  # a record's wire time: the end of its bytes (``first``: their start)
            moved = np.where(rx, lengths, 0)
            ends = self._position + np.cumsum(moved)
            at, first = self.wire_ns(ends), self.wire_ns(ends - moved)
        past = False
        if self.stop_ns is not None and len(at) and first.max() > self.stop_ns:
            # a later record cannot finish a sample of the window (a raw capture's samples
            # are at the wire time of their last byte: none is in a record begun after it)
            cut = int(np.argmax(first > self.stop_ns))
            block = block.slice(0, cut)
            kinds, lengths, rx, at, past = kinds[:cut], lengths[:cut], rx[:cut], at[:cut], True
        if not len(kinds):
            return past
        self.read_ns = max(self.read_ns, int(at.max()))
        if self.timed:
            self.last_ns = max(self.last_ns, self.read_ns)
        if self.keep_records:
            inside = self._window(at)
            if inside.all():
                self._records.append((at, block))
            elif inside.any():  # the edge of a window: its records one by one
                kept = [r for r, k in zip(block.records(), inside.tolist(), strict=True) if k]
                self._records.append((at[inside], RecordBlock.of(kept)))
        if self.batched:
            if rx.all():
                data = block.data
            else:
                bounds = block.bounds.tolist()
                parts = np.flatnonzero(rx).tolist()
                data = b"".join(block.data[bounds[k] : bounds[k + 1]] for k in parts)
            self._joined.append(data)
            self._lengths.append(lengths[rx])
            self._times.append(at[rx] if self.timed else np.zeros(0, np.int64))
        else:
            feed_tx = getattr(self.parser, "feed_tx", None)
            for record in block.records():
                if record.direction == TX and feed_tx is not None:
                    feed_tx(record.data)
                elif record.direction == RX and record.data:
                    self._feed(record, self._position, self._stream)
                    self._position += len(record.data)
            self._position -= int(lengths[rx].sum())  # counted again below
        moved = int(lengths[rx].sum())
        self._position += moved
        self._size += moved
        return past

    def _window(self, t: np.ndarray) -> np.ndarray:
        keep = np.ones(len(t), dtype=bool)
        if self.start_ns is not None:
            keep &= t >= self.start_ns
        if self.stop_ns is not None:
            keep &= t <= self.stop_ns
        return keep

    def _inside(self, t_ns: int) -> bool:
        return (self.start_ns is None or t_ns >= self.start_ns) and (
            self.stop_ns is None or t_ns <= self.stop_ns
        )

    def _feed(self, record: Record, position: int, out: list) -> None:
        """Feed one received record to the streaming parser; note where counters grew."""
        parser, stats = self.parser, self.parser.stats
        bad, skipped = stats.checksum_errors, stats.skipped_bytes
        if self.timed:
            at = record.t_ns
            new = parser.feed(record.data, at)
            stamps = [at] * len(new)
        else:  # small slices, so byte positions (wire times) stay precise
            new, stamps = [], []
            data = record.data
            for k in range(0, len(data), UNTIMED_SLICE):
                piece = data[k : k + UNTIMED_SLICE]
                position += len(piece)
                got = parser.feed(piece, position)
                new += got
                stamps += [position] * len(got)
            at = position
        error = None
        if stats.checksum_errors > bad or stats.skipped_bytes > skipped:
            error = (at, stats.checksum_errors - bad, stats.skipped_bytes - skipped)
        out.append((new, stamps, error))

    def _emit(self) -> Iterator[Chunk]:
        records, self._records = self._records, []
        if self.batched:
            joined, self._joined = b"".join(self._joined), []
            lengths = np.concatenate(self._lengths) if self._lengths else np.zeros(0, np.int64)
            times = np.concatenate(self._times) if self._times else np.zeros(0, np.int64)
            self._lengths, self._times = [], []
            batch, t_ns = self._decoder.decode_joined(joined, lengths, times)
            errors = [
                ErrorEvent(t if self.timed else int(self.wire_ns(t)), bad, skipped)
                for t, bad, skipped in self._decoder.errors
            ]
            if not self.timed:
                t_ns = self.wire_ns(t_ns)
            chunk = Chunk(t_ns, self.timed, batch=batch, blocks=records, errors=errors)
        else:
            stream, self._stream = self._stream, []
            samples = [s for new, _, _ in stream for s in new]
            stamps = [t for _, ts, _ in stream for t in ts]
            t_ns = np.asarray(stamps, dtype=np.int64)
            errors = []
            for _, _, error in stream:
                if error is not None:
                    at = error[0] if self.timed else int(self.wire_ns(error[0]))
                    errors.append(ErrorEvent(at, error[1], error[2]))
            if not self.timed:
                t_ns = self.wire_ns(t_ns)
                for sample, t in zip(samples, t_ns.tolist(), strict=True):
                    sample.t_ns = t
            chunk = Chunk(t_ns, self.timed, samples=samples, blocks=records, errors=errors)
        self._size = 0
        if len(chunk.t_ns):
            self.last_ns = max(self.last_ns, int(chunk.t_ns[-1]))
        if self.start_ns is not None or self.stop_ns is not None:
            keep = self._window(chunk.t_ns)
            if not keep.all():
                chunk = chunk.take(keep)
            chunk.errors = [e for e in chunk.errors if self._inside(e.t_ns)]
        self.samples += len(chunk)
        if self.progress is not None:
            self.progress(self.log.offset, self.log.size)
        yield chunk

    def close(self) -> None:
        self.log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _NotExact(Exception):
    pass


def samples_to_batch(
    protocol: str, samples: list[Sample], exact: bool = True
) -> SampleBatch | None:
    """`Sample` objects as a `SampleBatch` (absent values: NaN / -1, as the batch decoders), or
    None when the arrays could not tell a present value from an absent one (a vector whose
    first component is NaN, a NaN scalar, a counter of -1) or the samples use several Euler
    sequences; ``exact=False`` converts them all the same (``euler_seq`` None if several)."""
    n = len(samples)

    def vectors(key):
        values = [getattr(s, key) for s in samples]
        if all(v is None for v in values):
            return None
        nan3 = (np.nan, np.nan, np.nan)
        out = np.array([nan3 if v is None else v for v in values], dtype=np.float64)
        present = np.array([v is not None for v in values])
        if exact and np.isnan(out[present, 0]).any():
            raise _NotExact
        return out

    def scalars(key, missing, dtype):
        values = [getattr(s, key) for s in samples]
        if all(v is None for v in values):
            return None
        if exact and any(v is not None and (v != v or v == missing) for v in values):
            raise _NotExact
        return np.array([missing if v is None else v for v in values], dtype=dtype)

    seqs = {s.euler_seq for s in samples if s.euler is not None}
    if len(seqs) > 1:
        if exact:
            return None
        seqs = set()
    try:
        return _batch_of(protocol, samples, n, vectors, scalars, seqs)
    except (_NotExact, TypeError, ValueError, OverflowError):
        return None


def _batch_of(protocol, samples, n, vectors, scalars, seqs) -> SampleBatch:

    q = np.array([s.q for s in samples], dtype=np.float64).reshape(n, 4)
    frames = np.array([s.frame for s in samples], dtype=object)
    bodies = np.array([s.body for s in samples], dtype=object)
    uniform = n and (frames == frames[0]).all() and (bodies == bodies[0]).all()
    return SampleBatch(
        protocol,
        q,
        np.array([s.q_norm for s in samples], dtype=np.float64),
        np.zeros(n, dtype=np.int64),
        frame=frames[0] if uniform else frames,
        body=bodies[0] if uniform else bodies,
        seq=scalars("seq", -1, np.int64),
        device_t=scalars("device_t", np.nan, np.float64),
        euler=vectors("euler"),
        euler_seq=seqs.pop() if seqs else None,
        accel=vectors("accel"),
        gyro=vectors("gyro"),
        mag=vectors("mag"),
        temp_c=scalars("temp_c", np.nan, np.float64),
        status=scalars("status", -1, np.int64),
    )
