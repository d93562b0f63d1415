"""Vectorised decoding of Xsens Xbus logs (the batch path behind `XsensParser.decode_batch`)."""

from __future__ import annotations

import numpy as np

from orientbridge.protocols import batch
from orientbridge.protocols.conversions import DEG
from orientbridge.protocols.xsens.wire import (
    _COMPONENTS,
    ACCELERATION,
    EULER_ANGLES,
    FRAMES,
    MAGNETIC_FIELD,
    MAX_EXT_LEN,
    MTDATA2,
    PACKET_COUNTER,
    QUATERNION,
    RATE_OF_TURN,
    SAMPLE_TIME_FINE,
    STATUS_BYTE,
    STATUS_WORD,
    TEMPERATURE,
)

#: a configuration seen fewer times than this is decoded frame by frame
MIN_GROUP = 8
_VECTOR_FIELDS = {ACCELERATION: "accel", RATE_OF_TURN: "gyro", MAGNETIC_FIELD: "mag"}
_COLUMNS = ("seq", "device_t", "euler", "accel", "gyro", "mag", "temp_c", "status")


def find_frames(arr: np.ndarray, bus_id: int | None) -> tuple[batch.Selection, np.ndarray]:
    """Xbus frames the streaming scan accepts, and where each one's DATA starts."""
    n = len(arr)
    p = np.flatnonzero(arr == 0xFA)
    bid_ok = np.ones(len(p), dtype=bool)
    if bus_id is not None:
        has_bid = p + 1 < n
        bid_ok[has_bid] = arr[p[has_bid] + 1] == bus_id
    has4 = p + 4 <= n
    length = np.zeros(len(p), dtype=np.int64)
    length[has4] = arr[p[has4] + 3]
    ext = length == 0xFF
    has6 = ext & (p + 6 <= n)
    length[has6] = arr[p[has6] + 4].astype(np.int64) << 8 | arr[p[has6] + 5]
    start = p + np.where(ext, 6, 4)
    end = start + length + 1
    plausible = bid_ok & ~(has6 & (length > MAX_EXT_LEN))
    complete = plausible & has4 & (has6 | ~ext) & (end <= n)
    cand, cend = p[complete], end[complete]
    valid = batch.segment_sums(arr, cand + 1, cend) == 0
    sel = batch.select_frames(n, cand, cend, valid, p[plausible & ~complete])
    data_start = start[complete][valid]
    if len(sel.starts) != len(data_start):  # some valid candidates lie inside accepted frames
        data_start = data_start[np.searchsorted(cand[valid], sel.starts)]
    return sel, data_start


def decode(parser, arr: np.ndarray) -> batch.SampleBatch:
    """The batch of ``arr``, decoded for ``parser`` (an `XsensParser`: its bus id, counters and
    frame-by-frame decoder serve the frames that do not decode column-wise)."""
    sel, data_start = find_frames(arr, parser.bus_id)
    stats = sel.stats
    mids = arr[sel.starts + 2] if len(sel.starts) else np.zeros(0, np.uint8)
    parts = []
    is_mt = mids == MTDATA2
    if not is_mt.all():
        for k in np.flatnonzero(~is_mt).tolist():
            parser._message(int(mids[k]), arr[data_start[k] : sel.ends[k] - 1].tobytes())
        mt = np.flatnonzero(is_mt)
    else:
        mt = np.arange(len(mids))
    size = sel.ends[mt] - 1 - data_start[mt]
    normal = data_start[mt] - sel.starts[mt] == 4
    scalar = []
    if len(size) and normal.all() and (size == size[0]).all():  # one output configuration
        lengths, groups = [int(size[0])], [mt]
    else:
        lengths = np.unique(size[normal]).tolist()
        groups = [mt[normal & (size == length)] for length in lengths]
        scalar.extend(mt[~normal].tolist())
    for length, group in zip(lengths, groups, strict=True):
        part = (
            _columns(parser, arr, sel.starts[group], int(length))
            if len(group) >= MIN_GROUP
            else None
        )
        if part is None:
            scalar.extend(group.tolist())
        else:
            parts.append(part)
    if scalar:
        parts.append(_one_by_one(parser, arr, sel, data_start, sorted(scalar)))
    stats.unknown_frames += parser.stats.unknown_frames
    stats.bad_quaternions += parser.stats.bad_quaternions
    out = _merge(parser.name, parts, stats)
    stats.samples = len(out)
    for key, value in batch.chunk_fields(sel).items():
        setattr(out, key, value)
    return out


