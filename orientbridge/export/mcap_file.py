"""Export to MCAP that Foxglove opens without set-up (JSON messages, JSON Schema schemas).

Topics (log times = the recording's times, ns since the Unix epoch when the log header knows
its wall-clock start, else since the log started; a raw capture gets wire-time estimates):

- ``/orientbridge/tf``: ``foxglove.FrameTransform`` parent ``world`` -> child ``imu_link``,
  rotation x, y, z, w re-expressed in ROS REP-103 ENU (world) / FLU (body), zero translation:
  the 3D panel rotates anything attached to ``imu_link``;
- ``/orientbridge/pose``: ``foxglove.PoseInFrame`` with the same rotation (an axes marker);
- ``/orientbridge/imu``: the samples as their JSONL objects (``orientbridge.Sample``; q in the
  protocol's own frame, w first), for plots and the raw-message panel;
- ``/orientbridge/raw``: every serial chunk (``orientbridge.RawBytes``: direction rx/tx, base64
  data);
- ``/orientbridge/log``: ``foxglove.Log`` entries for the log's notes ("port gone") and for damage.

Foxglove recognises its schemas by exact name only; the field layout follows the published
foxglove schemas (timestamp {sec, nsec}, Vector3 {x, y, z}, Quaternion {x, y, z, w}).

The file is written record by record as the MCAP specification lays it out (header, schemas
and channels once, then zstd-compressed MCAP chunks of about `CHUNK_BYTES` of messages, each
with its message indexes, then metadata, the summary and the footer): the messages of a
chunk of the log are built from its arrays a slice at a time (`TEXT_ROWS` samples: their
texts are woven from constant text and column pieces, no per-message call is made) and put
in order by their positions, so memory stays bounded.
"""

from __future__ import annotations

import binascii
import functools
import json
from dataclasses import dataclass

import numpy as np

from orientbridge import __version__
from orientbridge.export.chunks import Chunk, LogChunks
from orientbridge.export.mcap_records import MESSAGE_HEAD_BYTES, McapFile
from orientbridge.export.writer import ChunkWriter, WriteOptions
from orientbridge.logs import DIRECTIONS, NOTE
from orientbridge.logs.base import KIND_CODES
from orientbridge.output.columns import jsonl_text, records_text, rows, weave
from orientbridge.output.records import sample_record

TOPIC_TF = "/orientbridge/tf"
TOPIC_POSE = "/orientbridge/pose"
TOPIC_IMU = "/orientbridge/imu"
TOPIC_RAW = "/orientbridge/raw"
TOPIC_LOG = "/orientbridge/log"

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
}
_VECTOR3 = {
    "type": "object",
    "title": "foxglove.Vector3",
    "properties": {a: {"type": "number"} for a in "xyz"},
}
_QUATERNION = {
    "type": "object",
    "title": "foxglove.Quaternion",
    "properties": {a: {"type": "number"} for a in "xyzw"},
}
FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VECTOR3,
        "rotation": _QUATERNION,
    },
}
POSE_IN_FRAME_SCHEMA = {
    "title": "foxglove.PoseInFrame",
    "description": "A timestamped pose for an object or reference frame in 3D space",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "pose": {
            "type": "object",
            "title": "foxglove.Pose",
            "properties": {"position": _VECTOR3, "orientation": _QUATERNION},
        },
    },
}
LOG_SCHEMA = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "level": {"type": "integer", "description": "1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
}
_VEC = {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3, "maxItems": 3}
SAMPLE_SCHEMA = {
    "title": "orientbridge.Sample",
    "description": "One IMU sample as orientbridge's JSONL object (q = w, x, y, z)",
    "type": "object",
    "required": ["protocol", "q", "t"],
    "properties": {
        "protocol": {"type": "string"},
        "q": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
        "t": {"type": ["number", "null"], "description": "s since the log started"},
        "seq": {"type": "integer"},
        "device_t": {"type": ["number", "null"], "description": "s, device clock"},
        "euler_deg": _VEC,
        "euler_seq": {"type": "string"},
        "accel": _VEC,
        "gyro": _VEC,
        "mag": _VEC,
        "temp_c": {"type": ["number", "null"]},
        "status": {"type": "integer"},
    },
}
RAW_SCHEMA = {
    "title": "orientbridge.RawBytes",
    "description": "Bytes as they crossed the serial port",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "direction": {"type": "string", "enum": ["rx", "tx"]},
        "length": {"type": "integer", "minimum": 0},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
}
LEVEL_INFO, LEVEL_WARNING = 2, 3


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


