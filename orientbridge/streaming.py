"""Live streaming: a port, a parser and optionally a recorder and a polling driver, as one reader.

`SampleReader` opens any port URL (`orientbridge.ports.open_port`), feeds what arrives to the
protocol's parser and returns samples; ``record=`` writes every byte both ways to a log as it
arrives. A vanished port (USB unplugged: ``serial.SerialException`` / ``OSError``) raises
`PortGone` with the recording flushed and intact; `SampleReader.reconnect` retries with back-off.

Times: on a live port ``Sample.t_ns`` is the host monotonic clock at arrival. On a *timed* port
(``replay://``, ``imusim://``: it has ``read_chunk``) it is the source's own time, ns since the
log or simulation started, so replayed samples keep their recorded times at any speed.
`SampleReader.seconds` turns either into seconds since the stream started (None for raw captures).
"""

from __future__ import annotations

import collections
import contextlib
import errno
import os
import time
from collections.abc import Callable, Iterator

import serial

from orientbridge.logs import NOTE, RX, TX, LogWriter, create_log
from orientbridge.ports import open_port
from orientbridge.protocols import ResolvedProtocol, Sample, resolve

__all__ = ["PortGone", "RecordingFull", "SampleReader", "backoff_delays"]


class PortGone(ConnectionError):
    """The port vanished mid-stream (unplugged, closed by the device); the recording is intact."""


class RecordingFull(OSError):
    """The recording's disk (or quota) is full. ``path`` keeps ``records`` whole records,
    ``seconds`` of the stream; it replays up to there. The reader goes on without recording."""

    def __init__(self, path: str, records: int, seconds: float, cause: OSError):
        super().__init__(cause.errno, cause.strerror or str(cause))
        self.path = str(path)
        self.records = records
        self.seconds = seconds


#: errors of a recording that cannot grow any more
FULL_ERRNOS = {errno.ENOSPC, errno.EFBIG, getattr(errno, "EDQUOT", errno.ENOSPC)}


def backoff_delays(initial: float = 0.5, factor: float = 2.0, maximum: float = 10.0) -> Iterator:
    """Retry delays in seconds: initial, initial * factor, ... capped at ``maximum``, forever."""
    delay = initial
    while True:
        yield delay
        delay = min(delay * factor, maximum)


class _RecordingPort:
    """The port as a driver sees it: writes also go to the recording (direction tx)."""

    def __init__(self, reader: SampleReader):
        self._reader = reader

    def write(self, data) -> int:
        n = self._reader.port.write(data)
        self._reader._record(TX, bytes(data), None)
        return len(data) if n is None else n

    def __getattr__(self, name):
        return getattr(self._reader.port, name)


