"""Set an IMU up from orientbridge: its output rate and content, baud rate, saved or not.

`setup` opens a port (a device path or any URL: ``imusim://xsens`` answers as the device does)
and runs the protocol family's set-up conversation (``protocols/<family>/setup.py``, bound to
the parser class as ``setup_class``); `run_setup` runs it on a port already open (the streaming
commands' ``--setup``). The front is the same for every family:

- the request is checked before a byte is written: outputs the device does not have, a save on
  a device that cannot store, a baud rate it cannot run at are refused with what it can do;
- a rate the device cannot do becomes the nearest one it can, said in one note line;
- a device that does not answer gets a bounded number of tries, then `NoAnswer`; the port's
  baud rate is put back as it was found;
- the family's ``finish`` always runs, Ctrl-C deferred meanwhile (an Xsens is never left in its
  Config state);
- nothing is stored in the device's non-volatile memory unless ``save=True``;
- afterwards the stream is watched until it runs at the new rate: the report's
  ``first_sample_s`` is the time from the set-up's start to that sample on the port's clock
  (the simulated device's own time on ``imusim://``), with the number of round trips.

Errors are `orientbridge.protocols.setups.SetupError` subclasses: `BadRequest` (nothing was
done), `PortUnavailable`, `NoAnswer`, `DeviceRefused`, `BaudNotHeard`.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from typing import Any

from orientbridge.logs import RX, TX, create_log
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser, get_protocol, names
from orientbridge.protocols.setups import (
    BadRequest,
    DeviceSetup,
    Link,
    NoAnswer,
    SetupError,
    SetupReport,
    SetupRequest,
    format_rate,
    interrupts_deferred,
)

__all__ = [
    "PortUnavailable",
    "SetupError",
    "SetupReport",
    "SetupRequest",
    "configurable_protocols",
    "driver_setup",
    "run_setup",
    "setup",
    "setup_class",
]

#: Orientation outputs: orientbridge reads orientations, so a stream must carry one of them.
_ORIENTATION = ("quaternion", "euler")


class PortUnavailable(SetupError):
    """The port would not open (missing, in use, no permission)."""


def configurable_protocols() -> list[str]:
    """The registered protocols that have a set-up part."""
    return [n for n in names() if getattr(get_protocol(n), "setup_class", None) is not None]


def setup_class(protocol: str) -> type[DeviceSetup]:
    """The set-up part of ``protocol``; `BadRequest` says which protocols have one."""
    try:
        cls = get_protocol(protocol)
    except ValueError as exc:
        raise BadRequest(str(exc)) from None
    family = getattr(cls, "setup_class", None)
    if family is None:
        note = getattr(cls, "setup_note", "") or "orientbridge has no set-up conversation for it"
        raise BadRequest(
            f"{protocol} cannot be set up: {note}; protocols that can: "
            f"{', '.join(configurable_protocols()) or 'none'}"
        )
    return family


def check_request(protocol: str, request: SetupRequest) -> type[DeviceSetup]:
    """The family's set-up class once ``request`` is known to suit it (else `BadRequest`)."""
    family = setup_class(protocol)
    if request.outputs is not None and not any(o in request.outputs for o in _ORIENTATION):
        raise BadRequest(
            "orientbridge reads orientations: --outputs needs quaternion or euler "
            f"(asked: {', '.join(request.outputs)})"
        )
    family.check_request(request)
    return family


def _nearest_rate(
    protocol: str, family_cls: type[DeviceSetup], request: SetupRequest, report: SetupReport
) -> SetupRequest:
    """``request`` with its rate moved to the nearest the device can do, said in a note."""
    asked = request.rate
    if asked is None:
        return request
    rate = float(family_cls.nearest_rate(asked))
    if format_rate(rate) == format_rate(asked):
        return request
    can = f" (it can: {family_cls.rates_text})" if family_cls.rates_text else ""
    report.notes.append(
        f"{protocol} cannot send at {format_rate(asked)}; set {format_rate(rate)}, "
        f"the nearest rate it can{can}"
    )
    return replace(request, rate=rate)


class DriverSetupReport(SetupReport):
    """The report of ``--setup`` on a polled chip: nothing was said to the device, its driver
    was given ``driver_options``; the summary says them as ``--option`` would."""

    def summary(self) -> str:
        parts = [f"rate {format_rate(self.rate)}"] if self.rate is not None else []
        given = " ".join(f"--option {k}={_option_text(v)}" for k, v in self.driver_options.items())
        return f"{self.protocol}: {', '.join([*parts, f'given to its driver as {given}'])}"


def _option_text(value: Any) -> str:
    """An option value as ``--option`` takes it (tuples as comma lists, rates without .0)."""
    if isinstance(value, tuple | list):
        return ",".join(map(str, value))
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def driver_setup(protocol: str, request: SetupRequest) -> DriverSetupReport | None:
    """For a polled family (its set-up is its driver's options): the report of ``--setup``,
    the rate it can do said as in `run_setup`, the options in ``driver_options``; None for a
    family that is set up by a conversation."""
    family_cls = check_request(protocol, request)
    report = DriverSetupReport(protocol, request)
    adjusted = _nearest_rate(protocol, family_cls, request, report)
    options = family_cls.driver_options(request)
    if options is None:
        return None
    report.rate = adjusted.rate
    report.driver_options = options
    return report


