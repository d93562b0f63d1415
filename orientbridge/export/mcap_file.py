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
and channels once, then per chunk of the log one zstd-compressed MCAP chunk with its message
indexes, then metadata, the summary and the footer): the messages of a chunk are built from
its arrays at once, so memory stays bounded and no per-message call is made.
"""

from __future__ import annotations

import base64
import json
import struct
import zlib
from typing import BinaryIO

import numpy as np

from orientbridge import __version__
from orientbridge.export.chunks import Chunk, LogChunks
from orientbridge.export.writer import ChunkWriter, WriteOptions
from orientbridge.extras import require
from orientbridge.logs import NOTE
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


# --------------------------------------------------------------------------- MCAP records

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 7, 8, 11, 12
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 13, 14, 15
_MESSAGE_HEAD = np.dtype(
    [("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"), ("log", "<u8"),
     ("pub", "<u8")]
)  # fmt: skip
_HEAD_BYTES = np.dtype((np.void, _MESSAGE_HEAD.itemsize))


def _string(text: str) -> bytes:
    raw = text.encode("utf-8")
    return struct.pack("<I", len(raw)) + raw


def _map(entries: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in entries.items())
    return struct.pack("<I", len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def messages_blob(channels, sequences, times, datas: list[bytes]) -> tuple[bytes, np.ndarray]:
    """The Message records of one chunk in order, and where each starts in the blob."""
    n = len(datas)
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
        self._zstd = zstd.ZstdCompressor(level=1)  # 2-3x the speed of the default level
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

    def chunk(self, channels: np.ndarray, times: np.ndarray, datas: list[bytes]) -> None:
        """One chunk of messages (in this order); sequences count per channel."""
        if not datas:
            return
        sequences = np.empty(len(datas), dtype=np.int64)
        for cid in np.unique(channels).tolist():
            mine = channels == cid
            count = int(np.count_nonzero(mine))
            sequences[mine] = np.arange(self.counts[cid], self.counts[cid] + count)
            self.counts[cid] += count
        blob, starts = messages_blob(channels, sequences & 0xFFFFFFFF, times, datas)
        lo, hi = int(times.min()), int(times.max())
        packed = self._zstd.compress(blob)
        body = struct.pack("<QQQI", lo, hi, len(blob), zlib.crc32(blob)) + _string("zstd")
        record = _record(OP_CHUNK, body + struct.pack("<Q", len(packed)) + packed)
        chunk_start = self.pos
        self._emit(record)
        index_start = self.pos
        offsets = {}
        for cid in np.unique(channels).tolist():
            mine = channels == cid
            entries = np.empty(int(np.count_nonzero(mine)), dtype=[("t", "<u8"), ("o", "<u8")])
            entries["t"], entries["o"] = times[mine], starts[mine]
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


# --------------------------------------------------------------------------- the writer

#: Messages per MCAP chunk (about 1 MB uncompressed: what readers seek by).
MESSAGES_PER_CHUNK = 4096
TOPICS = (TOPIC_TF, TOPIC_POSE, TOPIC_IMU, TOPIC_RAW, TOPIC_LOG)
SCHEMAS = (FRAME_TRANSFORM_SCHEMA, POSE_IN_FRAME_SCHEMA, SAMPLE_SCHEMA, RAW_SCHEMA, LOG_SCHEMA)


#: the RawBytes message, as the JSON encoder writes its dict
_RAW_TEMPLATE = b'{"timestamp":{"sec":%s,"nsec":%s},"direction":"%s","length":%s,"data":"%s"}'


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
        stamp = (b'{"timestamp":{"sec":', b',"nsec":')  # then the pieces of sec and nsec
        #: the constant text of the FrameTransform and PoseInFrame messages around their
        #: sec, nsec, x, y, z and w (in this order), as the JSON encoder writes their dicts
        self._tf = (
            *stamp, b'},"parent_frame_id":' + parent + b',"child_frame_id":' + child
            + b',"translation":{"x":0.0,"y":0.0,"z":0.0},"rotation":{"x":',
            b',"y":', b',"z":', b',"w":', b"}}\n",
        )  # fmt: skip
        self._pose = (
            *stamp, b'},"frame_id":' + parent
            + b',"pose":{"position":{"x":0.0,"y":0.0,"z":0.0},"orientation":{"x":',
            b',"y":', b',"z":', b',"w":', b"}}}\n",
        )  # fmt: skip

        # messages not written yet: samples at the latest time read (a record read later at
        # that time goes before them), and the records placed before those samples
        self._held_ns = np.zeros(0, dtype=np.int64)
        self._held: list[bytes] = []  # 3 messages per held sample
        self._held_events: list[tuple[int, int, bytes]] = []

    def write(self, chunk: Chunk) -> None:
        ns, messages = self._sample_messages(chunk)
        self._flush(ns, messages, self._events(chunk), final=False)
        self.rows += len(chunk)

    def _sample_messages(self, chunk: Chunk) -> tuple[np.ndarray, list[bytes]]:
        """(log time ns, [tf, pose, imu] messages) of the chunk's samples."""
        log = self.log
        n = len(chunk)
        ns = log.absolute_ns(chunk.t_ns.astype(np.int64))
        if not n:
            return ns, []
        batch = chunk.as_batch(log.protocol)
        if batch is not None:
            q = enu_flu_quats(batch.q, batch.frame, batch.body)
            imu = jsonl_text(batch, chunk.seconds()).split(b"\n")[:-1]
        else:
            samples = chunk.samples
            q = np.array([enu_flu_quat(s) for s in samples], dtype=np.float64)
            t = chunk.seconds()
            times = [None] * n if t is None else t.tolist()
            records = [sample_record(s, x) for s, x in zip(samples, times, strict=True)]
            imu = records_text(records).split(b"\n")[:-1]
        cols = [rows(ns // 1_000_000_000), rows(ns % 1_000_000_000)]
        cols += [rows(q[:, k]) for k in (1, 2, 3, 0)]
        tf, pose = (self._messages(n, texts, cols) for texts in (self._tf, self._pose))
        out: list[bytes] = [b""] * (3 * n)
        out[0::3], out[1::3], out[2::3] = tf, pose, imu
        return ns, out

    @staticmethod
    def _messages(n: int, texts: tuple[bytes, ...], cols: list[list[bytes]]) -> list[bytes]:
        """The n messages woven from constant ``texts`` and the columns' pieces (each text
        ends in a newline, which JSON text holds nowhere else: the lines are the messages)."""
        parts: list = [texts[0]]
        for col, text in zip(cols, texts[1:], strict=True):
            parts += [col, text]
        return b"".join(weave(n, parts)).split(b"\n")[:-1]

    def _flush(self, ns, messages, events, final: bool) -> None:
        """Write what is settled of the held and the new messages; hold the rest.

        A record goes before the first sample at or after its time (the order of the samples
        and records of the whole log): samples at the latest time read wait, since a record
        read next may share that time."""
        ns = np.concatenate((self._held_ns, ns))
        messages = self._held + messages
        events = sorted(self._held_events + events, key=lambda e: e[0])
        n = len(ns)
        ev_times = np.array([e[0] for e in events], dtype=np.int64)
        place = np.searchsorted(ns, ev_times, side="left")
        frontier = self.log.absolute_ns(self.log.read_ns)
        settled = n if final else int(np.searchsorted(ns, frontier, side="left"))
        if settled < n:
            go = place < settled
            self._held_events = [e for e, g in zip(events, go.tolist(), strict=True) if not g]
            events = [e for e, g in zip(events, go.tolist(), strict=True) if g]
            place = place[go]
            ev_times = ev_times[go]
        else:
            self._held_events = []
        self._held_ns, self._held = ns[settled:], messages[3 * settled :]
        ns, messages = ns[:settled], messages[: 3 * settled]
        keys = np.concatenate((np.repeat(np.arange(settled), 3), place))
        kinds = np.concatenate((np.ones(3 * settled, np.int8), np.zeros(len(events), np.int8)))
        order = np.lexsort((np.arange(len(keys)), kinds, keys))
        channels = np.concatenate(
            (np.tile(np.array([0, 1, 2], dtype=np.int64), settled),
             np.array([e[1] for e in events], dtype=np.int64))
        )  # fmt: skip
        times = np.concatenate((np.repeat(ns, 3), ev_times))
        every = np.array(messages + [e[2] for e in events], dtype=object)
        for k in range(0, len(order), MESSAGES_PER_CHUNK):  # MCAP chunks of about 1 MB
            part = order[k : k + MESSAGES_PER_CHUNK]
            self.file.chunk(channels[part], times[part], every[part].tolist())

    def _events(self, chunk: Chunk) -> list[tuple[int, int, bytes]]:
        """(log time ns, channel, message) of the chunk's raw records and notes, in time order
        (records of the same time in file order)."""
        log = self.log
        records = chunk.records
        if not records:
            return []
        ns = log.absolute_ns(np.array([at for at, _ in records], dtype=np.int64))
        messages: list[bytes] = [b""] * len(records)
        channels = [3] * len(records)
        raw = [k for k, (_, r) in enumerate(records) if r.direction != NOTE]
        if raw:
            at = ns[raw]
            sec, nsec = rows(at // 1_000_000_000), rows(at % 1_000_000_000)
            picked = [records[k][1] for k in raw]
            lengths = rows(np.array([len(r.data) for r in picked], dtype=np.int64))
            b64 = base64.b64encode
            parts = zip(
                sec, nsec, [r.direction.encode() for r in picked], lengths,
                [b64(r.data) for r in picked], strict=True,
            )  # fmt: skip
            for k, text in zip(raw, map(_RAW_TEMPLATE.__mod__, parts), strict=True):
                messages[k] = text
        for k, (_, record) in enumerate(records):
            if record.direction != NOTE:
                continue
            message = {
                "timestamp": _stamp(int(ns[k])),
                "level": LEVEL_INFO,
                "message": record.data.decode("utf-8", "replace"),
                "name": "orientbridge.log",
                "file": log.path,
                "line": 0,
            }
            messages[k], channels[k] = _dumps(message), 4
        order = np.argsort(ns, kind="stable").tolist()
        times = ns.tolist()
        return [(times[k], channels[k], messages[k]) for k in order]

    def close(self) -> dict[str, int]:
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
            damage.append((end, 4, _dumps(message)))
        self._flush(np.zeros(0, dtype=np.int64), [], damage, final=True)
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
        self._stream.close()
        counts = self.file.counts
        return {topic: counts[k] for k, topic in enumerate(TOPICS)}
