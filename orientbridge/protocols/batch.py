"""Batch decoding of whole logs: vectorised frame finding and decoding with numpy.

`SampleBatch` holds N samples as arrays: ``q`` (N, 4) unit, w first; ``q_norm`` (N,); and, where
the protocol sends them, ``seq`` (int64, -1 = absent), ``device_t`` s, ``euler`` (N, 3) rad in
``euler_seq``, ``accel`` m/s^2, ``gyro`` rad/s, ``mag``, ``temp_c``, ``status`` (int64, -1 =
absent); float rows are NaN where a value is absent. ``offsets`` are the byte positions of the
frames the samples came from (``ends`` just after them), ``stats`` the counters a streaming
parser would have.

Protocols provide ``decode_batch`` classmethods built on these helpers, giving the same samples
and counters as feeding the bytes to the protocol's streaming parser: candidate headers are found
with numpy, checksums are checked for all of them at once (prefix sums mod 256), and overlapping
candidates are resolved exactly as the byte-by-byte scan does (the earliest valid frame wins; the
scan resumes after it).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from orientbridge.protocols.base import ParserStats, Sample


@dataclass
class SampleBatch:
    """N decoded samples as numpy arrays (see the module docstring for units and absent values)."""

    protocol: str
    q: np.ndarray
    q_norm: np.ndarray
    offsets: np.ndarray
    frame: str | np.ndarray = "ENU"
    body: str | np.ndarray = "FLU"
    seq: np.ndarray | None = None
    device_t: np.ndarray | None = None
    euler: np.ndarray | None = None
    euler_seq: str | None = None
    accel: np.ndarray | None = None
    gyro: np.ndarray | None = None
    mag: np.ndarray | None = None
    temp_c: np.ndarray | None = None
    status: np.ndarray | None = None
    stats: ParserStats = field(default_factory=ParserStats)
    #: byte position just after each sample's frame (its last byte is where it arrived)
    ends: np.ndarray | None = None
    #: bytes the scan is done with; the rest (a frame cut by the end of the data) waits for
    #: the next chunk (None: all of them)
    consumed: int | None = None
    #: state the bytes after these start from (WitMotion's latest sensor packets), or None
    carry: dict | None = None
    #: (start of the first, end of the last) frame the scan accepted, None if none
    frame_span: tuple[int, int] | None = None
    #: (ends of frames failing their checksum, ends and sizes of skipped runs), positions
    error_marks: tuple | None = None

    def __len__(self) -> int:
        return len(self.q)

    def take(self, rows) -> SampleBatch:
        """The batch of the samples at ``rows`` (indices or a boolean mask); same counters."""
        kw = {}
        for name in _ROW_FIELDS:
            value = getattr(self, name)
            kw[name] = value[rows] if isinstance(value, np.ndarray) else value
        return dataclasses.replace(self, **kw)

    def to_samples(self, t_ns: int = 0) -> list[Sample]:
        """The batch as `Sample` objects (all with host time ``t_ns``; no ``extra``)."""
        n = len(self)

        def vectors(arr):
            if arr is None:
                return [None] * n
            return [None if r[0] != r[0] else (float(r[0]), float(r[1]), float(r[2])) for r in arr]

        def scalars(arr, missing):
            if arr is None:
                return [None] * n
            return [None if v == missing or v != v else v for v in arr.tolist()]

        def per_sample(value):
            return value.tolist() if isinstance(value, np.ndarray) else [value] * n

        euler = vectors(self.euler)
        cols = zip(
            self.q.tolist(),
            self.q_norm.tolist(),
            per_sample(self.frame),
            per_sample(self.body),
            scalars(self.device_t, None),
            scalars(self.seq, -1),
            euler,
            vectors(self.accel),
            vectors(self.gyro),
            vectors(self.mag),
            scalars(self.temp_c, None),
            scalars(self.status, -1),
            strict=True,
        )
        return [
            Sample(
                self.protocol,
                tuple(q),
                t_ns,
                q_norm=qn,
                frame=fr,
                body=bo,
                device_t=dt,
                seq=sq,
                euler=eu,
                euler_seq=self.euler_seq if eu is not None else None,
                accel=ac,
                gyro=gy,
                mag=mg,
                temp_c=tc,
                status=st,
            )
            for q, qn, fr, bo, dt, sq, eu, ac, gy, mg, tc, st in cols
        ]


_ROW_FIELDS = (
    "q", "q_norm", "offsets", "frame", "body", "seq", "device_t", "euler", "accel", "gyro",
    "mag", "temp_c", "status", "ends",
)  # fmt: skip


# --------------------------------------------------------------------------- chunks


class ChunkDecoder:
    """A protocol's ``decode_batch`` over a stream handed over in chunks, in bounded memory.

    `decode` takes the received records of one chunk (bytes and each record's time) and
    returns the samples whose frames are complete, with their times; the bytes of a frame cut
    by the chunk's end wait for the next chunk (with the times of their records), and a
    protocol whose samples carry earlier packets' values (``carry``) gets them back. The
    samples, times and counters (``stats``) are the same as decoding the whole stream at once,
    however it is cut. Sample times: the time of the record holding the frame's last byte
    (timed logs), else the stream position just after the frame (untimed captures).
    ``offsets``/``ends`` of the returned batches are stream positions.
    """

    def __init__(
        self, decode_batch: Callable[..., SampleBatch], timed: bool = True, start: int = 0
    ):
        self._decode_batch = decode_batch
        self.timed = timed
        self.stats = ParserStats()
        self._buf = b""  # bytes not decoded yet (the start of a frame cut by a chunk's end)
        self._base = start  # stream position of _buf[0] (``start``: where the stream begins)
        self._starts = np.zeros(0, np.int64)  # stream position where each record of _buf
        self._times = np.zeros(0, np.int64)  # starts, and its time (ns)
        self._carry: dict | None = None
        self._in_garbage = False  # a run of garbage reaches the end of what was decoded
        #: where counters grew in the last `decode`: (t_ns, checksum errors, skipped bytes)
        self.errors: list[tuple[int, int, int]] = []

    @property
    def pending(self) -> int:
        """Bytes waiting for the next chunk (at most one frame's worth)."""
        return len(self._buf)

    def decode(
        self, pieces: Sequence[bytes], times: Sequence[int | None] | None = None
    ) -> tuple[SampleBatch, np.ndarray]:
        """(batch, t_ns) of the frames completed by ``pieces`` (one chunk's records, in order).

        ``times``: each piece's time in ns (ignored for an untimed stream). ``t_ns`` is int64.
        """
        lengths = np.fromiter(map(len, pieces), dtype=np.int64, count=len(pieces))
        stamps = None
        if self.timed:
            stamps = np.array([int(t or 0) for t in times or ()], dtype=np.int64)
        return self.decode_joined(b"".join(pieces), lengths, stamps)

    def decode_joined(
        self, joined: bytes, lengths: np.ndarray, times: np.ndarray | None
    ) -> tuple[SampleBatch, np.ndarray]:
        """As `decode`, for the pieces already joined: ``lengths`` of each, ``times`` (int64)."""
        if self.timed:
            keep = lengths > 0
            starts = self._base + len(self._buf) + np.cumsum(lengths) - lengths
            self._starts = np.concatenate((self._starts, starts[keep]))
            self._times = np.concatenate((self._times, np.asarray(times, np.int64)[keep]))
        added = len(joined)
        data = self._buf + joined if self._buf else joined
        if self._carry is not None:
            out = self._decode_batch(data, carry=self._carry)
        else:
            out = self._decode_batch(data)
        self._carry = out.carry
        consumed = len(data) if out.consumed is None else out.consumed
        self._count(out, consumed, added)
        where = (out.ends if out.ends is not None else out.offsets + 1) + self._base
        if self.timed:
            idx = np.searchsorted(self._starts, where - 1, "right")
            stamps = self._times
            t_ns = stamps[np.clip(idx - 1, 0, len(stamps) - 1)] if len(stamps) else where * 0
        else:
            t_ns = where.astype(np.int64)
        self.errors = self._error_times(out.error_marks)
        out.offsets = out.offsets + self._base
        if out.ends is not None:
            out.ends = out.ends + self._base
        self._buf = data[consumed:]
        self._base += consumed
        if self.timed and len(self._starts):  # keep the record the waiting bytes start in
            keep = max(int(np.searchsorted(self._starts, self._base, "right")) - 1, 0)
            self._starts, self._times = self._starts[keep:], self._times[keep:]
        return out, np.asarray(t_ns, dtype=np.int64)

    def _time_of(self, ends: np.ndarray) -> np.ndarray:
        """The time of the record holding the byte before each position of the buffer."""
        where = ends + self._base
        if not self.timed:
            return where.astype(np.int64)
        if not len(self._times):
            return np.zeros(len(where), dtype=np.int64)
        idx = np.searchsorted(self._starts, where - 1, "right") - 1
        return self._times[np.clip(idx, 0, len(self._times) - 1)]

    def _error_times(self, marks) -> list[tuple[int, int, int]]:
        if marks is None:
            return []
        bad_ends, gap_ends, gap_sizes = marks
        if not len(bad_ends) and not len(gap_ends):
            return []
        t = np.concatenate((self._time_of(bad_ends), self._time_of(gap_ends)))
        bad = np.concatenate((np.ones(len(bad_ends), np.int64), np.zeros(len(gap_ends), np.int64)))
        size = np.concatenate((np.zeros(len(bad_ends), np.int64), gap_sizes.astype(np.int64)))
        times, inverse = np.unique(t, return_inverse=True)
        bads = np.bincount(inverse, bad, len(times)).astype(np.int64)
        sizes = np.bincount(inverse, size, len(times)).astype(np.int64)
        return list(zip(times.tolist(), bads.tolist(), sizes.tolist(), strict=True))

    def _count(self, out: SampleBatch, consumed: int, added: int) -> None:
        """Add a chunk's counters; a garbage run across a chunk edge is one resync."""
        got, stats = out.stats, self.stats
        stats.bytes += added
        for name in ("frames", "samples", "checksum_errors", "skipped_bytes"):
            setattr(stats, name, getattr(stats, name) + getattr(got, name))
        stats.unknown_frames += got.unknown_frames
        stats.bad_quaternions += got.bad_quaternions
        span = out.frame_span
        first = span[0] if span is not None else consumed
        stats.resyncs += got.resyncs - int(first > 0 and self._in_garbage)
        if span is not None:
            self._in_garbage = consumed > span[1]
        elif consumed > 0:
            self._in_garbage = True


# --------------------------------------------------------------------------- frame selection


@dataclass
class Selection:
    """Frames a byte-by-byte scan accepts, and the counters it keeps on the way."""

    starts: np.ndarray
    ends: np.ndarray
    stats: ParserStats
    consumed: int  #: bytes the scan is done with (the rest waits for more data)
    #: where the counters grew: the end of each frame that failed its checksum, and the end
    #: and size of each run of skipped bytes
    bad_ends: np.ndarray | None = None
    gap_ends: np.ndarray | None = None
    gap_sizes: np.ndarray | None = None


def as_array(data) -> np.ndarray:
    return np.frombuffer(bytes(data) if not isinstance(data, bytes) else data, dtype=np.uint8)


def prefix_sums(arr: np.ndarray) -> np.ndarray:
    """S with S[k] = sum(arr[:k]) mod 256 (uint8), so sum(arr[a:b]) mod 256 = S[b] - S[a]."""
    out = np.zeros(len(arr) + 1, dtype=np.uint8)
    np.cumsum(arr, dtype=np.uint8, out=out[1:])
    return out


def window_sums(arr: np.ndarray, width: int) -> np.ndarray:
    """S (uint8) with S[i] = sum(arr[i:i + width]) mod 256, for i in 0 .. len(arr) - width.

    Sums of 2, 4, 8, ... bytes are built from each other by doubling (one wrapping uint8 add
    over the array each) and the powers of two in ``width`` added up: a few SIMD passes where
    a running sum (`prefix_sums`) goes byte by byte.
    """
    n = len(arr)
    m = n - width + 1
    if width < 1 or m <= 0:
        return np.zeros(max(m, 0), dtype=np.uint8)
    total = None
    level, size, shift = arr, 1, 0  # level[i] = sum(arr[i:i + size])
    while size <= width:
        if width & size:
            piece = level[shift : shift + m]
            total = piece.copy() if total is None else np.add(total, piece, out=total)
            shift += size
        if size * 2 > width:
            break
        level = level[:-size] + level[size:]
        size *= 2
    return total


def segment_sums(arr: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """sum(arr[a:b]) mod 256 (uint8) for each pair of ``starts``/``stops`` (a < b <= len(arr)).

    One `np.add.reduceat` over the segments (and the gaps between them, thrown away): it reads
    about the candidates' bytes once, a tenth of the cost of `prefix_sums` over all of ``arr``.
    """
    if not len(starts):
        return np.zeros(0, dtype=np.uint8)
    idx = np.empty(2 * len(starts), dtype=np.intp)
    idx[0::2], idx[1::2] = starts, stops
    if int(idx[1::2].max()) >= len(arr):  # a stop at the very end: reduceat needs an index
        arr = np.concatenate((arr, np.zeros(1, dtype=np.uint8)))
    return np.add.reduceat(arr, idx, dtype=np.uint8)[0::2]


def pair_positions(arr: np.ndarray, first: int, second: int | None = None) -> np.ndarray:
    """Positions p with arr[p] == first (and arr[p + 1] == second when given)."""
    if second is None:
        return np.flatnonzero(arr == first)
    if len(arr) < 2:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero((arr[:-1] == first) & (arr[1:] == second))


def select_frames(n, cand, ends, valid, waiting) -> Selection:
    """Resolve candidates as the streaming scan does.

    ``cand``: sorted positions where a complete candidate frame (header plausible, all bytes
    present) starts; ``ends``: their end positions; ``valid``: their checksum verdict (a failing
    one counts as a checksum error when the scan reaches it). ``waiting``: sorted positions where
    the scan would stop and wait for more bytes (a plausible header whose frame is incomplete).
    """
    cand = np.asarray(cand, dtype=np.int64)
    ends = np.asarray(ends, dtype=np.int64)
    vpos, vend = cand[valid], ends[valid]
    accepted = np.ones(len(vpos), dtype=bool)
    if len(vpos) > 1:
        if (vend[1:] >= vend[:-1]).all():  # fixed-size frames: ends already increase
            running = vend
        else:
            running = np.maximum.accumulate(vend)
        safe = np.empty(len(vpos), dtype=bool)
        safe[0] = True
        safe[1:] = vpos[1:] >= running[:-1]  # nothing earlier reaches over it: accepted for sure
        unsafe = np.flatnonzero(~safe)
        if unsafe.size:
            accepted[unsafe] = False
            if running is vend:  # ends increase: the furthest-reaching safe frame before an
                safe_at = np.flatnonzero(safe)  # unsafe one is the last safe one
                before = vend[safe_at[np.searchsorted(safe_at, unsafe) - 1]]
            else:
                before = np.maximum.accumulate(np.where(safe, vend, -1))[unsafe - 1]
            last_end = -1
            for i, reach in zip(unsafe.tolist(), before.tolist(), strict=True):
                bound = max(reach, last_end)
                if vpos[i] >= bound:
                    accepted[i] = True
                    last_end = int(vend[i])
    starts, stops = vpos[accepted], vend[accepted]
    stall = n
    waiting = np.asarray(waiting, dtype=np.int64)
    if waiting.size:
        uncovered = waiting[~_covered(waiting, starts, stops)]
        if uncovered.size:
            stall = int(uncovered[0])
            keep = int(np.searchsorted(starts, stall))  # starts are sorted
            starts, stops = starts[:keep], stops[:keep]
    bad, bad_end = cand[~valid], ends[~valid]
    early = bad < stall
    counted = ~_covered(bad[early], starts, stops)
    bad_ends = bad_end[early][counted]
    checksum_errors = len(bad_ends)
    gap_from = np.concatenate(([0], stops))
    gap_to = np.concatenate((starts, [stall]))
    gap = gap_to > gap_from
    if len(starts):
        framed = int((stops - starts).sum())
        resyncs = int(starts[0] > 0) + int(stall > stops[-1])
        resyncs += int(np.count_nonzero(starts[1:] > stops[:-1]))
    else:
        framed, resyncs = 0, int(stall > 0)
    stats = ParserStats(
        bytes=n,
        frames=len(starts),
        checksum_errors=checksum_errors,
        resyncs=resyncs,
        skipped_bytes=stall - framed,
    )
    return Selection(starts, stops, stats, stall, bad_ends, gap_to[gap], (gap_to - gap_from)[gap])


def chunk_fields(sel: Selection) -> dict:
    """The `SampleBatch` fields a `ChunkDecoder` needs from a selection (``consumed``,
    ``frame_span``)."""
    span = (int(sel.starts[0]), int(sel.ends[-1])) if len(sel.starts) else None
    marks = (sel.bad_ends, sel.gap_ends, sel.gap_sizes) if sel.bad_ends is not None else None
    return {"consumed": sel.consumed, "frame_span": span, "error_marks": marks}


def _covered(pos: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Which of ``pos`` fall inside one of the (sorted, disjoint) frames [starts, stops)."""
    if not len(starts) or not len(pos):
        return np.zeros(len(pos), dtype=bool)
    k = np.searchsorted(starts, pos, side="right") - 1
    return (k >= 0) & (pos < stops[np.maximum(k, 0)])


def rows(arr: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """(N, length) uint8 copy of the frames starting at ``starts`` (sorted).

    Frames follow each other back to back between the rare garbage: each such run is copied
    as one block (a reshape of the bytes), the odd frames by fancy indexing.
    """
    n = len(starts)
    if not n:
        return np.zeros((0, length), dtype=np.uint8)
    gaps = np.flatnonzero(np.diff(starts) != length) + 1  # where a run of frames breaks
    if len(gaps) > n // 16:  # mostly scattered frames: gather them one by one
        return np.lib.stride_tricks.sliding_window_view(arr, length)[starts]
    out = np.empty((n, length), dtype=np.uint8)
    bounds = [0, *gaps.tolist(), n]
    for a, b in itertools.pairwise(bounds):
        first = int(starts[a])
        out[a:b] = arr[first : first + (b - a) * length].reshape(b - a, length)
    return out


def field_view(block: np.ndarray, offset: int, dtype: str, count: int = 1) -> np.ndarray:
    """Column(s) of type ``dtype`` (e.g. '<i2') at byte ``offset`` of each row of ``block``."""
    size = np.dtype(dtype).itemsize * count
    cols = np.ascontiguousarray(block[:, offset : offset + size])
    out = cols.view(dtype)
    return out if count > 1 else out[:, 0]


# --------------------------------------------------------------------------- conversions


def zyx_to_quat(yaw, pitch, roll) -> np.ndarray:
    """(N, 4) q = Rz(yaw) Ry(pitch) Rx(roll), the vectorised twin of `conversions.zyx_to_quat`."""
    cy, sy = np.cos(yaw * 0.5), np.sin(yaw * 0.5)
    cp, sp = np.cos(pitch * 0.5), np.sin(pitch * 0.5)
    cr, sr = np.cos(roll * 0.5), np.sin(roll * 0.5)
    return np.column_stack(
        (
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        )
    )


def normalise(q: np.ndarray):
    """(unit q, norms, ok mask) as `Parser.unit_quaternion` decides row by row."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    norm = w * w
    norm += x * x
    norm += y * y
    norm += z * z
    np.sqrt(norm, out=norm)
    with np.errstate(invalid="ignore"):
        ok = (norm > 1e-9) & np.isfinite(norm)
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = q / norm[:, None]
    if ok.all():
        return unit, norm, ok
    return unit[ok], norm[ok], ok


def empty_batch(protocol: str, stats: ParserStats, **kw) -> SampleBatch:
    """A batch without samples (still carrying the counters)."""
    none = np.zeros(0, np.int64)
    return SampleBatch(protocol, np.zeros((0, 4)), np.zeros(0), none, stats=stats, ends=none, **kw)