def run_setup(
    link: Link, protocol: str, request: SetupRequest, *, confirm: bool = True
) -> SetupReport:
    """Run ``protocol``'s set-up conversation for ``request`` on ``link`` (see the module
    docstring); ``confirm`` watches the stream until it runs at the new rate."""
    family_cls = check_request(protocol, request)
    report = SetupReport(protocol, request, started=link.now())
    asked = request.rate
    request = _nearest_rate(protocol, family_cls, request, report)
    found_baud = link.baud
    rounds = link.round_trips
    family = family_cls(link)
    try:
        try:
            if request.changes or request.save:
                family.apply(request, report)
            if request.query:
                report.config = family.query()
        except BaseException as first:
            _finish_after(family, first)
            raise
        with interrupts_deferred():
            family.finish()
    except BaseException:
        if request.baud is None and found_baud is not None and link.baud != found_baud:
            link.set_baud(found_baud)  # the port as it was found
        raise
    finally:
        report.round_trips = link.round_trips - rounds
    report.done = link.now()
    if report.baud is None:
        report.baud = link.baud
    if confirm and asked is not None and report.rate and family_cls.streams:
        hit = link.confirm_rate(report.rate, since=report.started, select=family.stream_filter())
        if hit is not None:
            report.first_sample_s = hit[0] - report.started
            report.measured_rate = hit[1]
        else:
            report.notes.append(
                f"{protocol} took {format_rate(report.rate)}, but its stream was not seen at that "
                "rate afterwards (is the baud rate too low for it?)"
            )
    return report


def _finish_after(family: DeviceSetup, error: BaseException) -> None:
    """Run ``family.finish()`` after ``error``; if it fails too, the first error stays the one
    raised (it says what went wrong) and names the second (e.g. a device moved to a baud rate
    the port cannot hear does not answer the resume either)."""
    try:
        with interrupts_deferred():
            family.finish()
    except SetupError as second:
        if isinstance(error, SetupError) and error.args:
            error.args = (f"{error.args[0]}; then: {second}", *error.args[1:])
        elif not isinstance(error, SetupError):
            raise


def setup(
    port: str,
    protocol: str,
    *,
    rate: float | None = None,
    outputs: str | tuple[str, ...] | None = None,
    baud: int | None = None,
    save: bool = False,
    query: bool = False,
    port_baud: int | None = None,
    record: str | os.PathLike | None = None,
    timeout: float | None = None,
    retries: int | None = None,
    confirm: bool = True,
) -> SetupReport:
    """Set up the ``protocol`` device on ``port`` (a device path or a URL) and return what it
    did (`SetupReport`).

    ``rate`` (Hz) and ``outputs`` (names of `orientbridge.protocols.setups.OUTPUTS`, a comma
    list or a tuple) are what it should send; ``baud`` moves it to another baud rate (checked,
    else put back); ``save`` stores the result in the device (never done without it);
    ``query`` reads the configuration back (``report.config``). ``port_baud`` is the rate the
    device talks at now (default: the protocol's). ``record`` writes both directions to a log
    (``.oblog``) that ``replay://`` plays back as a regression test. ``timeout`` (s per try)
    and ``retries`` override the family's. Raises a `SetupError` (see the module docstring).
    """
    request = SetupRequest(rate=rate, outputs=outputs, baud=baud, save=save, query=query)
    family = check_request(protocol, request)
    parser = get_parser(protocol)
    port_baud = int(port_baud or type(parser).default_baud)
    log = None
    if record is not None:  # before the port: a file that cannot be written leaves it untouched
        log = create_log(
            record,
            protocol=protocol,
            baud=port_baud,
            port=str(port),
            extra={"setup": _request_text(request)},
        )
    try:
        serial_port = open_port(port, baudrate=port_baud, timeout=0.02)
    except (OSError, ValueError) as exc:
        if log is not None:
            log.close()
        raise PortUnavailable(f"cannot open {port}: {exc}") from None
    try:
        link = Link(
            serial_port,
            parser,
            timeout=family.timeout if timeout is None else timeout,
            retries=family.retries if retries is None else retries,
            **(_recording(log, serial_port) if log is not None else {}),
        )
        return run_setup(link, protocol, request, confirm=confirm)
    except OSError as exc:  # the port went away mid-conversation
        raise NoAnswer(f"{port}: {exc}") from None
    finally:
        try:
            serial_port.close()
        finally:
            if log is not None:
                log.close()


def _request_text(request: SetupRequest) -> dict:
    return {k: v for k, v in vars(request).items() if v not in (None, False)}


def _recording(log, port) -> dict:
    """``on_tx`` / ``on_rx`` that write a conversation to ``log`` (times: a timed port's own,
    else ns since the link started; a write takes the time of the last bytes received)."""
    timed = hasattr(port, "read_chunk")
    t0 = time.monotonic_ns()
    last = [0]

    def stamp(t_ns: int | None) -> int:
        if timed:
            if t_ns is not None:
                last[0] = t_ns
            return last[0]
        return time.monotonic_ns() - t0

    return {
        "on_tx": lambda data: log.write(TX, data, stamp(None)),
        "on_rx": lambda t_ns, data: log.write(RX, data, stamp(t_ns)),
    }
