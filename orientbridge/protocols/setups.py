"""What every family's set-up part shares: the request, the errors, the link to the device.

Setting a device up means a conversation on its port: the host writes the device's own commands
(an Xsens GoToConfig, a UM7 register write, a MAVLink COMMAND_LONG) and waits for what the
device answers (an ack, an echo, an error, or nothing at all: some devices never answer and are
confirmed by watching their stream change). A family's ``setup`` module
(``protocols/<family>/setup.py``) subclasses `DeviceSetup` with that conversation; the family
package binds the class to its parser class as ``setup_class`` (as ``simulator`` and
``driver_class``). `orientbridge.setup.setup` opens the port and runs it; ``--setup`` on the
streaming commands runs it on the port they stream from.

`Link` is the port as a conversation sees it: `Link.request` writes a command and waits for the
answer a *finder* (a function of the bytes received since the write) recognises, with a bounded
number of tries, then raises `NoAnswer`. Every byte received also goes to the protocol's parser,
so the link knows the samples the device streams and when they came (`Link.samples`), and
`Link.confirm_rate` tells when the stream runs at a rate. Times are seconds on the port's clock:
the chunk times of a timed port (``imusim://``, ``replay://``: the device's own simulated time,
so a set-up test is exact and instant at ``speed=max``), the host's monotonic clock otherwise; a
wait ends when either that clock or the wall clock has run out, so a silent simulated device is
given up as promptly as a silent real one.

Parsers never import this module; nothing here opens a port.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, ClassVar

from orientbridge.protocols.base import Parser, Sample

__all__ = [
    "OUTPUTS",
    "BadRequest",
    "BaudNotHeard",
    "DeviceConfig",
    "DeviceRefused",
    "DeviceSetup",
    "Link",
    "NoAnswer",
    "SetupError",
    "SetupReport",
    "SetupRequest",
    "check_outputs",
    "format_rate",
    "interrupts_deferred",
    "nearest",
]

#: What ``--outputs`` names (binding): the orientation as a quaternion or Euler angles, the
#: acceleration, rate of turn, magnetic field, temperature and the device's time stamp.
OUTPUTS = ("quaternion", "euler", "accel", "gyro", "mag", "temp", "time")


# ------------------------------------------------------------------------------ errors


class SetupError(Exception):
    """A set-up that could not be done; the message says what happened and what to do."""


class BadRequest(SetupError, ValueError):
    """A setting this device (or orientbridge) cannot take; refused before a byte is written."""


class NoAnswer(SetupError):
    """The device did not answer after the bounded number of tries (the port is left as found).
    ``unheard``: nothing it sent answered a command (another baud rate may be the cause)."""

    def __init__(self, message: str, *, unheard: bool = False) -> None:
        super().__init__(message)
        self.unheard = unheard


class DeviceRefused(SetupError):
    """The device answered with an error (its code and meaning in the message)."""


class BaudNotHeard(SetupError):
    """The device was not heard at the new baud rate; the message says where it is now."""


# ------------------------------------------------------------------------------ values


def format_rate(hz: float | None) -> str:
    """``200 Hz``, ``0.5 Hz``, ``66.67 Hz``."""
    if hz is None:
        return "unknown"
    return f"{hz:.4g} Hz" if hz != int(hz) else f"{int(hz)} Hz"


def check_outputs(names: str | tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """``names`` (a comma list or a sequence) as a tuple of `OUTPUTS` in their listed order,
    duplicates dropped; `BadRequest` names the unknown ones and the list."""
    if isinstance(names, str):
        names = names.split(",")
    wanted = [n.strip().lower() for n in names if n.strip()]
    if not wanted:
        raise BadRequest(f"no outputs given; name some of: {', '.join(OUTPUTS)}")
    unknown = [n for n in wanted if n not in OUTPUTS]
    if unknown:
        raise BadRequest(
            f"unknown output{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
            f"outputs are: {', '.join(OUTPUTS)}"
        )
    return tuple(n for n in OUTPUTS if n in wanted)


def nearest(hz: float, rates) -> float:
    """The rate of ``rates`` nearest to ``hz`` (ties: the higher one)."""
    return min(rates, key=lambda r: (abs(r - hz), -r))


@dataclass(frozen=True)
class SetupRequest:
    """What to set: ``rate`` (Hz) of the orientation output, ``outputs`` (names from `OUTPUTS`),
    ``baud`` the device's new baud rate, ``save`` to store it in the device's non-volatile
    memory (never done without it), ``query`` to read the configuration back."""

    rate: float | None = None
    outputs: tuple[str, ...] | None = None
    baud: int | None = None
    save: bool = False
    query: bool = False

    def __post_init__(self) -> None:
        if self.rate is not None and not (self.rate > 0 and self.rate < float("inf")):
            raise BadRequest(f"bad rate {self.rate:g} Hz; give a positive rate, e.g. 100")
        if self.outputs is not None:
            object.__setattr__(self, "outputs", check_outputs(self.outputs))
        if self.baud is not None and not (isinstance(self.baud, int) and self.baud > 0):
            raise BadRequest(f"bad baud rate {self.baud!r}; give a positive rate, e.g. 115200")

    @property
    def changes(self) -> bool:
        """True if anything is to be set (not only read)."""
        return self.rate is not None or self.outputs is not None or self.baud is not None


@dataclass
class DeviceConfig:
    """A device's present configuration, as far as it tells: the orientation output ``rate``
    (Hz), its ``outputs``, ``baud``, ``model``, ``firmware``, and family ``details``."""

    rate: float | None = None
    outputs: tuple[str, ...] | None = None
    baud: int | None = None
    model: str | None = None
    firmware: str | None = None
    details: dict[str, str] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """``key: value`` lines, for people (the ``--query`` output)."""
        out = []
        if self.rate is not None:
            out.append(f"rate: {format_rate(self.rate)}")
        if self.outputs is not None:
            out.append(f"outputs: {', '.join(self.outputs) or '(none)'}")
        if self.baud is not None:
            out.append(f"baud: {self.baud}")
        if self.model:
            out.append(f"model: {self.model}")
        if self.firmware:
            out.append(f"firmware: {self.firmware}")
        out += [f"{key}: {value}" for key, value in self.details.items()]
        return out


@dataclass
class SetupReport:
    """What a set-up did: the ``rate``, ``outputs`` and ``baud`` now set (as the device
    answered), whether it was ``saved``, the ``config`` read back (``query``), one-line
    ``notes`` for the user (a rate rounded to the nearest the device can do ...), the number of
    ``round_trips`` (commands that waited for an answer or a change of the stream), and on the
    port's clock (s) when it ``started``, when it was ``done`` and the first sample at the new
    rate (``first_sample_s``, s after ``started``; None when not watched), with the rate measured
    there. ``driver_options`` are what a polled family's driver takes instead of a conversation."""

    protocol: str
    request: SetupRequest
    rate: float | None = None
    outputs: tuple[str, ...] | None = None
    baud: int | None = None
    saved: bool = False
    config: DeviceConfig | None = None
    notes: list[str] = field(default_factory=list)
    round_trips: int = 0
    started: float = 0.0
    done: float | None = None
    first_sample_s: float | None = None
    measured_rate: float | None = None
    driver_options: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """One line: what is set now and how it went."""
        parts = []
        if self.rate is not None:
            parts.append(f"rate {format_rate(self.rate)}")
        if self.outputs is not None:
            parts.append(f"outputs {', '.join(self.outputs)}")
        if self.baud is not None and self.request.baud is not None:
            parts.append(f"baud {self.baud}")
        if self.request.changes:
            parts.append("saved" if self.saved else "not saved (lost at power-off)")
        text = ", ".join(parts) if parts else "nothing changed"
        text += f"; {self.round_trips} round trip{'s' if self.round_trips != 1 else ''}"
        if self.first_sample_s is not None:
            text += f", first sample at the new rate after {self.first_sample_s:.3f} s"
        return f"{self.protocol}: {text}"


