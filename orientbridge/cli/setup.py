"""``orientbridge setup``: set an IMU's output rate and content (and baud), saved or not; and
``--setup KEY=VALUE`` of the streaming commands (set up before streaming, never saved)."""

from __future__ import annotations

import argparse
import math
import sys

from orientbridge.cli._contract import IMU_SOURCE, USAGE
from orientbridge.cli._io import (
    AUTO,
    baud_argument,
    check_baud,
    check_protocol,
    check_record_path,
    detect_source,
    number_argument,
    port_hint,
    say,
    setup_message,
    setup_status,
)
from orientbridge.cli.common import CliError
from orientbridge.protocols.setups import (
    OUTPUTS,
    BadRequest,
    SetupError,
    SetupRequest,
)

#: ``--setup`` keys (binding) and what they take.
SETUP_KEYS = {"rate": "HZ", "outputs": "LIST"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "setup",
        help="set an IMU's output rate and content (and baud rate), saved or not",
        description="Talk to the IMU in its own commands: set the orientation output rate "
        "(--rate) and what it sends (--outputs), move it to another baud rate (--baud, checked "
        "at the new rate or put back), store that in the device (--save: never without it) and "
        "read its configuration back (--query, printed on stdout). A rate the device cannot do "
        "becomes the nearest it can, said in one line.",
    )
    p.add_argument(
        "--port",
        required=True,
        help="device path (/dev/ttyUSB0, COM3) or URL (imusim://xsens, replay://setup.oblog)",
    )
    p.add_argument("--protocol", required=True, help="IMU protocol name, or auto to detect it")
    p.add_argument(
        "--baud",
        type=number_argument(int, "--baud", "230400"),
        metavar="N",
        help="move the device to N baud (the port follows, and the device must be heard there)",
    )
    p.add_argument(
        "--port-baud",
        type=baud_argument,
        metavar="N",
        help="the baud rate the device talks at now (default: the protocol's; auto: detect it)",
    )
    p.add_argument(
        "--rate",
        type=number_argument(float, "--rate", "100"),
        metavar="HZ",
        help="orientation output rate, Hz",
    )
    p.add_argument(
        "--outputs",
        metavar="LIST",
        help=f"what the device sends, a comma list of: {', '.join(OUTPUTS)}",
    )
    p.add_argument("--save", action="store_true", help="store the settings in the device's memory")
    p.add_argument(
        "--query", action="store_true", help="read back and print the device's configuration"
    )
    p.add_argument(
        "--record",
        metavar="FILE",
        help="record the conversation, both directions (.oblog; replay:// plays it back)",
    )
    p.add_argument("--force", action="store_true", help="let --record overwrite an existing FILE")
    p.add_argument(
        "--timeout",
        type=number_argument(float, "--timeout", "0.5"),
        metavar="S",
        help="seconds to wait for each answer (default: the family's)",
    )
    p.add_argument(
        "--retries",
        type=number_argument(int, "--retries", "2"),
        metavar="N",
        help="tries after the first for each command (default: the family's)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from orientbridge.setup import PortUnavailable, check_request, setup

    protocol = check_protocol(args.protocol)
    check_baud(args.baud)
    check_baud(args.port_baud)
    if args.rate is not None and not (args.rate > 0 and math.isfinite(args.rate)):
        raise CliError(f"bad --rate {args.rate:g}; type a positive rate in Hz, e.g. --rate 100")
    if args.timeout is not None and not args.timeout > 0:
        raise CliError(f"bad --timeout {args.timeout:g}; type seconds, e.g. --timeout 0.5")
    if args.retries is not None and args.retries < 0:
        raise CliError(f"bad --retries {args.retries}; type 0 or more, e.g. --retries 2")
    if args.record is not None:
        check_record_path(args.record, args.force)
    try:
        request = SetupRequest(
            rate=args.rate, outputs=args.outputs, baud=args.baud, save=args.save, query=args.query
        )
        if not (request.changes or request.save or request.query):
            raise CliError(
                "nothing to do: give --rate HZ, --outputs LIST, --baud N, --save or --query"
            )
        if protocol != AUTO:
            check_request(protocol, request)  # refused before the port is touched
    except BadRequest as exc:
        raise CliError(str(exc), status=USAGE) from None
    port_baud = args.port_baud
    if protocol == AUTO or port_baud == AUTO:
        protocol, port_baud, sniffed = detect_source(args.port, protocol, port_baud)
        protocol = str(protocol)  # the set-up families go by name
        if sniffed is not None:
            sniffed.close()  # the set-up opens the port itself, at the rate found
    try:
        report = setup(
            args.port,
            protocol,
            rate=request.rate,
            outputs=request.outputs,
            baud=request.baud,
            save=request.save,
            query=request.query,
            port_baud=port_baud,
            record=args.record,
            timeout=args.timeout,
            retries=args.retries,
        )
    except PortUnavailable as exc:
        raise CliError(f"{exc}; {port_hint(args.port)}", status=IMU_SOURCE) from None
    except SetupError as exc:
        message = setup_message(exc, "--port-baud", auto=True)
        raise CliError(message, status=setup_status(exc)) from None
    for note in report.notes:
        say(note)
    if report.config is not None:
        lines = [f"protocol: {protocol}", *report.config.lines()]
        sys.stdout.write("".join(f"{line}\n" for line in lines))
        sys.stdout.flush()
    if request.changes or request.save:
        say(report.summary())
    if args.record:
        say(f"recording: {args.record}")
    return 0


# ------------------------------------------------------------------------------ --setup


def add_setup_argument(p: argparse.ArgumentParser) -> None:
    """``--setup KEY=VALUE`` (repeatable) for a streaming command."""
    p.add_argument(
        "--setup",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set the device up before streaming, not saved (repeatable): rate=HZ, "
        f"outputs=LIST (of {', '.join(OUTPUTS)}); e.g. --setup rate=200",
    )


def setup_request(entries: list[str] | None) -> SetupRequest | None:
    """The `SetupRequest` of ``--setup`` entries (None if there are none); CliError otherwise."""
    if not entries:
        return None
    values: dict[str, str] = {}
    for entry in entries:
        key, sep, value = entry.partition("=")
        key = key.strip().lower()
        if not sep or key not in SETUP_KEYS or not value.strip():
            keys = " or ".join(f"{k}={v}" for k, v in SETUP_KEYS.items())
            raise CliError(f"bad --setup {entry!r}; type --setup {keys}, e.g. --setup rate=200")
        values[key] = value.strip()
    rate = None
    if "rate" in values:
        try:
            rate = float(values["rate"])
        except ValueError:
            rate = math.nan
        if not (rate > 0 and math.isfinite(rate)):
            raise CliError(f"bad --setup rate={values['rate']}; type a rate in Hz, e.g. rate=200")
    try:
        return SetupRequest(rate=rate, outputs=values.get("outputs"))
    except BadRequest as exc:
        raise CliError(f"--setup: {exc}", status=USAGE) from None


def check_setup(protocol: str | None, request: SetupRequest | None) -> None:
    """Refuse a ``--setup`` the protocol cannot take, before the port is opened."""
    if request is None or protocol in (None, AUTO):
        return
    from orientbridge.setup import check_request

    try:
        check_request(protocol, request)
    except BadRequest as exc:
        raise CliError(f"--setup: {exc}", status=USAGE) from None


def say_setup(reader) -> None:
    """The notes and summary of the set-up a reader ran (if any), on stderr."""
    report = getattr(reader, "setup_report", None)
    if report is None:
        return
    for note in report.notes:
        say(note)
    say(f"set up: {report.summary()}")