def _layout(payload: bytes):
    """[(data_id, value offset, size)] of an MTData2 payload, or None if unusable column-wise."""
    items, k = [], 0
    while k < len(payload):
        if k + 3 > len(payload):
            return None
        data_id = payload[k] << 8 | payload[k + 1]
        size = payload[k + 2]
        items.append((data_id, k + 3, size))
        k += 3 + size
    if k != len(payload) or len({d for d, _, _ in items}) != len(items):
        return None
    return items


def _floats(cols, data_id, size, count):
    """The floating values of one item, (N, count) float64, from ``cols`` (N, size) uint8 (a
    view into the frames' rows).

    Each component is converted from a 1-D view across the frames (numpy's loops then run
    over the frames, not over the few components of one frame)."""
    if count == 0 or size % count:
        return None
    width = size // count
    if width in (4, 8):
        if width == 4 and data_id & 0x3 == 1:
            kind = ">i4"
        else:
            kind = ">f4" if width == 4 else ">f8"
        values = np.empty((len(cols), count))
        for k in range(count):
            values[:, k] = cols[:, k * width : (k + 1) * width].view(kind)[:, 0]
        if kind == ">i4":
            values /= 1048576.0
        return values
    cols = np.ascontiguousarray(cols)
    if width == 6:
        parts = cols.reshape(len(cols), count, 6)
        frac = np.ascontiguousarray(parts[:, :, :4]).view(">u4")[:, :, 0]
        whole = np.ascontiguousarray(parts[:, :, 4:]).view(">i2")[:, :, 0]
        return whole + frac / 4294967296.0
    return None


def _uints(block, off, size):
    if not 1 <= size <= 8:
        return None
    if size in (1, 2, 4, 8):  # a 1-D view across the frames
        return block[:, off : off + size].view(f">u{size}")[:, 0].astype(np.int64)
    value = np.zeros(len(block), dtype=np.uint64)
    for k in range(size):
        value = value << np.uint64(8) | block[:, off + k].astype(np.uint64)
    return value.astype(np.int64)


def _columns(parser, arr, starts, length):
    """Column-wise decode of the frames at ``starts`` if they share the first one's layout."""
    items = _layout(arr[starts[0] + 4 : starts[0] + 4 + length].tobytes())
    if items is None:
        return None
    bases = {}
    for d, off, size in items:  # the first item of each type counts, as in the stream
        bases.setdefault(d & 0xFFF0, (d, off, size))
    if QUATERNION not in bases and EULER_ANGLES not in bases:
        return None  # e.g. rotation-matrix-only outputs: decoded frame by frame
    block = batch.rows(arr, starts + 4, length)  # the DATA of each frame
    for data_id, off, size in items:  # every frame has the first one's item headers
        ids = block[:, off - 3 : off - 1].view(">u2")[:, 0]  # 1-D views across the frames
        if not ((ids == data_id).all() and (block[:, off - 1] == size).all()):
            return None
    decoded = {}
    for base, (data_id, off, size) in bases.items():
        if base in _COMPONENTS:
            values = _floats(block[:, off : off + size], data_id, size, _COMPONENTS[base])
            if values is None:
                return None
        else:
            values = _uints(block, off, size)
        decoded[base] = (values, data_id & 0xC)
    ends = starts + length + 5
    if QUATERNION in decoded:
        q_raw, bits = decoded[QUATERNION]
    euler = None
    if EULER_ANGLES in decoded:
        e, e_bits = decoded[EULER_ANGLES]
        euler = e[:, [2, 1, 0]] * DEG
        if QUATERNION not in decoded:
            q_raw, bits = batch.zyx_to_quat(euler[:, 0], euler[:, 1], euler[:, 2]), e_bits
    q, norm, ok = batch.normalise(q_raw)
    every = bool(ok.all())
    parser.stats.bad_quaternions += 0 if every else int(np.count_nonzero(~ok))

    def rows_ok(values):
        return values if every else values[ok]

    world, body = FRAMES.get(bits, ("ENU", "FLU"))
    part = {"offsets": rows_ok(starts), "ends": rows_ok(ends), "q": q, "q_norm": norm,
            "frame": world, "body": body}  # fmt: skip
    if euler is not None:
        part["euler"] = rows_ok(euler)
    for base, key in _VECTOR_FIELDS.items():
        if base in decoded:
            part[key] = rows_ok(decoded[base][0])
    if TEMPERATURE in decoded:
        part["temp_c"] = rows_ok(decoded[TEMPERATURE][0][:, 0])
    if SAMPLE_TIME_FINE in decoded:
        part["device_t"] = rows_ok(decoded[SAMPLE_TIME_FINE][0]) / 10000.0
    if PACKET_COUNTER in decoded:
        part["seq"] = rows_ok(decoded[PACKET_COUNTER][0])
    status = decoded.get(STATUS_WORD, decoded.get(STATUS_BYTE))
    if status is not None:
        part["status"] = rows_ok(status[0])
    return part


