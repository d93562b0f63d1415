"""``orientbridge simulate imu``: a simulated IMU on a pseudo-terminal, for other people's drivers.

    orientbridge simulate imu vectornav --pty-link /tmp/vn100
    orientbridge simulate imu "imusim://bno08x-shtp?motion=nod" --pty-link /tmp/bno

serves the simulated device of ``imusim://`` (a protocol name, or a whole ``imusim://`` URL with
its options) on a pty, points the symlink at it, prints the path and runs until Ctrl-C (or
SIGTERM, or ``--duration`` seconds, in real time). A driver that opens a device path itself
(rsl-comm-py, vectornav-vn200, witmotion, pymavlink, ...) talks to it unchanged: the device
streams and answers as the real one does.
"""

from __future__ import annotations

import signal
import sys
import threading
import time

from orientbridge.cli.common import CliError


def add_parser(kinds) -> None:
    imu = kinds.add_parser(
        "imu",
        help="a simulated IMU on a pseudo-terminal",
        description="Serve a simulated IMU (imusim://) on a pty whose path the symlink "
        "--pty-link points to; runs until Ctrl-C.",
    )
    imu.add_argument(
        "device", metavar="PROTOCOL_OR_URL", help="e.g. vectornav, or imusim://mip?sets=both"
    )
    imu.add_argument("--pty-link", required=True, help="symlink to create, pointing at the pty")
    imu.add_argument(
        "--duration", type=float, help="stop after this many seconds (default: run until Ctrl-C)"
    )
    imu.set_defaults(func=run_imu)


def run_imu(args) -> int:
    from serial.serialutil import SerialException

    from orientbridge.ports import open_port
    from orientbridge.ports.pty_bridge import PtyBridge  # POSIX only

    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0 seconds, got {args.duration:g}")
    url = args.device if "://" in args.device else f"imusim://{args.device}"
    if not url.startswith("imusim://"):
        raise CliError(f"simulate imu takes a protocol or an imusim:// URL, not {args.device!r}")
    try:
        port = open_port(url, timeout=0)
    except (SerialException, ValueError) as exc:
        raise CliError(str(exc)) from None
    bridge = PtyBridge(port, args.pty_link)
    try:
        path = bridge.start()
    except OSError as exc:
        port.close()
        raise CliError(f"cannot create the pty link {args.pty_link}: {exc}") from None

    def _terminate(signum, frame):
        raise KeyboardInterrupt

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        print(path, flush=True)
        print(f"serving {url} on {bridge.slave_name}; Ctrl-C to stop", file=sys.stderr, flush=True)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not bridge.wait(0.2):
            if deadline is not None and time.monotonic() >= deadline:
                break
    except KeyboardInterrupt:
        pass
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        bridge.stop()
        port.close()
    if bridge.error is not None:
        print(f"orientbridge simulate: pty failed: {bridge.error}", file=sys.stderr)
        return 1
    print(f"served {port.bytes_written} bytes from the host", file=sys.stderr)
    return 0
