"""``orientbridge simulate servos``: simulated Dynamixel servos on a pseudo-terminal
(``simulate imu``, a simulated IMU on one: `orientbridge.cli._simulate_imu`).

    orientbridge simulate servos --ids 1,2 --model XM430-W350 --baud 1000000 --pty-link /tmp/dxl

creates a pty, points the symlink ``/tmp/dxl`` at it, prints the path and serves until Ctrl-C
(or SIGTERM, or ``--duration`` seconds). Any tool that opens a serial device path works with
it, the stock ``dynamixel_sdk.PortHandler("/tmp/dxl")`` included.
"""

from __future__ import annotations

import math
import sys
import time

from orientbridge.cli import _contract
from orientbridge.cli._simulate_imu import add_parser as add_imu_parser
from orientbridge.cli.common import CliError
from orientbridge.dxlsim.faults import FaultConfig
from orientbridge.dxlsim.options import (
    DEFAULT_MODEL,
    SimOptions,
    parse_models,
    parse_positions,
    parse_protocols,
)
from orientbridge.dynamixel.ids import parse_ids


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="run simulated devices (servos or an IMU on a pty)",
        description="Run simulated devices for tools that open a device path.",
    )
    kinds = parser.add_subparsers(dest="device", metavar="DEVICE")
    servos = kinds.add_parser(
        "servos",
        help="simulated Dynamixel servos on a pseudo-terminal",
        description="Serve simulated Dynamixel servos on a pty whose path the symlink "
        "--pty-link points to; runs until Ctrl-C.",
    )
    servos.add_argument("--ids", default="1", help="servo IDs, e.g. 1,2 or 1-4 (default 1)")
    servos.add_argument(
        "--model",
        default=DEFAULT_MODEL,
        help=f"servo model for all IDs, or per ID 1:XM430-W350,2:XL330-M288 "
        f"(default {DEFAULT_MODEL})",
    )
    servos.add_argument(
        "--baud",
        default="1000000",
        help="the rate the servos are set to: a client at another rate gets no reply, as on a "
        "real bus; 'any': they answer a client at any rate (default 1000000)",
    )
    servos.add_argument(
        "--protocol",
        default="",
        help="1 or 2 for all, or per ID 1:1,2:2 for X-series servos switched to their other "
        "protocol (default: each model's own: X series 2.0, AX-12A and MX-28 1.0)",
    )
    servos.add_argument("--pty-link", required=True, help="symlink to create, pointing at the pty")
    faults = servos.add_argument_group("fault injection")
    faults.add_argument("--drop", type=float, default=0.0, help="probability a reply is lost")
    faults.add_argument(
        "--corrupt", type=float, default=0.0, help="probability a reply's CRC is broken"
    )
    faults.add_argument("--late", type=float, default=0.0, help="probability a reply is late")
    faults.add_argument("--late-ms", type=float, default=50.0, help="delay of a late reply")
    faults.add_argument(
        "--overload", default="", help="IDs that trip an overload error after their first goal"
    )
    faults.add_argument(
        "--overload-after", type=float, default=0.0, help="seconds from that goal to the trip"
    )
    faults.add_argument("--seed", type=int, help="seed of the fault decisions")
    servos.add_argument(
        "--positions", default="", help="start positions in raw counts, e.g. 1:1024,2:3072"
    )
    servos.add_argument("--boot-ms", type=float, default=100.0, help="reboot time (default 100)")
    servos.add_argument("--firmware", type=int, help="firmware version the servos report")
    servos.add_argument(
        "--duration", type=float, help="stop after this many seconds (default: run until Ctrl-C)"
    )
    servos.set_defaults(func=run_servos)
    add_imu_parser(kinds)
    parser.set_defaults(func=lambda args: _no_device(parser))


