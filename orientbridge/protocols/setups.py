"""What every family's set-up part shares: the conversation's base, and (re-exported from
`setup_request` and `setup_link`) the request, the errors, the link to the device.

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
from collections.abc import Callable, Iterator
from typing import Any, ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.setup_link import Finder, Link
from orientbridge.protocols.setup_request import (
    OUTPUTS,
    BadRequest,
    BaudNotHeard,
    DeviceConfig,
    DeviceRefused,
    NoAnswer,
    SetupError,
    SetupReport,
    SetupRequest,
    check_outputs,
    format_rate,
    nearest,
)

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