# ------------------------------------------------------------------------------ the link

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


# ------------------------------------------------------------------------------ Ctrl-C


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """While active, Ctrl-C and SIGTERM are noted instead of interrupting (so that a device is
    never left half set up, e.g. an Xsens in Config state); afterwards the previous handlers are
    back and the noted signals are delivered to them. Outside the main thread: no effect."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []
    previous = {}
    for sig in (signal.SIGINT, getattr(signal, "SIGTERM", None)):
        if sig is None:
            continue
        with contextlib.suppress(ValueError, OSError):
            previous[sig] = signal.signal(sig, lambda signum, frame: noted.append(signum))
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        for sig in dict.fromkeys(noted):
            if sig == signal.SIGINT:
                raise KeyboardInterrupt
            signal.raise_signal(sig)


# ------------------------------------------------------------------------------ families


class DeviceSetup:
    """One family's set-up conversation; subclass per family (see the module docstring).

    Class attributes say what the family takes, so that a request is refused before a byte is
    written: ``outputs`` (the `OUTPUTS` the device can send), ``bauds`` (the rates ``--baud``
    may move it to; empty: fixed, ``baud_note`` says why), ``can_save`` (and ``save_note``: why
    not), ``streams``
    (False for a polled device: nothing to watch), ``timeout`` / ``retries`` (per command).

    An instance works on one `Link`. Hooks:

    - `nearest_rate(hz)`: the rate the device can do nearest to ``hz`` (the front says so in
      one line when it differs); ``rates_text`` lists them for that line;
    - `check(request)`: refusals beyond the class attributes (raise `BadRequest`);
    - `apply(request, report)`: the conversation that sets rate, outputs, baud and saves;
      it fills ``report`` (``rate``, ``outputs``, ``baud``, ``saved``, ``notes``) with what the
      device answered;
    - `query()`: the present configuration (a `DeviceConfig`);
    - `finish()`: always called last, also after an error or Ctrl-C (with interrupts deferred):
      leave the device streaming (an Xsens back in Measurement);
    - `driver_options(request)`: a polled family's driver options for the streaming commands
      (instead of a conversation); None by default.
    """

    protocol: ClassVar[str] = ""
    outputs: ClassVar[tuple[str, ...]] = ()
    bauds: ClassVar[tuple[int, ...]] = ()
    can_save: ClassVar[bool] = False
    save_note: ClassVar[str] = "the device keeps no settings of its own"
    baud_note: ClassVar[str] = "it runs at a fixed baud rate"
    streams: ClassVar[bool] = True
    timeout: ClassVar[float] = 0.5
    retries: ClassVar[int] = 2
    rates_text: ClassVar[str] = ""

    def __init__(self, link: Link) -> None:
        self.link = link

    # -- checks before any byte -------------------------------------------------------------
    @classmethod
    def check_request(cls, request: SetupRequest) -> None:
        """Refuse what this family cannot take (`BadRequest`), before the port is touched."""
        if request.outputs is not None:
            missing = [o for o in request.outputs if o not in cls.outputs]
            if missing:
                raise BadRequest(
                    f"{cls.protocol} has no output {', '.join(missing)}; "
                    f"it can send: {', '.join(cls.outputs) or 'nothing settable'}"
                )
        if request.save and not cls.can_save:
            raise BadRequest(
                f"{cls.protocol} cannot save its settings: {cls.save_note}; leave out --save"
            )
        if request.baud is not None:
            if not cls.bauds:
                raise BadRequest(
                    f"{cls.protocol} cannot be moved to another baud rate: "
                    f"{cls.baud_note}; leave out --baud"
                )
            if request.baud not in cls.bauds:
                raise BadRequest(
                    f"{cls.protocol} cannot run at {request.baud} baud; "
                    f"it can: {', '.join(map(str, cls.bauds))}"
                )
        cls.check(request)

    @classmethod
    def check(cls, request: SetupRequest) -> None:
        """Family refusals beyond the class attributes (raise `BadRequest`)."""

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        """The rate nearest to ``hz`` that the device can do (default: any)."""
        return hz

    @classmethod
    def driver_options(cls, request: SetupRequest) -> dict[str, Any] | None:
        """A polled family's driver options for ``request`` (None: it has a conversation)."""
        return None

    def stream_filter(self) -> Callable[[Sample], bool] | None:
        """The samples that show the new rate, after `apply` (None: all of them)."""
        return None

    # -- the conversation ---------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        raise NotImplementedError

    def query(self) -> DeviceConfig:
        raise NotImplementedError

    def finish(self) -> None:
        """Leave the device streaming (default: nothing to do)."""

    # -- helpers for families -----------------------------------------------------------------
    def request(self, data: bytes, find: Finder, what: str, **kwargs) -> Any:
        """`Link.request` (the link's timeout and retries: the family's, unless the caller of
        the set-up overrode them)."""
        return self.link.request(data, find, what, **kwargs)

    def switch_baud(
        self,
        new: int,
        command: Callable[[], None],
        heard: Callable[[], bool],
        revert: Callable[[int], None] | None = None,
    ) -> None:
        """Move the device and the port to ``new`` baud: ``command()`` tells the device (at
        the old rate), ``heard()`` says whether the device answers at the port's present rate.
        Not heard at ``new``: the port goes back to the old rate; a device heard there did not
        move; one not heard there either is told ``revert(old)`` at ``new`` (the port then back
        at the old rate). Either way `BaudNotHeard` says where things are."""
        old = self.link.baud
        command()
        self.link.set_baud(new)
        if heard():
            return
        self.link.set_baud(old)
        if heard():
            raise BaudNotHeard(
                f"{self.protocol} was not heard at {new} baud; it still answers at {old}, "
                f"where the port is back (is {new} a rate your adapter can do?)"
            )
        if revert is not None:
            self.link.set_baud(new)
            revert(old)
            self.link.set_baud(old)
            if heard():
                raise BaudNotHeard(
                    f"{self.protocol} was not heard at {new} baud; it was moved back to {old}, "
                    "where it answers again"
                )
        raise BaudNotHeard(
            f"{self.protocol} was heard neither at {new} nor at {old} baud after the change; "
            f"the port is at {old}: power the device off and on, or try --port-baud {new}"
        )
