"""Receive samples published over Zenoh, as a `SampleReader`-like source (``read(timeout)``).

Each payload is a sample's JSONL object. It becomes a `Sample` again: ``q`` (w, x, y, z) as
sent, ``euler`` back in radians, and ``frame``/``body`` from the protocol's parser class when
that protocol is registered here (ENU/FLU otherwise). ``t_ns`` is the sender's ``t`` (ns since
its stream started) or, when it sent none, the local monotonic arrival time. The payload, the
sender's ``t`` and the key are kept in ``sample.extra`` (``payload``, ``t``, ``key``), so a
listener can print exactly what arrived. Malformed payloads are counted
(``stats.unknown_frames``) and skipped.
"""

from __future__ import annotations

import json
import math
import queue
import time

from orientbridge.extras import require
from orientbridge.net.zenoh.session import DEFAULT_LISTEN_KEY, SessionOptions
from orientbridge.protocols import ParserStats, Sample, get_protocol

#: Samples held for a reader that falls behind; older ones are dropped past this (counted).
QUEUE_SIZE = 100_000


def _real(value) -> float | None:
    """``value`` as a float if it is a JSON number (not a bool) that fits one, else None."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        return float(value)
    except OverflowError:  # an integer beyond any float
        return None


def _vec(value, name: str):
    if value is None:
        return None
    cells = value if isinstance(value, list) and len(value) == 3 else ()
    out = tuple(math.nan if c is None else _real(c) for c in cells)
    if len(out) != 3 or None in out:
        raise ValueError(f"{name} must be a list of 3 numbers")
    return out


def _optional_real(rec: dict, name: str) -> float | None:
    value = rec.get(name)
    if value is None:
        return None
    number = _real(value)
    if number is None:
        raise ValueError(f"{name} must be a number or null")
    return number


def _frames(protocol: str) -> tuple[str, str]:
    try:
        cls = get_protocol(protocol)
    except (KeyError, ValueError, LookupError):
        return "ENU", "FLU"
    return cls.frame, cls.body


def decode_payload(payload: bytes, key: str = "", arrival_ns: int | None = None) -> Sample:
    """The `Sample` of one published JSONL object; ValueError when it is not one."""
    try:
        rec = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"not JSON: {exc}") from None
    if not isinstance(rec, dict):
        raise ValueError("not a JSON object")
    protocol, q, t = rec.get("protocol"), rec.get("q"), rec.get("t")
    if not isinstance(protocol, str):
        raise ValueError("no protocol name")
    q = [_real(c) for c in q] if isinstance(q, list) else []
    if len(q) != 4 or None in q:
        raise ValueError("q must be a list of 4 numbers (w, x, y, z)")
    norm = math.sqrt(sum(c * c for c in q))
    if not (math.isfinite(norm) and abs(norm - 1.0) < 1e-3):
        raise ValueError(f"q is not a unit quaternion (norm {norm:g})")
    if t is not None:
        t = _real(t)
        if t is None or not math.isfinite(t * 1e9):
            raise ValueError("t must be a number of seconds or null")
    euler = _vec(rec.get("euler_deg"), "euler_deg")
    frame, body = _frames(protocol)
    t_ns = round(t * 1e9) if t is not None else (arrival_ns or time.monotonic_ns())
    seq, status = rec.get("seq"), rec.get("status")
    return Sample(
        protocol,
        tuple(c / norm for c in q),
        t_ns,
        frame=frame,
        body=body,
        device_t=_optional_real(rec, "device_t"),
        seq=int(seq) if isinstance(seq, int) else None,
        euler=None if euler is None else tuple(math.radians(a) for a in euler),
        euler_seq=rec.get("euler_seq") if euler is not None else None,
        accel=_vec(rec.get("accel"), "accel"),
        gyro=_vec(rec.get("gyro"), "gyro"),
        mag=_vec(rec.get("mag"), "mag"),
        temp_c=_optional_real(rec, "temp_c"),
        status=int(status) if isinstance(status, int) else None,
        extra={"payload": bytes(payload), "t": t, "key": key},
    )


class ZenohSource:
    """Samples published on the key expression ``key`` (default every protocol's IMU key).

    Like `orientbridge.streaming.SampleReader`: ``read(timeout) -> list[Sample]`` ([] on
    timeout), ``stats`` (samples/frames received, bytes, ``unknown_frames`` = malformed
    payloads), ``seconds(sample)``, a context manager. It never ends by itself (``finished``
    stays False) and a publisher that goes away only means no samples for a while.
    ``dropped`` counts samples lost because the reader fell ``QUEUE_SIZE`` behind.
    """

    finished = False
    recorder = None

    def __init__(self, key: str | None = None, options: SessionOptions | None = None):
        require("zenoh", "zenoh", "Zenoh listening")
        self.key = key or DEFAULT_LISTEN_KEY
        self.url = f"zenoh:{self.key}"
        self.options = options or SessionOptions()
        self.stats = ParserStats()
        self.dropped = 0
        self.last_error: str | None = None
        self.protocol: str | None = None
        self._queue: queue.Queue = queue.Queue(QUEUE_SIZE)
        self.session = self.options.open()
        self.subscriber = self.session.declare_subscriber(self.key, self._on_sample)

    def _on_sample(self, zsample) -> None:  # runs on a Zenoh thread
        payload = zsample.payload.to_bytes()
        item = (payload, str(zsample.key_expr), time.monotonic_ns())
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    def read(self, timeout: float = 1.0) -> list[Sample]:
        """Samples that arrived, waiting up to ``timeout`` s for the first one."""
        out: list[Sample] = []
        try:
            item = self._queue.get(timeout=max(timeout, 0.0)) if timeout > 0 else None
        except queue.Empty:
            return out
        while True:
            if item is not None:
                self._decode(item, out)
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return out

    def _decode(self, item, out: list[Sample]) -> None:
        payload, key, arrival = item
        self.stats.bytes += len(payload)
        try:
            sample = decode_payload(payload, key, arrival)
        except ValueError as exc:
            self.stats.unknown_frames += 1
            self.last_error = f"{key}: {exc}"
            return
        self.stats.frames += 1
        self.stats.samples += 1
        self.protocol = sample.protocol
        out.append(sample)

    @property
    def stall_hint(self) -> str:
        """What to check when nothing arrives: a publisher, not a serial setting."""
        if self.stats.unknown_frames:
            return f"what arrives on {self.key} is not an orientbridge sample ({self.last_error})"
        return (
            f"is anything publishing on {self.key}? start one with `orientbridge stream --port "
            "PORT --protocol NAME --publish zenoh`, and check --zenoh-connect"
        )

    def seconds(self, sample: Sample) -> float | None:
        """The sender's ``t`` (s since its stream started), None if it sent none."""
        extra = sample.extra or {}
        return extra.get("t", sample.t_ns / 1e9)

    def close(self) -> None:
        subscriber, self.subscriber = self.subscriber, None
        if subscriber is not None:
            subscriber.undeclare()
        session, self.session = self.session, None
        if session is not None:
            session.close()

    def __enter__(self) -> ZenohSource:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