def _no_device(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _options(args) -> SimOptions:
    try:
        ids = parse_ids(args.ids, "--ids ")
        if not ids:
            raise ValueError("no servo IDs; type e.g. --ids 1,2")
        baud = parse_baud(args.baud)
        if not args.boot_ms >= 0:
            raise ValueError("--boot-ms must be >= 0 ms, e.g. --boot-ms 100")
        if args.firmware is not None and not 0 <= args.firmware <= 255:
            raise ValueError("--firmware is one byte, 0..255, e.g. --firmware 52")
        overload = parse_ids(args.overload, "--overload ")
        absent = sorted(set(overload) - set(ids))
        if absent:
            raise ValueError(
                f"--overload names ID {', '.join(map(str, absent))}, which is not in --ids "
                f"{args.ids}; give IDs of simulated servos, e.g. --overload {ids[0]}"
            )
        fault_config = FaultConfig(
            drop=args.drop,
            corrupt=args.corrupt,
            late=args.late,
            late_s=args.late_ms / 1000.0,
            overload=frozenset(overload),
            overload_after_s=args.overload_after,
            seed=args.seed,
        )
        return SimOptions(
            ids=ids,
            baud=baud,
            models=parse_models(args.model, ids),
            protocol=parse_protocols(args.protocol, ids, flag="--protocol "),
            protocol_flag="--protocol ",
            faults=fault_config,
            boot_s=args.boot_ms / 1000.0,
            firmware=args.firmware,
            positions=parse_positions(args.positions, ids),
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None


def parse_baud(text: str) -> int | None:
    """``--baud``: a rate in bits/s, or ``any`` (None: the servos hear any rate)."""
    if text.strip().lower() == "any":
        return None
    try:
        rate = int(text)
    except ValueError:
        rate = 0
    if rate <= 0:
        raise ValueError(
            f"--baud {text!r} is not a rate; type a positive rate in bits/s, e.g. --baud 1000000, "
            "or --baud any"
        )
    return rate


def run_servos(args) -> int:
    from orientbridge.dxlsim.pty_server import LinkInUseError, PtyServer  # POSIX only

    if args.duration is not None and not args.duration > 0:
        raise CliError(
            f"--duration must be > 0 seconds, got {args.duration:g}; leave it out to serve "
            "until Ctrl-C"
        )
    options = _options(args)
    try:
        if options.baud is None:  # --baud any: wire time at the client's rate, heard at any
            bus = options.build(1_000_000, match_baud=False)
        else:
            bus = options.build(options.baud, match_baud=True)
    except ValueError as exc:
        raise CliError(f"{exc}; choose another --baud") from None
    server = PtyServer(bus, args.pty_link)
    try:
        path = server.start()
    except LinkInUseError as exc:
        raise CliError(
            f"{exc}; stop that simulator or choose another --pty-link", status=3
        ) from None
    except OSError as exc:
        raise CliError(f"cannot create the pty link {args.pty_link}: {exc}") from None

    status = _contract.OK
    try:
        print(path, flush=True)
        names = ", ".join(
            f"{i}:{options.models[i].name} (P{options.protocols[i]})" for i in options.ids
        )
        rate = "any baud rate" if options.baud is None else f"{options.baud} baud"
        print(
            f"serving servos {names} at {rate} on {server.slave_name}; Ctrl-C to stop",
            file=sys.stderr,
            flush=True,
        )
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not server.wait(0.2):
            if deadline is not None and time.monotonic() >= deadline:
                break
    except _contract.INTERRUPTS as exc:  # Ctrl-C, SIGTERM, SIGHUP: 130, 143, 129
        status = _contract.interrupted_status(exc)
    finally:
        with _contract.signals_held():
            server.stop()
    if server.error is not None:
        print(f"orientbridge simulate: pty failed: {server.error}", file=sys.stderr)
        return _contract.FAILURE
    stats = bus.stats
    print(
        f"served {stats.instructions} instructions, {stats.replies} replies",
        file=sys.stderr,
    )
    for line in servo_summary(bus):
        print(line, file=sys.stderr)
    return status


def servo_summary(bus) -> list[str]:
    """One line per servo: torque, position (raw and degrees), hardware error, watchdog."""
    lines = []
    for dxl_id, servo in sorted(bus.servos.items()):
        with bus.lock:
            servo.advance(bus.clock.now())
            degrees = math.degrees(servo.position_rad)
            torque = "on" if servo.torque_enabled else "off"
            text = (
                f"  ID {dxl_id} {servo.model.name}: torque {torque}, "
                f"position {round(servo.position_raw)} ({degrees:+.1f} deg)"
            )
            if servo.hardware_error:
                text += f", hardware error 0x{servo.hardware_error:02X}"
            if servo.watchdog_tripped:
                text += ", watchdog tripped"
        lines.append(text)
    return lines
