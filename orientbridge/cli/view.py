"""`orientbridge view`: a live 3D view of an IMU (and a gimbal to steer) in the browser."""

from __future__ import annotations

import math
import sys
import time

from orientbridge.cli import _contract
from orientbridge.cli._io import add_protocol_epilog, check_protocol, open_imu
from orientbridge.cli.common import CliError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view",
        help="live 3D view of an IMU in the browser; with --servo-port, steer the gimbal",
        description=(
            "Serve a local web page showing the IMU's orientation as a 3D body with its axes, "
            "its Euler angles, the gimbal-lock margin and the sample rate. With --servo-port "
            "the page also shows the pan-tilt's target and achieved pointing, and dragging on "
            "its ArcBall sets the target. Torque goes off when view ends. "
            "The page is served on the loopback address unless --http names another."
        ),
    )
    p.add_argument(
        "--port",
        required=True,
        help="IMU port: /dev/ttyUSB0, imusim://xsens, ..., or a network source zenoh[:KEY] or "
        "ros2[:TOPIC][?type=TYPE]",
    )
    p.add_argument(
        "--protocol",
        help="IMU protocol: a name listed below, or auto to detect it from the first bytes; "
        "not needed for zenoh/ros2",
    )
    add_protocol_epilog(p)
    p.add_argument("--baud", type=int, default=None, help="IMU baud rate (protocol default)")
    p.add_argument("--servo-port", help="servo bus port: /dev/ttyUSB1, dxlsim://?ids=1,2, ...")
    p.add_argument("--config", metavar="FILE", help="gimbal TOML file (see examples/gimbal.toml)")
    p.add_argument(
        "--http",
        default="127.0.0.1:8765",
        metavar="HOST:PORT",
        help="address to serve on (default 127.0.0.1:8765; port 0 picks a free one)",
    )
    p.add_argument(
        "--euler", default="ZYX", metavar="SEQ", help="Euler sequence shown (default ZYX)"
    )
    p.add_argument(
        "--lock-margin",
        type=float,
        default=5.0,
        metavar="DEG",
        help="gimbal-lock margin shown red inside DEG degrees (default 5)",
    )
    p.add_argument(
        "--recover", action="store_true", help="reboot and restore a servo that reports a fault"
    )
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S s")
    from orientbridge.cli import _net

    _net.add_publish_arguments(p, joints=True)
    from orientbridge.cli.setup import add_setup_argument

    add_setup_argument(p)
    p.set_defaults(func=run)


def parse_http(text: str) -> tuple[str, int]:
    """(host, port) of ``HOST:PORT`` (IPv6 as ``[::1]:8765``); CliError if malformed."""
    example = "e.g. --http 127.0.0.1:8765"
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise CliError(f"--http needs HOST:PORT, got {text!r}; {example}")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise CliError(f"--http port must be 0..65535, got {port!r}; {example}")
    return host, number


def check_euler(seq: str) -> str:
    from orientbridge.rotation import quat_to_euler

    try:
        quat_to_euler((1.0, 0.0, 0.0, 0.0), seq)
    except ValueError as exc:
        raise CliError(f"--euler: {exc}; e.g. --euler ZYX (intrinsic) or --euler xyz") from None
    return seq