_ENCODE = json.JSONEncoder(separators=(",", ":"), allow_nan=False).encode


def _dumps(obj) -> bytes:
    return _ENCODE(obj).encode()


def enu_flu_quat(sample) -> tuple[float, float, float, float]:
    """The sample's orientation re-expressed in ENU (world) / FLU (body), (w, x, y, z)."""
    from orientbridge.protocols.frames import to_ros_enu_flu

    return tuple(float(c) for c in to_ros_enu_flu(sample).q)


def enu_flu_quats(q: np.ndarray, frame, body) -> np.ndarray:
    """(N, 4) orientations re-expressed in ENU / FLU, w >= 0 where converted: the array twin of
    `orientbridge.protocols.frames.to_ros_enu_flu`, the same floats to the last bit."""
    from orientbridge.protocols.frames import frame_quat

    n = len(q)
    frames = np.broadcast_to(np.asarray(frame, dtype=object), (n,))
    bodies = np.broadcast_to(np.asarray(body, dtype=object), (n,))
    out = q.copy()
    if isinstance(frame, str) and isinstance(body, str):
        pairs = {(frame, body)}
    else:
        pairs = set(zip(frames.tolist(), bodies.tolist(), strict=True))
    for fr, bo in pairs:
        if fr.upper() == "ENU" and bo.upper() == "FLU":
            continue
        rows_at = (frames == fr) & (bodies == bo)
        world = frame_quat(fr, world=True)
        b = frame_quat(bo, world=False)
        qw, qx, qy, qz = (q[rows_at, k] for k in range(4))
        pw, px, py, pz = world
        # world * q, then * conj(body), in the scalar code's order of operations
        aw = pw * qw - px * qx - py * qy - pz * qz
        ax = pw * qx + px * qw + py * qz - pz * qy
        ay = pw * qy - px * qz + py * qw + pz * qx
        az = pw * qz + px * qy - py * qx + pz * qw
        bw, bx, by, bz = b[0], -b[1], -b[2], -b[3]
        w = aw * bw - ax * bx - ay * by - az * bz
        x = aw * bx + ax * bw + ay * bz - az * by
        y = aw * by - ax * bz + ay * bw + az * bx
        z = aw * bz + ax * by - ay * bx + az * bw
        norm = np.sqrt(w * w + x * x + y * y + z * z)
        norm = np.where(w < 0, -norm, norm)
        out[rows_at] = np.column_stack((w / norm, x / norm, y / norm, z / norm))
    return out


# --------------------------------------------------------------------------- the writer

#: Uncompressed bytes of messages per MCAP chunk (what readers seek by and decompress at once).
CHUNK_BYTES = 1 << 20
#: Samples made into messages at a time.
SAMPLES_AT_ONCE = 8192
#: Samples whose texts are made at once: the pieces of about a thousand stay in the CPU's
#: caches while they are joined and split (the tf/pose texts of 8192 at once take ~1.5x as
#: long, and the JSON Lines split ~1.4x).
TEXT_ROWS = 1024
TOPICS = (TOPIC_TF, TOPIC_POSE, TOPIC_IMU, TOPIC_RAW, TOPIC_LOG)
SCHEMAS = (FRAME_TRANSFORM_SCHEMA, POSE_IN_FRAME_SCHEMA, SAMPLE_SCHEMA, RAW_SCHEMA, LOG_SCHEMA)


#: the RawBytes message's constant text around its sec, nsec, direction, length and data, as
#: the JSON encoder writes its dict
_RAW_TEXTS = (
    b'{"timestamp":{"sec":', b',"nsec":', b'},"direction":"', b'","length":', b',"data":"',
    b'"}\n',
)  # fmt: skip
_DIRECTION_TEXT = np.array([d.encode() for d in DIRECTIONS], dtype=object)  #: by KIND_CODES
_BASE64 = functools.partial(binascii.b2a_base64, newline=False)


