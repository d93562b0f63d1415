"""`orientbridge servos scan`: find the Dynamixel servos on a port."""

from __future__ import annotations

import sys

from orientbridge.cli._contract import SERVO_BUS, USAGE
from orientbridge.cli.common import CliError
from orientbridge.dynamixel import latency
from orientbridge.dynamixel.errors import DynamixelError
from orientbridge.dynamixel.ids import parse_ids as parse_id_list
from orientbridge.dynamixel.scan import MAX_SCAN_ID, format_table, scan, torque_off


def parse_ids(text: str) -> list[int]:
    """``"1,2,5-9"`` -> [1, 2, 5, 6, 7, 8, 9]; IDs 0..252 (`orientbridge.dynamixel.ids`)."""
    advice = f"--ids {text!r}: give IDs in 0-{MAX_SCAN_ID} and ranges, such as --ids 1,2,5-9"
    try:
        ids = sorted(parse_id_list(text))
    except ValueError:
        raise CliError(advice) from None
    if not ids:
        raise CliError(advice)
    return ids


def parse_bauds(text: str | None) -> list[int] | str | None:
    if text is None:
        return None
    if text.strip().lower() == "all":
        return "all"
    try:
        rates = [int(x) for x in text.replace("_", "").split(",") if x.strip()]
    except ValueError:
        raise CliError(
            f"--baud {text!r}: give bits per second, e.g. --baud 57600,1000000"
        ) from None
    if not rates or min(rates) <= 0:
        raise CliError(f"--baud {text!r}: give positive rates, e.g. --baud 1000000")
    return rates


def parse_protocols(text: str) -> tuple[float, ...]:
    choices = {"1": (1.0,), "1.0": (1.0,), "2": (2.0,), "2.0": (2.0,), "both": (2.0, 1.0)}
    if text not in choices:
        raise CliError(f"--protocol {text!r}: use 1, 2 or both")
    return choices[text]


def check_latency(latency_ms: float | None) -> None:
    if latency_ms is not None and not 0 <= latency_ms <= 1000:
        raise CliError(
            f"--latency-ms {latency_ms:g}: give the adapter latency in ms, 0..1000, e.g. "
            "--latency-ms 16 (FTDI default); leave it out to read it from the adapter"
        )


def run_scan(args) -> int:
    check_latency(args.latency_ms)
    ids = parse_ids(args.ids)
    bauds = parse_bauds(args.baud)
    protocols = parse_protocols(args.protocol)
    warning = latency.latency_warning(args.port)
    if warning:
        print(f"warning: {warning}", file=sys.stderr)
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    try:
        found = scan(
            args.port,
            baudrates=bauds,
            protocols=protocols,
            ids=ids,
            latency_ms=args.latency_ms,
            progress=progress,
        )
    except DynamixelError as exc:  # port errors carry their own advice
        raise CliError(str(exc), status=SERVO_BUS) from None
    if not found:
        print(
            f"no servo answered on {args.port}; check power (the servos need their own supply), "
            "wiring and the adapter, or widen --baud/--ids/--protocol",
            file=sys.stderr,
        )
        return SERVO_BUS
    print(format_table(found))
    if any(s.baudrate is None for s in found):
        print(
            "note: BAUD 'any': those servos answered at every baud rate tried; the port does not "
            "model baud rates (a pty or simulator)",
            file=sys.stderr,
        )
    return 0


def run_torque_off(args) -> int:
    """Find the servos like ``scan``, then switch their torque off, each on its own bus."""
    check_latency(args.latency_ms)
    ids = parse_ids(args.ids)
    bauds = parse_bauds(args.baud)
    protocols = parse_protocols(args.protocol)
    try:
        found = scan(
            args.port, baudrates=bauds, protocols=protocols, ids=ids, latency_ms=args.latency_ms
        )
        if not found:
            print(f"no servo answered on {args.port}; nothing to switch off", file=sys.stderr)
            return SERVO_BUS
        failed = torque_off(args.port, found, latency_ms=args.latency_ms)
    except DynamixelError as exc:
        raise CliError(str(exc), status=SERVO_BUS) from None
    for servo in found:
        state = "FAILED" if servo.dxl_id in failed else "torque off"
        print(f"ID {servo.dxl_id} ({servo.model}, protocol {servo.protocol:.1f}): {state}")
    for dxl_id, reason in failed.items():
        print(f"ID {dxl_id}: {reason}", file=sys.stderr)
    return SERVO_BUS if failed else 0


def _add_selection_arguments(parser) -> None:
    parser.add_argument(
        "--port", required=True, help="device path or URL, e.g. /dev/ttyUSB0 or dxlsim://?ids=1,2"
    )
    parser.add_argument(
        "--baud",
        help="comma-separated baud rates, or 'all' to add the slow ones such as 9600 "
        "(default: each protocol's common rates)",
    )
    parser.add_argument("--protocol", default="both", help="1, 2 or both (default: both)")
    parser.add_argument("--ids", default=f"0-{MAX_SCAN_ID}", help="IDs, e.g. 1,2,5-9")
    parser.add_argument(
        "--latency-ms",
        type=float,
        default=None,
        help="adapter latency planned into each reply timeout, ms (default: the USB latency "
        "timer; 1 for URLs; else 4). Raise it if servos are missed",
    )


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "servos",
        help="Dynamixel servo tools (scan, torque-off)",
        description="Dynamixel servo tools.",
    )
    sub = parser.add_subparsers(dest="servos_command", metavar="ACTION")
    scan_parser = sub.add_parser(
        "scan",
        help="find the servos on a port: ID, model, firmware, baud, protocol",
        description=(
            "Ping every ID across the common baud rates and both protocols (Protocol 2.0 by "
            "broadcast ping). Warns when a USB adapter's latency timer is above 1 ms."
        ),
    )
    _add_selection_arguments(scan_parser)
    scan_parser.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    scan_parser.set_defaults(func=run_scan)
    off_parser = sub.add_parser(
        "torque-off",
        help="switch off the torque of every servo found (e.g. left on after a crash)",
        description=(
            "Find the servos as `scan` does, then switch their torque off, confirming each. "
            "Give --baud/--protocol/--ids when you know them: it is much faster."
        ),
    )
    _add_selection_arguments(off_parser)
    off_parser.set_defaults(func=run_torque_off)
    parser.set_defaults(func=lambda args: (parser.print_help(sys.stderr), USAGE)[1])