class SampleReader:
    """Samples of protocol ``protocol`` from port ``port`` (device path or pyserial URL).

    ``protocol``: a `ResolvedProtocol` (as the command line hands it down) or its name, resolved
    here; ``self.protocol`` is its name, ``self.resolved`` the resolved protocol. ``baudrate``
    defaults to the protocol's ``default_baud``; ``record`` is a log path (``.oblog`` native,
    ``.bin`` raw rx bytes); ``driver_options`` go to the protocol's ``driver_class`` (polled
    devices); ``header_extra`` is stored in the recording's header (the CLI keeps the
    ``--option`` entries there); ``record_split`` ({"split_bytes": N, "split_seconds": S})
    splits the recording into ``run_000.oblog``, ...; other keyword options configure the
    parser. ``sniffed`` (`orientbridge.protocols.detect.Sniffed`) hands over the port that
    detection opened and the bytes it read, which are decoded and recorded first: none is lost.
    """

    def __init__(
        self,
        port: str,
        protocol: str | ResolvedProtocol,
        baudrate: int | None = None,
        record: str | os.PathLike | None = None,
        *,
        driver_options: dict | None = None,
        header_extra: dict | None = None,
        sniffed=None,
        setup=None,
        record_split: dict | None = None,
        **parser_options,
    ):
        self.url = str(port)
        self.resolved = resolved = resolve(protocol)
        self.protocol = resolved.name
        self.parser = resolved.parser(**parser_options)
        self.baudrate = int(baudrate or resolved.default_baud)
        self.driver_class = resolved.driver_class
        self.driver_options = dict(driver_options or {})
        self.driver = None
        #: a `protocols.setups.SetupRequest` run on the port each time it opens (``--setup``)
        self.setup_request = setup
        self.setup_report = None
        self.port = None
        self.recorder: LogWriter | None = None
        self.bytes_read = 0
        self.finished = False  # a finite source (replay without loop) has ended
        self.t0_ns = time.monotonic_ns()
        self._last_t: int | None = None
        self._recorded_records = 0  # whole records written, and the time of the last one
        self._recorded_t_ns: int | None = None
        #: chunks (t_ns, bytes) read before this reader existed (detection), fed first
        self._pending: collections.deque = collections.deque()
        if sniffed is not None:  # the port detection left open, and what it read meanwhile
            self.port, sniffed.port = sniffed.port, None
            self.timed = hasattr(self.port, "read_chunk")
            self.t0_ns = sniffed.t0_ns
            self._pending.extend(sniffed.chunks)
        else:
            self._open_port()
        try:
            if record is not None:
                self.recorder = create_log(
                    record,
                    **(record_split or {}),
                    protocol=resolved.name,
                    baud=self.baudrate,
                    port=self.url,
                    extra=dict(header_extra or {}),
                )
            self._run_setup()
            self._start_driver()
        except BaseException:
            self.close()  # nothing left open behind a failed start
            raise

    # -- life cycle ---------------------------------------------------------------------------
    def open(self) -> None:
        """Open the port (and start the driver); OSError/SerialException if it cannot be."""
        self._open_port()
        try:
            self._run_setup()
            self._start_driver()
        except BaseException:  # a device that does not start leaves no port open behind it
            self.driver = None
            self._close_port()
            raise

    def _open_port(self) -> None:
        read_timeout = 0.005 if self.driver_class else 0.02
        self.port = open_port(self.url, baudrate=self.baudrate, timeout=read_timeout)
        self.parser.reset()
        self.finished = False
        self.timed = hasattr(self.port, "read_chunk")

    def _run_setup(self) -> None:
        """Set the device up as ``setup`` asks (the conversation goes to the recording); a
        polled family's set-up becomes its driver's options (explicit ones win)."""
        if self.setup_request is None:
            return
        from orientbridge.protocols.setups import Link
        from orientbridge.setup import driver_setup, run_setup, setup_class

        family = setup_class(self.protocol)
        report = driver_setup(self.protocol, self.setup_request)
        if report is not None:
            self.driver_options = {**report.driver_options, **self.driver_options}
            self.setup_report = report
            return
        link = Link(
            self.port,
            self.resolved.parser(),
            on_tx=lambda data: self._record(TX, data, None),
            on_rx=lambda t_ns, data: self._record(RX, data, t_ns),
            timeout=family.timeout,
            retries=family.retries,
        )
        self.setup_report = run_setup(link, self.protocol, self.setup_request, confirm=False)
        self.baudrate = link.baud or self.baudrate

    def _start_driver(self) -> None:
        if self.driver_class is not None:
            self.driver = self.driver_class(
                _RecordingPort(self), self.parser, **self.driver_options
            )
            self._poll_driver(start=True)

    def _poll_driver(self, start: bool = False) -> None:
        """Run the driver; a port failure is `PortGone`, its own errors (a device that stopped
        answering) propagate with the recording flushed."""
        try:
            if start:
                self.driver.start()
            else:
                self.driver.poll(time.monotonic_ns())
        except serial.SerialException as exc:
            self._gone(exc)
        except Exception:
            if self.recorder is not None:
                self.recorder.flush()
            raise

    def close(self) -> None:
        """Stop the driver, close the port, close the recording."""
        driver, self.driver = self.driver, None
        try:
            if driver is not None and hasattr(driver, "close"):
                driver.close()
        except OSError:
            pass
        finally:  # whatever the driver raised, the port and the recording are released
            try:
                self._close_port()
            finally:
                if self.recorder is not None:
                    self.recorder.close()

    def _close_port(self) -> None:
        port, self.port = self.port, None
        if port is not None:
            with contextlib.suppress(OSError):
                port.close()

    def __enter__(self) -> SampleReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def reconnect(
        self,
        delays: Iterator[float] | None = None,
        sleep: Callable[[float], None] = time.sleep,
        on_retry: Callable[[Exception, float], None] | None = None,
        attempts: int | None = None,
    ) -> None:
        """Reopen the port after `PortGone`, sleeping `backoff_delays` between tries.

        ``on_retry(error, delay)`` is called before each sleep; after ``attempts`` failed tries
        the last error is raised (None: try until interrupted).
        """
        delays = delays if delays is not None else backoff_delays()
        tries = 0
        while True:
            try:
                self.open()
            except OSError as exc:
                tries += 1
                if attempts is not None and tries >= attempts:
                    raise
                delay = next(delays)
                if on_retry is not None:
                    on_retry(exc, delay)
                sleep(delay)
                continue
            self._record(NOTE, b"reconnected", None)
            return

    # -- reading ------------------------------------------------------------------------------
    @property
    def stats(self):
        """The parser's counters (`orientbridge.protocols.ParserStats`)."""
        return self.parser.stats

    @property
    def stall_hint(self) -> str:
        """What to check when no sample arrives, for this kind of port."""
        if self.bytes_read == 0:
            if self.url.startswith(("replay://", "imusim://")):
                return f"{self.url} sent nothing; check the URL"
            return f"nothing received from {self.url}: check the wiring, power and baud rate"
        if self.stats.frames == 0:
            advice = self.parser.advice()
            if advice:
                return "; ".join(advice)
            if self.url.startswith(("replay://", "imusim://")):
                return f"no {self.protocol} frame in what {self.url} sends: check --protocol"
            return (
                f"bytes arrive but no {self.protocol} frame at {self.baudrate} baud: check "
                "--protocol (auto detects it) and the baud rate"
            )
        return f"{self.protocol} frames arrive but carry no orientation: check the device's output"

    def seconds(self, sample: Sample) -> float | None:
        """``sample``'s time in seconds since the stream (or log) started; None if unknown."""
        if not self.timed:
            return (sample.t_ns - self.t0_ns) / 1e9
        if not getattr(self.port, "timed", True) or sample.t_ns is None:
            return None
        return sample.t_ns / 1e9

    @property
    def time_known(self) -> bool:
        """False when the source has no timestamps (a raw capture)."""
        return not self.timed or getattr(self.port, "timed", True)

    def read(self, timeout: float = 1.0) -> list[Sample]:
        """Samples that arrive within ``timeout`` seconds ([] if none); raises `PortGone`."""
        if self.port is None:
            raise PortGone(f"{self.url}: port is closed")
        deadline = time.monotonic() + timeout
        out: list[Sample] = []
        while True:
            if self.driver is not None:
                self._poll_driver()
            try:
                if self._pending:
                    chunk = self._pending.popleft()
                else:
                    chunk = self._read_chunk(max(0.0, deadline - time.monotonic()))
            except OSError as exc:
                self._gone(exc)
            if chunk is not None:
                t_ns, data = chunk
                self.bytes_read += len(data)
                self._record(RX, data, t_ns)
                out += self.parser.feed(data, t_ns)
            if out:
                return out
            if getattr(self.port, "exhausted", False) and not self._pending:
                self.finished = True
                return out
            if time.monotonic() >= deadline:
                return out

    def _read_chunk(self, timeout: float) -> tuple[int | None, bytes] | None:
        port = self.port
        if self.timed:
            return port.read_chunk(min(timeout, port.timeout or 0.02))
        data = port.read(port.in_waiting or 1)
        return (time.monotonic_ns(), data) if data else None

    def __iter__(self) -> Iterator[Sample]:
        """Samples until a finite source ends (forever on a live port); raises `PortGone`."""
        while not self.finished:
            yield from self.read(1.0)

    # -- recording ----------------------------------------------------------------------------
    def _record(self, direction: str, data: bytes, t_ns: int | None) -> None:
        if self.recorder is None:
            return
        if self.timed:
            if t_ns is None:
                t_ns = self._last_t
            else:
                self._last_t = t_ns
        else:  # live: host monotonic ns, counted from the stream's start
            t_ns = (time.monotonic_ns() if t_ns is None else t_ns) - self.t0_ns
        try:
            self.recorder.write(direction, data, t_ns)
        except OSError as exc:
            if exc.errno not in FULL_ERRNOS:
                raise
            self._recording_full(exc)
        self._recorded_records += 1
        if t_ns is not None:
            self._recorded_t_ns = t_ns

    def _recording_full(self, exc: OSError):
        """Close the recording that cannot grow (quietly: its close would fail the same way)
        and raise `RecordingFull`; the reader itself keeps working."""
        recorder, self.recorder = self.recorder, None
        with contextlib.suppress(OSError):
            recorder.close()
        seconds = (self._recorded_t_ns or 0) / 1e9
        raise RecordingFull(recorder.path, self._recorded_records, seconds, exc) from None

    def _gone(self, exc: Exception):
        if self.recorder is not None:
            try:
                self._record(NOTE, f"port gone: {exc}".encode(), None)
                self.recorder.flush()
            except (OSError, ValueError):
                pass
        self.driver = None
        self._close_port()
        text = str(exc)  # URL handlers often name the port already
        raise PortGone(text if text.startswith(self.url) else f"{self.url}: {text}") from exc
