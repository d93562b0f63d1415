"""`Link`: the port as a set-up conversation sees it (see `orientbridge.protocols.setups`).

`Link.request` writes a command and waits for the answer a *finder* (a function of the bytes
received since the write) recognises, with a bounded number of tries, then raises `NoAnswer`.
Every byte received also goes to the protocol's parser, so the link knows the samples the device
streams and when they came, and `Link.confirm_rate` tells when the stream runs at a rate. Times
are seconds on the port's clock (a timed port's chunk times, else the host's monotonic clock);
a wait ends when either that clock or the wall clock has run out. Nothing here opens a port.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from orientbridge.protocols.base import Parser, Sample
from orientbridge.protocols.setup_request import NoAnswer

__all__ = ["Finder", "Link"]

#: A finder: the bytes received since a command was written -> the answer, or None (wait more).
Finder = Callable[[bytearray], Any]


class Link:
    """The port of a set-up conversation (see the module docstring).

    ``port`` is an open pyserial-like port (``read_chunk`` makes it timed); ``parser`` a parser
    of the device's protocol that watches the stream; ``on_tx(data)`` and ``on_rx(t_ns, data)``
    see every byte both ways (a recording). ``timeout`` (s per try) and ``retries`` (tries after
    the first) are the defaults of `request`; ``wall`` is the wall clock (seconds).
    """

    def __init__(
        self,
        port,
        parser: Parser,
        *,
        on_tx: Callable[[bytes], None] | None = None,
        on_rx: Callable[[int | None, bytes], None] | None = None,
        timeout: float = 0.5,
        retries: int = 2,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        self.port = port
        self.parser = parser
        self.timed = hasattr(port, "read_chunk")
        self.on_tx = on_tx
        self.on_rx = on_rx
        self.timeout = float(timeout)
        self.retries = int(retries)
        self._wall = wall
        self._wall0 = wall()
        self._port_t: float | None = None  # port time of the latest bytes (timed ports)
        #: (port time s, sample) of the samples decoded lately (oldest dropped)
        self.samples: deque[tuple[float, Sample]] = deque(maxlen=4096)
        self.sample_count = 0  # samples decoded in all
        self.round_trips = 0
        self.bytes_in = 0
        self.bytes_out = 0
        self._buf = bytearray()

    # -- time -------------------------------------------------------------------------------
    def now(self) -> float:
        """Seconds on the port's clock (see the module docstring)."""
        if self.timed:
            return self._port_t if self._port_t is not None else 0.0
        return self._wall() - self._wall0

    def _expired(self, start_port: float, start_wall: float, timeout: float) -> bool:
        return self.now() - start_port >= timeout or self._wall() - start_wall >= timeout

    # -- baud ---------------------------------------------------------------------------------
    @property
    def baud(self) -> int | None:
        return getattr(self.port, "baudrate", None)

    def set_baud(self, baud: int) -> None:
        """Move the host's side of the port to ``baud`` (what arrived before is dropped)."""
        self.port.baudrate = int(baud)
        self.discard()

    # -- bytes --------------------------------------------------------------------------------
    def write(self, data: bytes) -> None:
        data = bytes(data)
        self.port.write(data)
        self.bytes_out += len(data)
        if self.on_tx is not None:
            self.on_tx(data)

    def read(self, timeout: float) -> bytes:
        """Bytes that arrive within ``timeout`` s (b"" if none), also fed to the parser."""
        port = self.port
        if self.timed:
            chunk = port.read_chunk(max(0.0, timeout))
            if chunk is None:
                return b""
            t_ns, data = chunk
            if t_ns is None:  # a raw capture replayed: no time of its own
                t_ns = round((self._wall() - self._wall0) * 1e9)
            self._port_t = t_ns / 1e9
        else:
            old = port.timeout
            port.timeout = max(0.0, min(timeout, 0.02))
            try:
                data = port.read(max(1, port.in_waiting))
            finally:
                port.timeout = old
            if not data:
                return b""
            t_ns = round((self._wall() - self._wall0) * 1e9)
        self.bytes_in += len(data)
        if self.on_rx is not None:
            self.on_rx(t_ns if self.timed else None, data)
        t = t_ns / 1e9
        for sample in self.parser.feed(data, t_ns):
            self.samples.append((t, sample))
            self.sample_count += 1
        self._buf += data
        if len(self._buf) > 1 << 20:  # a finder that never matches must not grow this forever
            del self._buf[: len(self._buf) - (1 << 19)]
        return data

    def discard(self) -> None:
        """Forget the bytes received so far (for the next `expect`)."""
        self._buf.clear()

    def expect(self, find: Finder, timeout: float | None = None) -> Any:
        """Read until ``find(bytes since the last discard)`` gives an answer (returned), or
        None after ``timeout`` s on the port's or the wall clock."""
        timeout = self.timeout if timeout is None else timeout
        start_port, start_wall = self.now(), self._wall()
        while True:
            hit = find(self._buf)
            if hit is not None:
                return hit
            if self._expired(start_port, start_wall, timeout):
                return None
            self.read(min(0.05, timeout))

    def request(
        self,
        data: bytes,
        find: Finder,
        what: str,
        *,
        timeout: float | None = None,
        retries: int | None = None,
    ) -> Any:
        """Write ``data`` and return the answer ``find`` recognises, trying 1 + ``retries``
        times; `NoAnswer` (naming ``what``) after the last."""
        timeout = self.timeout if timeout is None else timeout
        retries = self.retries if retries is None else retries
        for _ in range(1 + retries):
            self.discard()
            self.write(data)
            self.round_trips += 1
            hit = self.expect(find, timeout)
            if hit is not None:
                return hit
        tries = 1 + retries
        raise NoAnswer(
            f"no answer to {what} after {tries} tr{'ies' if tries > 1 else 'y'} "
            f"({timeout:g} s each); is the device on this port, powered, and at this baud rate?",
            unheard=True,
        )

    def send(self, data: bytes) -> None:
        """Write a command the device never answers (a round trip is counted by the watch
        that confirms it)."""
        self.write(data)

    # -- the stream ---------------------------------------------------------------------------
    def watch(self, seconds: float) -> list[tuple[float, Sample]]:
        """Read for ``seconds`` (port or wall clock) and return the samples that came."""
        before = self.sample_count
        self.expect(lambda _buf: None, seconds)
        new = self.sample_count - before
        return list(self.samples)[-new:] if new else []

    def confirm_rate(
        self,
        rate: float,
        since: float,
        timeout: float | None = None,
        count: int | None = None,
        select: Callable[[Sample], bool] | None = None,
    ) -> tuple[float, float] | None:
        """Watch the stream until ``count`` intervals after port time ``since`` run at ``rate``
        (within 10 % on average; on a timed port each within 35 %): ``(time of the first of
        those samples, measured rate)``; None after ``timeout`` s. ``select`` keeps only some
        samples (e.g. those of one message)."""
        precise = self.timed
        count = count or (4 if precise else 20)
        if timeout is None:
            timeout = max(1.0, (count + 3) / rate) + self.timeout
        found: list[tuple[float, float]] = []

        def at_rate(_buf) -> tuple[float, float] | None:
            times = self._sample_times(since, select)
            period = 1.0 / rate
            for i in range(len(times) - count):
                gaps = [times[j + 1] - times[j] for j in range(i, i + count)]
                mean = sum(gaps) / count
                if abs(mean - period) > 0.1 * period:
                    continue
                if precise and any(abs(g - period) > 0.35 * period for g in gaps):
                    continue
                found.append((times[i], 1.0 / mean))
                return found[0]
            return None

        return self.expect(at_rate, timeout)

    def _sample_times(self, since: float, select=None) -> list[float]:
        """Port times of the samples after ``since``, one per device instant: samples of one
        instant (a UM7's quaternion and Euler broadcasts, which carry the same device time)
        count once."""
        out: list[float] = []
        last_device_t = None
        for t, sample in self.samples:
            if t <= since or (select is not None and not select(sample)):
                continue
            device_t = sample.device_t
            if device_t is not None and device_t == last_device_t:
                continue
            if device_t is None and out and t == out[-1]:
                continue
            last_device_t = device_t
            out.append(t)
        return out

    def latest_sample(self) -> Sample | None:
        return self.samples[-1][1] if self.samples else None