def _one_by_one(parser, arr, sel, data_start, indices):
    """Frame-by-frame decode with the streaming decoder (odd layouts, extended frames)."""
    rows = []
    for k in indices:
        start, end = int(data_start[k]), int(sel.ends[k]) - 1
        sample = parser._mtdata2(arr, start, end, 0)
        if sample is not None:
            rows.append((int(sel.starts[k]), sample, int(sel.ends[k])))
    part = {
        "offsets": np.array([o for o, _, _ in rows], dtype=np.int64),
        "ends": np.array([e for _, _, e in rows], dtype=np.int64),
        "q": np.array([s.q for _, s, _ in rows], dtype=np.float64).reshape(-1, 4),
        "q_norm": np.array([s.q_norm for _, s, _ in rows], dtype=np.float64),
        "frame": [s.frame for _, s, _ in rows],
        "body": [s.body for _, s, _ in rows],
    }
    for key in _COLUMNS:
        values = [getattr(s, key) for _, s, _ in rows]
        if any(v is not None for v in values):
            part[key] = values
    return part


def _merge(name, parts, stats) -> batch.SampleBatch:
    """One batch, in stream order, from column parts (missing columns become NaN / -1)."""
    parts = [p for p in parts if len(p["offsets"])]
    if not parts:
        return batch.empty_batch(name, stats)
    if len(parts) == 1 and isinstance(parts[0]["frame"], str):  # one configuration: as is
        p = parts[0]
        euler = p.get("euler")
        return batch.SampleBatch(
            name, p["q"], p["q_norm"], p["offsets"], ends=p["ends"], frame=p["frame"],
            body=p["body"], seq=p.get("seq"), device_t=p.get("device_t"), euler=euler,
            euler_seq="ZYX" if euler is not None else None, accel=p.get("accel"),
            gyro=p.get("gyro"), mag=p.get("mag"), temp_c=p.get("temp_c"),
            status=p.get("status"), stats=stats,
        )  # fmt: skip
    offsets = np.concatenate([p["offsets"] for p in parts])
    order = np.argsort(offsets, kind="stable")
    total = len(offsets)

    def column(key, width, missing, dtype):
        if not any(key in p for p in parts):
            return None
        chunks = []
        for p in parts:
            count = len(p["offsets"])
            shape = (count, width) if width else (count,)
            if key not in p:
                chunks.append(np.full(shape, missing, dtype=dtype))
                continue
            values = p[key]
            if isinstance(values, list):
                values = [missing if v is None else v for v in values]
                values = [(missing,) * width if v is missing and width else v for v in values]
            chunks.append(np.asarray(values, dtype=dtype).reshape(shape))
        return np.concatenate(chunks)[order]

    def labels(key):
        return np.concatenate([
            np.full(len(p["offsets"]), p[key], dtype=object) if isinstance(p[key], str)
            else np.asarray(p[key], dtype=object) for p in parts
        ])[order]  # fmt: skip

    frames, bodies = labels("frame"), labels("body")
    uniform = total and (frames == frames[0]).all() and (bodies == bodies[0]).all()
    euler = column("euler", 3, np.nan, np.float64)
    return batch.SampleBatch(
        name,
        np.concatenate([p["q"] for p in parts])[order],
        np.concatenate([p["q_norm"] for p in parts])[order],
        offsets[order],
        ends=np.concatenate([p["ends"] for p in parts])[order],
        frame=frames[0] if uniform else frames,
        body=bodies[0] if uniform else bodies,
        seq=column("seq", 0, -1, np.int64),
        device_t=column("device_t", 0, np.nan, np.float64),
        euler=euler,
        euler_seq="ZYX" if euler is not None else None,
        accel=column("accel", 3, np.nan, np.float64),
        gyro=column("gyro", 3, np.nan, np.float64),
        mag=column("mag", 3, np.nan, np.float64),
        temp_c=column("temp_c", 0, np.nan, np.float64),
        status=column("status", 0, -1, np.int64),
        stats=stats,
    )