def run(args) -> int:
    from orientbridge.cli import _net
    from orientbridge.view.server import is_loopback

    remote = _net.is_source(args.port)
    if remote:
        _net.check_source(args.port)
    elif args.protocol is None:
        raise CliError(
            "view needs --protocol for a serial IMU: type --protocol NAME, or --protocol auto "
            "to detect it (`orientbridge view -h` lists the names)"
        )
    else:
        check_protocol(args.protocol)
    if args.baud is not None and not args.baud > 0:
        raise CliError(
            f"--baud must be a positive rate in bits/s, got {args.baud}; e.g. --baud 115200"
        )
    from orientbridge.cli.setup import check_setup, setup_request

    args.setup = setup_request(args.setup)
    if args.setup is not None and remote:
        raise CliError("--setup sets up a serial IMU; a network source has nothing to set up")
    check_setup(args.protocol, args.setup)
    _net.check_publish(args, source=args.port if remote else None)
    host, port = parse_http(args.http)
    seq = check_euler(args.euler)
    if not (math.isfinite(args.lock_margin) and 0 <= args.lock_margin < 90):
        raise CliError(
            f"--lock-margin must be 0..90 degrees, got {args.lock_margin}; e.g. --lock-margin 5"
        )
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0 seconds, got {args.duration}; e.g. --duration 10")
    config = None
    if args.servo_port or args.config:
        from orientbridge.cli import _gimbal

        config = _gimbal.load_gimbal_config(args.config, args.servo_port)
        _gimbal.warn_latency(config.port)
    if not is_loopback(host):
        print(
            f"warning: serving on {host}, not loopback: anyone who can reach this machine can "
            "watch the IMU" + (" and move the gimbal" if config else "") + "; use --http "
            "127.0.0.1:PORT to keep it local",
            file=sys.stderr,
        )
    from orientbridge.dynamixel.errors import DynamixelError
    from orientbridge.gimbal.rig import RigError

    view = _open(args, config, (host, port), seq)
    status = _contract.OK
    try:
        status = _serve(view, args.duration)
    except _contract.INTERRUPTS as exc:
        status = _contract.interrupted_status(exc)
    except (RigError, DynamixelError) as exc:  # the gimbal's set-up or its bus failed
        print(f"orientbridge view: error: {exc}", file=sys.stderr)
        status = _contract.SERVO_BUS
    finally:
        with _contract.signals_held() as caught:  # a second Ctrl-C must not cut the torque-off
            view.close()
        if caught:
            status = status or _contract.status_of(caught[0])
    if view.gimbal is not None:
        print("gimbal: torque off")
    return status


def _serve(view, duration) -> int:
    """Start, print the URL, then serve until ``duration`` passes (or Ctrl-C / SIGTERM)."""
    view.start()
    for note in view.gimbal.rig.notes if view.gimbal else ():
        print(f"note: {note}", file=sys.stderr)
    print(f"orientbridge view: open {view.url}  (Ctrl-C to stop)", flush=True)
    told = False
    end = None if duration is None else time.monotonic() + duration
    while end is None or time.monotonic() < end:
        view.wait(0.2 if end is None else max(0.0, min(0.2, end - time.monotonic())))
        gimbal = view.gimbal
        if gimbal is not None and gimbal.error and not gimbal.alive and not told:
            print(f"orientbridge view: {gimbal.error}", file=sys.stderr)
            told = True  # said once; the page keeps showing the IMU
    return 0


def _open(args, config, address, seq):
    from orientbridge.cli import _net
    from orientbridge.dynamixel.errors import BusError
    from orientbridge.gimbal.rig import RigError
    from orientbridge.view.server import HttpBindError, ViewServer

    if _net.is_source(args.port):
        reader = _net.open_source(args.port, args)
    else:
        reader = open_imu(args.port, args.protocol, args.baud, setup=args.setup)
        from orientbridge.cli.setup import say_setup

        say_setup(reader)
    protocol = reader.protocol or args.protocol or "imu"
    try:
        publishers = _net.open_publishers(args, protocol, joints=config is not None)
    except BaseException:
        reader.close()
        raise
    try:
        return ViewServer(
            args.port,
            protocol,
            baudrate=args.baud,
            gimbal_config=config,
            http=address,
            euler_seq=seq,
            lock_margin_deg=args.lock_margin,
            recover=args.recover,
            reader=reader,
            publishers=publishers,
        )
    except (BusError, RigError) as exc:
        raise CliError(f"servo port {config.port}: {exc}", status=_contract.SERVO_BUS) from None
    except HttpBindError as exc:
        raise CliError(
            f"cannot serve on {exc.strerror}; pick another address with --http 127.0.0.1:PORT "
            "(port 0 picks a free one)",
            status=_contract.FAILURE,
        ) from None
    except BaseException:
        reader.close()  # ViewServer closes it itself once it holds it; twice does no harm
        raise
