"""A base for software ports that release timed chunks of bytes (``replay://``, ``imusim://``).

Subclasses fill the receive queue from `_pump` with ``(t_ns, data)`` chunks once they are due, and
say in `_wait_hint` how long until more could be due. Reads follow pyserial semantics (``read(n)``
waits up to ``timeout`` for ``n`` bytes). On top, a *timed port* offers `read_chunk`, which hands
over one chunk with the source's own timestamp (ns since the source started; None if unknown),
and `exhausted` once a finite source has delivered everything; `orientbridge.streaming` uses both
when present, so replayed samples keep their recorded times at any speed.
"""

from __future__ import annotations

import math
import time
import urllib.parse
from collections import deque

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

#: Stop pumping once this many bytes wait in the receive queue (bounds memory at speed=max).
MAX_QUEUED = 1 << 18
#: ... or this many chunks.
MAX_CHUNKS = 4096
_TRUE = {"", "1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


class SteppedTime:
    """A stand-in for `time` inside the virtual ports (tests, benchmarks of simulated time):
    ``monotonic()`` stands still and ``sleep(s)`` moves it by ``s`` (at least 1 us: a real sleep
    always takes some time, and the ports' float arithmetic relies on that to get past a due
    time). A host's own work then takes no simulated time, so what a simulated device does is
    timed exactly, whatever the load of the machine."""

    def __init__(self, start: float = 1000.0):
        self.now = start

    def monotonic(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(1e-6, seconds)


def split_url(url: str, scheme: str, grammar: str) -> tuple[str, dict[str, str]]:
    """``scheme://TARGET?k=v&...`` -> (unquoted TARGET, {k: v}); SerialException if malformed."""
    prefix = f"{scheme}://"
    if not url.lower().startswith(prefix):
        raise SerialException(f"expected a URL of the form {grammar}, got {url!r}")
    rest = url[len(prefix) :]
    target, _, query = rest.partition("?")
    try:
        pairs = urllib.parse.parse_qsl(query, keep_blank_values=True, strict_parsing=bool(query))
    except ValueError as exc:
        raise SerialException(f"bad options in {url!r} ({exc}); expected {grammar}") from None
    return urllib.parse.unquote(target), dict(pairs)


def option_bool(options: dict[str, str], key: str, default: bool) -> bool:
    value = options.pop(key, None)
    if value is None:
        return default
    if value.lower() in _TRUE:
        return True
    if value.lower() in _FALSE:
        return False
    raise SerialException(f"option {key}={value!r}: use {key}=1 or {key}=0")


def option_float(
    options: dict[str, str],
    key: str,
    default: float | None,
    minimum=0.0,
    inclusive=False,
    maximum: float | None = None,
):
    """``key`` as a finite number above ``minimum`` (or equal to it, when ``inclusive``) and
    at most ``maximum``; the refusal says which bound (and that inf is not finite)."""
    value = options.pop(key, None)
    if value is None:
        return default
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    bound = f"of at least {minimum:g}" if inclusive else f"above {minimum:g}"
    if maximum is not None:
        bound += f" and at most {maximum:g}"
    if math.isinf(number):  # "use a number above 0" would not say what is wrong with inf
        raise SerialException(f"option {key}={value!r} is not finite: use a number {bound}")
    if not (number >= minimum if inclusive else number > minimum) or (
        maximum is not None and number > maximum
    ):
        raise SerialException(f"option {key}={value!r}: use a number {bound}")
    return number


def option_speed(options: dict[str, str], default: float = 1.0) -> float:
    """``speed=X`` (a factor > 0) or ``speed=max`` (returned as infinity)."""
    if options.get("speed", "").lower() in ("max", "inf"):
        options.pop("speed")
        return float("inf")
    try:
        return option_float(options, "speed", default)
    except SerialException as exc:
        raise SerialException(f"{exc}, or speed=max for as fast as possible") from None


def option_choice(options: dict[str, str], key: str, choices: tuple[str, ...]) -> str:
    value = options.pop(key, choices[0])
    if value not in choices:
        raise SerialException(f"option {key}={value!r}: use one of {', '.join(choices)}")
    return value


def refuse_unknown(options: dict[str, str], grammar: str) -> None:
    if options:
        names = ", ".join(sorted(options))
        raise SerialException(f"unknown option(s) {names}; expected {grammar}")


class SoftwareLines:
    """Modem lines and output of a port with no wire behind it: nothing to set, nothing queued
    to send, the lines always ready. Mixed in before `SerialBase`."""

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    def _update_break_state(self) -> None:
        pass

    @property
    def out_waiting(self) -> int:
        return 0

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True


class TimedVirtualPort(SoftwareLines, SerialBase):
    """A pyserial port whose received bytes come in timed chunks from `_pump`."""

    def __init__(self, *args, **kwargs):
        self._chunks: deque[tuple[int | None, bytes]] = deque()
        self._queued = 0
        self._finished = False  # the source has nothing more to release
        self._eof_gone = False  # raise SerialException once drained (simulated unplug)
        self._read_cancelled = False  # set by cancel_read: the current/next read returns
        self.bytes_written = 0
        super().__init__(*args, **kwargs)

    # -- for subclasses ---------------------------------------------------------------------
    def _configure(self, url: str) -> None:
        """Parse ``url`` and prepare the source (called by `open`)."""
        raise NotImplementedError

    def _pump(self, now: float) -> None:
        """Queue every chunk due at monotonic time ``now`` (use `_release`, set `_finished`)."""
        raise NotImplementedError

    def _wait_hint(self, now: float) -> float:
        """Seconds until more data could be due (a short poll if unknown)."""
        return 0.001

    def _on_write(self, data: bytes, now: float) -> None:
        """Bytes written by the host (default: accepted and dropped)."""

    def _release(self, t_ns: int | None, data: bytes) -> None:
        if data:
            self._chunks.append((t_ns, data))
            self._queued += len(data)

    def _room(self) -> bool:
        return self._queued < MAX_QUEUED and len(self._chunks) < MAX_CHUNKS

    # -- pyserial ---------------------------------------------------------------------------
    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        self._chunks.clear()
        self._queued = 0
        self._finished = False
        self._read_cancelled = False
        self._configure(self._port)
        self.is_open = True

    def close(self) -> None:
        self.is_open = False
        self._chunks.clear()
        self._queued = 0

    def _reconfigure_port(self, *args) -> None:
        pass

    @property
    def exhausted(self) -> bool:
        """True once a finite source has released everything and it has all been read.

        Never true with ``eof=gone``: such a port fails on the next read instead, as a real one.
        """
        return self._finished and not self._chunks and not self._eof_gone

    def _check_gone(self) -> None:
        if self._eof_gone and self._finished and not self._chunks:
            raise SerialException(f"{self._port}: end of source (eof=gone): port gone")

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self._pump(time.monotonic())
        return self._queued

    def _wait_for_data(self, deadline: float | None) -> bool:
        """Pump until something is queued or ``deadline`` passes; True if data is queued."""
        while True:
            if self._read_cancelled or not self.is_open:  # cancel_read, or closed meanwhile
                self._read_cancelled = False
                return False
            now = time.monotonic()
            self._pump(now)
            if self._chunks:
                return True
            self._check_gone()
            if deadline is not None and now >= deadline:
                return False
            if self._finished:
                if deadline is None:
                    raise SerialException(f"{self._port}: source ended and read has no timeout")
                time.sleep(max(0.0, min(deadline - now, 0.05)))
                continue
            pause = self._wait_hint(now)
            if deadline is not None:
                pause = min(pause, deadline - now)
            time.sleep(max(0.0, min(pause, 0.05)))

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        out = bytearray()
        while len(out) < size:
            try:
                if not self._wait_for_data(deadline):
                    break
            except SerialException:
                if out:  # hand over the last bytes; the next read raises again
                    break
                raise
            out += self._take(size - len(out))[1]
        return bytes(out)

    def read_chunk(self, timeout: float | None = None) -> tuple[int | None, bytes] | None:
        """The next chunk ``(t_ns, data)`` within ``timeout`` s (default: the port's), or None."""
        if not self.is_open:
            raise PortNotOpenError()
        timeout = self._timeout if timeout is None else timeout
        deadline = None if timeout is None else time.monotonic() + timeout
        if not self._wait_for_data(deadline):
            return None
        return self._take(MAX_QUEUED)

    def _take(self, size: int) -> tuple[int | None, bytes]:
        t_ns, data = self._chunks[0]
        if len(data) > size:
            self._chunks[0] = (t_ns, data[size:])
            data = data[:size]
        else:
            self._chunks.popleft()
        self._queued -= len(data)
        return t_ns, data

    def write(self, data) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = bytes(data)
        self.bytes_written += len(data)
        self._on_write(data, time.monotonic())
        return len(data)

    def reset_input_buffer(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        self._chunks.clear()
        self._queued = 0

    def reset_output_buffer(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()

    def cancel_read(self) -> None:
        """Make a read blocked in another thread return what it has (pyserial's contract;
        `serial.threaded.ReaderThread.stop` relies on it)."""
        self._read_cancelled = True