def _raw_messages(ns: np.ndarray, kinds: np.ndarray, lengths: np.ndarray, datas) -> list[bytes]:
    """The RawBytes messages of serial records (log times, `KIND_CODES`, byte counts, bytes),
    woven from `_RAW_TEXTS` and the columns' pieces `TEXT_ROWS` at a time (each message ends
    in a newline, which JSON text holds nowhere else: the lines are the messages)."""
    out: list[bytes] = []
    for a in range(0, len(ns), TEXT_ROWS):
        at, b = ns[a : a + TEXT_ROWS], a + TEXT_ROWS
        cols = [
            *_stamp_columns(at), _DIRECTION_TEXT[kinds[a:b]].tolist(), rows(lengths[a:b]),
            list(map(_BASE64, datas[a:b])),
        ]  # fmt: skip
        out += _woven(len(at), _RAW_TEXTS, cols)
    return out


def _stamp_columns(ns: np.ndarray) -> list[list[bytes]]:
    """The sec and nsec texts of log times ``ns`` (ns since the Unix epoch)."""
    return [rows(ns // 1_000_000_000), rows(ns % 1_000_000_000)]


def _woven(n: int, texts: tuple[bytes, ...], cols: list[list[bytes]]) -> list[bytes]:
    """The ``n`` messages woven from the constant ``texts`` around the columns' pieces. The
    last text of each message ends in a newline, which JSON text holds nowhere else: the
    lines are the messages."""
    parts: list = [texts[0]]
    for col, text in zip(cols, texts[1:], strict=True):
        parts += [col, text]
    return b"".join(weave(n, parts)).split(b"\n")[:-1]


@dataclass
class Events:
    """Messages of raw records, notes and damage: log times (ns), channels, messages."""

    ns: np.ndarray
    channels: np.ndarray
    messages: list[bytes]

    @classmethod
    def none(cls) -> Events:
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), [])

    def __len__(self) -> int:
        return len(self.ns)

    def split(self, k: int) -> tuple[Events, Events]:
        """The first ``k`` events and the rest."""
        return (
            Events(self.ns[:k], self.channels[:k], self.messages[:k]),
            Events(self.ns[k:], self.channels[k:], self.messages[k:]),
        )

    def __add__(self, later: Events) -> Events:
        """These events and ``later`` ones in time order (these first at equal times)."""
        if not len(self) or not len(later):
            return later if not len(self) else self
        ns = np.concatenate((self.ns, later.ns))
        channels = np.concatenate((self.channels, later.channels))
        messages = self.messages + later.messages
        if (ns[1:] >= ns[:-1]).all():
            return Events(ns, channels, messages)
        order = np.argsort(ns, kind="stable")
        return Events(ns[order], channels[order], [messages[k] for k in order.tolist()])


