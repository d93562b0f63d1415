"""The base of every family's simulated device: the object ``imusim://`` hosts and tests drive.

A `SimulatedDevice` sends *streams* (periodic outputs, each at its own rate; a frame encodes the
true sample of the motion at its time) and answers what the host writes, as the real device
does. A family's ``sim`` module subclasses it: `encode` gives the bytes the device sends for one
sample in its present output configuration (already in the device's frames); by default the
device streams `encode` at the URL's rate from power-on and ignores the host, and a family that
answers overrides `power_on` (what the device sends when switched on), `receive` (host bytes,
split anywhere: keep a buffer) and `configure` (its URL options); it calls `send` for a reply,
`set_stream` to change what is streamed and how often, and `set_baud` when the device moves to
another baud rate. Silence where the device is silent is the default: bytes no handler takes are
dropped. The family package binds its device class to its parser class as ``simulator``
(and may bind a plain function as the older ``encode_sample`` hook); `device_for` builds the
device of a parser class, wrapping a bare ``encode_sample`` (third-party parsers) in an
`EncodingDevice`.

Time is simulated seconds since power-on, given by whoever hosts the device (the ``imusim://``
port, or a test calling `write` and `pop` with its own times); nothing here reads a clock or
sleeps, so a test of a set-up conversation is exact and instant. The host asks `next_time`
(when the next output is due; None when nothing is planned), takes outputs in time order with
`pop`, and hands host bytes to `write(data, now)`. The truth comes from ``truth(times)``: the
samples of the motion at those times (seconds), in the device's frames, ``device_t`` = time (a
device built without one can still `encode` samples it is given). Parsers never import this
module; it holds no protocol knowledge.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from orientbridge.protocols.base import Sample

__all__ = ["Encoder", "EncodingDevice", "SimulatedDevice", "Truth", "device_for"]

#: Samples of the motion at the given times (s), in the device's frames.
Truth = Callable[[np.ndarray], list[Sample]]
#: The bytes of one stream frame for a sample.
Encoder = Callable[[Sample], bytes]
#: Samples generated at once per stream (the truth is vectorised).
_BLOCK = 64


@dataclass
class _Stream:
    """A periodic output: frame k (since the last rate change) at ``t0 + k / rate``."""

    rate: float
    encode: Encoder
    t0: float
    k: int = 0
    seq: int = 0  # sequence number of the next frame; continues across rate changes
    ahead: list[Sample] = field(default_factory=list)  # samples generated, not yet sent

    def next_time(self) -> float:
        return self.t0 + self.k / self.rate


class SimulatedDevice:
    """A device that streams along the motion and answers the host; subclass per family
    (``name``: the parser's registry name).

    ``rate`` is the rate the URL asked for (Hz; a family's `power_on` decides what it means,
    e.g. its factory rate when the URL does not say: ``rate_given`` is False then, and ``rate``
    the port's default); ``options`` are the URL options left after
    the host's own, from which `configure` pops its `url_options`. ``garbage`` is the
    probability that 1 to 8 random bytes precede a stream frame (seeded by ``seed``).
    """

    name: ClassVar[str] = ""
    #: URL options this device takes (name -> what it does), listed in the URL grammar.
    url_options: ClassVar[dict[str, str]] = {}
    #: At speed=max, at most this many outputs are queued ahead of the host's reads: the
    #: device's time then runs with what the host reads, so a reply to a write comes right
    #: after what the host has seen (None: as many as the host port holds).
    max_ahead: ClassVar[int | None] = 1

    def __init__(
        self,
        truth: Truth | None = None,
        *,
        rate: float = 100.0,
        rate_given: bool = True,
        options: dict[str, str] | None = None,
        garbage: float = 0.0,
        seed: int = 0,
    ) -> None:
        self.truth = truth
        self.rate = float(rate)
        self.rate_given = rate_given
        self.garbage = garbage
        self._rng = np.random.default_rng(seed)
        #: the device's baud rate, or None: it hears the host at any rate (see `baud_at`)
        self.baud: int | None = None
        self._baud_changes: list[tuple[float, int]] = []
        self.host_bytes = 0
        self._streams: dict[str, _Stream] = {}
        self._replies: list[tuple[float, int, bytes]] = []
        self._order = itertools.count()
        self.configure(options if options is not None else {})
        self.power_on(0.0)

    # -- for family subclasses --------------------------------------------------------------

    def configure(self, options: dict[str, str]) -> None:
        """Pop this device's URL options from ``options`` (ValueError for a bad value)."""

    def encode(self, sample: Sample) -> bytes:
        """The bytes the device sends for ``sample`` in its present output configuration."""
        raise NotImplementedError

    def power_on(self, now: float) -> None:
        """What the device does when switched on (default: stream `encode` at ``rate`` from
        t = 0; a device that streams nothing unasked overrides this)."""
        self.set_stream("data", self.rate, now, self.encode, first=now)

    def receive(self, data: bytes, now: float) -> None:
        """Bytes the host wrote at ``now`` (default: ignored, as a device without an input)."""

    def send(self, data: bytes, at: float) -> None:
        """Send ``data`` (a reply, a notice) at time ``at``."""
        if data:
            heapq.heappush(self._replies, (at, next(self._order), bytes(data)))

    def set_stream(
        self,
        name: str,
        rate: float | None,
        now: float,
        encode: Encoder | None = None,
        first: float | None = None,
    ) -> None:
        """Stream ``name`` at ``rate`` Hz from now on (None or 0 stops it); ``encode`` replaces
        its encoder. The first frame comes at ``first`` (default one new period after ``now``,
        as a device's output timer does); frames already due before ``now`` stay sent."""
        old = self._streams.pop(name, None)
        if not rate:
            return
        encode = encode if encode is not None else (old.encode if old else None)
        if encode is None:
            raise ValueError(f"stream {name!r} needs an encoder")
        start = now + 1.0 / rate if first is None else first
        self._streams[name] = _Stream(float(rate), encode, start, seq=old.seq if old else 0)

    def set_baud(self, baud: int, at: float) -> None:
        """Move to ``baud`` at time ``at``: outputs before ``at`` (an ack sent at the old rate)
        and host bytes written before it are at the old rate, later ones at the new."""
        self._baud_changes.append((at, int(baud)))
        self._baud_changes.sort()

    def baud_at(self, t: float) -> int | None:
        """The device's baud rate at time ``t`` (None: any); changes due by ``t`` take hold."""
        while self._baud_changes and self._baud_changes[0][0] <= t:
            self.baud = self._baud_changes.pop(0)[1]
        return self.baud

    def stream_rates(self) -> dict[str, float]:
        """The streams running now, name -> rate (Hz)."""
        return {name: s.rate for name, s in self._streams.items()}

    def drop_replies(self) -> None:
        """Forget replies not yet sent (a device reset loses its output queue)."""
        self._replies.clear()

    # -- for the host of the device -----------------------------------------------------------

    def write(self, data: bytes, now: float) -> None:
        """The host wrote ``data`` at ``now``."""
        data = bytes(data)
        if data:
            self.host_bytes += len(data)
            self.receive(data, now)

    def next_time(self) -> float | None:
        """When the next output is due (s), or None if nothing is planned."""
        times = [s.next_time() for s in self._streams.values()]
        if self._replies:
            times.append(self._replies[0][0])
        return min(times) if times else None

    def pop(self) -> tuple[float, bytes]:
        """The next output ``(time, bytes)``; replies go before stream frames of the same time."""
        stream_name, t_stream = None, None
        for name, s in self._streams.items():
            t = s.next_time()
            if t_stream is None or t < t_stream:
                stream_name, t_stream = name, t
        if self._replies and (t_stream is None or self._replies[0][0] <= t_stream):
            at, _, data = heapq.heappop(self._replies)
            return at, data
        if stream_name is None:
            raise IndexError("the device has nothing to send")
        return t_stream, self._stream_frame(self._streams[stream_name])

    def _stream_frame(self, s: _Stream) -> bytes:
        if not s.ahead:
            if self.truth is None:
                raise RuntimeError("a device built without a truth can only encode samples")
            times = s.t0 + np.arange(s.k, s.k + _BLOCK) / s.rate
            s.ahead = self.truth(times)
            s.ahead.reverse()
        sample = s.ahead.pop()
        sample.seq = s.seq
        s.k += 1
        s.seq += 1
        data = s.encode(sample)
        if self.garbage and self._rng.random() < self.garbage:
            junk = self._rng.integers(0, 256, size=int(self._rng.integers(1, 9)), dtype=np.uint8)
            data = junk.tobytes() + data
        return data


class EncodingDevice(SimulatedDevice):
    """The device of a parser class that has only an ``encode_sample`` function (third-party
    parsers written for that hook): it streams what the function gives and ignores the host."""

    max_ahead: ClassVar[int | None] = None

    def __init__(self, encode_sample: Encoder, truth: Truth | None = None, **kwargs) -> None:
        self._encode_sample = encode_sample
        super().__init__(truth, **kwargs)

    def encode(self, sample: Sample) -> bytes:
        return self._encode_sample(sample)


def device_for(cls, truth: Truth | None = None, **kwargs) -> SimulatedDevice | None:
    """A new simulated device of parser class ``cls`` (keyword arguments as `SimulatedDevice`):
    its family's (``cls.simulator``), else one around its ``encode_sample``; None for a protocol
    that cannot be simulated."""
    if getattr(cls, "simulator", None) is not None:
        return cls.simulator(truth, **kwargs)
    if cls.encode_sample is not None:
        return EncodingDevice(cls.encode_sample, truth, **kwargs)
    return None