class McapWriter(ChunkWriter):
    """The log as MCAP for Foxglove (see the module docstring), chunk by chunk."""

    extra, extra_module = "mcap", "mcap"  # the extra brings zstandard, which this uses
    wants_records = True

    def __init__(self, out: str, log: LogChunks, options: WriteOptions):
        super().__init__(out, log, options)
        self._stream = open(out, "wb")  # noqa: SIM115 (closed in close)
        self.file = McapFile(self._stream, f"orientbridge {__version__}")
        for k, (topic, schema) in enumerate(zip(TOPICS, SCHEMAS, strict=True)):
            self.file.schema(k + 1, schema["title"], _dumps(schema))
            self.file.channel(k, k + 1, topic)
        parent = json.dumps(options.parent_frame).encode()
        child = json.dumps(options.child_frame).encode()
        stamp = b'{"timestamp":{"sec":'
        rotation = (b',"y":', b',"z":', b',"w":')
        #: the constant text of a sample's FrameTransform and PoseInFrame messages, one after
        #: the other and each ending in a newline, around their sec, nsec, x, y, z and w (in
        #: this order), as the JSON encoder writes their dicts
        self._pair = (
            stamp, b',"nsec":', b'},"parent_frame_id":' + parent + b',"child_frame_id":' + child
            + b',"translation":{"x":0.0,"y":0.0,"z":0.0},"rotation":{"x":', *rotation,
            b"}}\n" + stamp, b',"nsec":', b'},"frame_id":' + parent
            + b',"pose":{"position":{"x":0.0,"y":0.0,"z":0.0},"orientation":{"x":', *rotation,
            b"}}}\n",
        )  # fmt: skip

        # messages not written yet: samples at the latest time read (a record read later at
        # that time goes before them), and the records placed after those samples
        self._held_ns = np.zeros(0, dtype=np.int64)
        self._held: list[bytes] = []  # 3 messages per held sample
        self._held_events = Events.none()

    def write(self, chunk: Chunk) -> None:
        events = self._events(chunk)
        n = len(chunk)
        # a few thousand samples at a time: three messages each, held as bytes until they
        # are written, would otherwise take memory after the chunk's size (small frames: 100 MB)
        ns = self.log.absolute_ns(chunk.t_ns.astype(np.int64))
        batch = chunk.as_batch(self.log.protocol) if n else None
        if batch is not None:
            q = enu_flu_quats(batch.q, batch.frame, batch.body)
        else:
            q = np.array([enu_flu_quat(s) for s in chunk.samples or []], dtype=np.float64)
        t = chunk.seconds()  # the /imu messages' JSON Lines t (None when untimed)
        for a in range(0, max(n, 1), SAMPLES_AT_ONCE):
            b = min(a + SAMPLES_AT_ONCE, n)
            now, events = events, Events.none()
            if b < n:  # an event after this part's last sample goes with a later part
                now, events = now.split(int(np.searchsorted(now.ns, ns[b - 1], side="right")))
            self._flush(ns[a:b], self._sample_messages(chunk, batch, q, ns, t, a, b), now, False)
        self.rows += n

    def _sample_messages(self, chunk: Chunk, batch, q, ns, t, a: int, b: int) -> list[bytes]:
        """The [tf, pose, imu] messages of samples ``a`` to ``b - 1`` of ``chunk`` (its batch
        or None, orientations in ENU/FLU, log times and `Chunk.seconds`), made `TEXT_ROWS` at
        a time."""
        out: list[bytes] = [b""] * (3 * (b - a))
        for c in range(a, b, TEXT_ROWS):
            part = slice(c, min(b, c + TEXT_ROWS))
            times = None if t is None else t[part]
            if batch is not None:
                imu = jsonl_text(batch.take(part), times)
            else:
                samples = chunk.samples[part]
                times = [None] * len(samples) if times is None else times.tolist()
                pairs = zip(samples, times, strict=True)
                imu = records_text([sample_record(s, x) for s, x in pairs])
            pair = self._tf_pose(ns[part], q[part])
            at = 3 * (c - a)
            end = at + 3 * len(pair) // 2
            out[at:end:3], out[at + 1 : end : 3] = pair[0::2], pair[1::2]
            out[at + 2 : end : 3] = imu.split(b"\n")[:-1]
        return out

    def _tf_pose(self, ns: np.ndarray, q: np.ndarray) -> list[bytes]:
        """The FrameTransform and PoseInFrame messages of samples at log times ``ns`` with
        orientations ``q`` (ENU/FLU, w first), alternating: both messages of a sample are
        woven at once from the same pieces. Each ends in a newline, which JSON text holds
        nowhere else: the lines are the messages."""
        cols = _stamp_columns(ns) + [rows(q[:, k]) for k in (1, 2, 3, 0)]
        return _woven(len(ns), self._pair, cols + cols)

    def _flush(self, ns: np.ndarray, messages: list[bytes], events: Events, final: bool) -> None:
        """Write what is settled of the held and the new messages; hold the rest.

        A record goes before the first sample at or after its time (the order of the samples
        and records of the whole log): samples at the latest time read wait, since a record
        read next may share that time."""
        ns = np.concatenate((self._held_ns, ns))
        messages = self._held + messages
        events = self._held_events + events
        n = len(ns)
        place = np.searchsorted(ns, events.ns, side="left")  # the sample each event precedes
        settled = n
        if not final:
            settled = int(np.searchsorted(ns, self.log.absolute_ns(self.log.read_ns), "left"))
        go = len(events) if settled == n else int(np.searchsorted(place, settled, "left"))
        now, self._held_events = events.split(go)
        self._held_ns, self._held = ns[settled:], messages[3 * settled :]
        place, m = place[: len(now)], len(now)
        # where each message goes: sample i's three after the events placed up to sample i
        first = 3 * np.arange(settled) + np.searchsorted(place, np.arange(settled), "right")
        at = 3 * place + np.arange(m)
        channels = np.empty(3 * settled + m, dtype=np.int64)
        times = np.empty(3 * settled + m, dtype=np.int64)
        for k in range(3):
            channels[first + k], times[first + k] = k, ns[:settled]
        channels[at], times[at] = now.channels, now.ns
        if m:
            every = np.empty(len(times), dtype=object)
            for k in range(3):
                every[first + k] = messages[k : 3 * settled : 3]
            every[at] = now.messages
            ordered = every.tolist()
        else:
            ordered = messages[: 3 * settled]
        if not ordered:
            return
        lengths = np.fromiter(map(len, ordered), dtype=np.int64, count=len(ordered))
        ends = np.cumsum(lengths + MESSAGE_HEAD_BYTES)
        count = -(-int(ends[-1]) // CHUNK_BYTES)  # MCAP chunks of about CHUNK_BYTES, even
        cuts = np.searchsorted(ends, np.arange(1, count) * (ends[-1] / count), "left") + 1
        for a, b in zip([0, *cuts.tolist()], [*cuts.tolist(), len(ordered)], strict=True):
            if a < b:
                self.file.chunk(channels[a:b], times[a:b], ordered[a:b], lengths[a:b])

    def _events(self, chunk: Chunk) -> Events:
        """The messages of the chunk's raw records and notes, in time order (records of the
        same time in file order)."""
        if not chunk.blocks:
            return Events.none()
        log = self.log
        ns = log.absolute_ns(np.concatenate([at for at, _ in chunk.blocks]).astype(np.int64))
        kinds = np.concatenate([b.kinds for _, b in chunk.blocks])
        # every record's bytes, as (start, stop) in its block's data, block by block
        datas, starts, stops = [], [], []
        for _, block in chunk.blocks:
            bounds = block.bounds.tolist()
            datas.append(block.data)
            starts.append(bounds[:-1])
            stops.append(bounds[1:])
        messages = np.empty(len(ns), dtype=object)
        channels = np.where(kinds == KIND_CODES[NOTE], 4, 3).astype(np.int64)
        raw = np.flatnonzero(kinds != KIND_CODES[NOTE])
        pieces = [
            piece for data, a, b in zip(datas, starts, stops, strict=True)
            for piece in map(data.__getitem__, map(slice, a, b))
        ]  # fmt: skip
        if len(raw):
            picked = pieces if len(raw) == len(ns) else [pieces[k] for k in raw.tolist()]
            lengths = np.concatenate([np.diff(b.bounds) for _, b in chunk.blocks])[raw]
            messages[raw] = _raw_messages(ns[raw], kinds[raw], lengths, picked)
        for k in np.flatnonzero(kinds == KIND_CODES[NOTE]).tolist():
            message = {
                "timestamp": _stamp(int(ns[k])),
                "level": LEVEL_INFO,
                "message": pieces[k].decode("utf-8", "replace"),
                "name": "orientbridge.log",
                "file": log.path,
                "line": 0,
            }
            messages[k] = _dumps(message)
        if (ns[1:] >= ns[:-1]).all():
            return Events(ns, channels, messages.tolist())
        order = np.argsort(ns, kind="stable")
        return Events(ns[order], channels[order], messages[order].tolist())

    def close(self) -> dict[str, int]:
        try:
            self._finish()
        finally:  # the file is closed even when the last writes fail (a full disk)
            self._stream.close()
        counts = self.file.counts
        return {topic: counts[k] for k, topic in enumerate(TOPICS)}

    def _finish(self) -> None:
        """The held messages, the damage messages, the metadata and the summary."""
        log = self.log
        end = log.absolute_ns(log.duration_ns)
        damage = []
        for item in log.damage:
            message = {
                "timestamp": _stamp(end),
                "level": LEVEL_WARNING,
                "name": "orientbridge.log",
                "message": f"damaged: {item}",
                "file": log.path,
                "line": 0,
            }
            damage.append(_dumps(message))
        events = Events(np.full(len(damage), end, np.int64), np.full(len(damage), 4), damage)
        self._flush(np.zeros(0, dtype=np.int64), [], events, final=True)
        self.file.add_metadata(
            "orientbridge",
            {
                "source": log.path,
                "protocol": log.protocol,
                "timed": str(log.timed).lower(),
                "baud": str(log.baud),
                "start_wall": log.header.start_wall or "",
                "frames": f"tf/pose: {self.options.parent_frame} (ENU) -> "
                f"{self.options.child_frame} (FLU); imu: the protocol's own frame, q = w, x, y, z",
                "damage": "; ".join(str(d) for d in log.damage),
                **{f"stats.{k}": str(v) for k, v in log.stats.as_dict().items()},
            },
        )
        self.file.finish()
