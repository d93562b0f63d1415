"""``orientbridge listen zenoh[:KEY] | ros2[:TOPIC]``: print what arrives, as ``stream`` does."""

from __future__ import annotations

import math
import sys
import time

from orientbridge.cli import _contract, _net
from orientbridge.cli._io import (
    add_output_arguments,
    close_output,
    counters_line,
    open_output,
    say,
)
from orientbridge.cli.common import CliError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "listen",
        help="print IMU samples published over Zenoh or ROS 2 (stream --publish)",
        description="Subscribe to a Zenoh key (default orientbridge/*/imu: every protocol) or a "
        "ROS 2 topic (default /imu/data, sensor_msgs/msg/Imu) and show the samples that "
        "arrive: a live table on a terminal, JSON Lines or CSV otherwise (Zenoh's JSON Lines "
        "exactly as published; ROS 2 messages as samples in ENU/FLU). Needs orientbridge[zenoh] "
        "or orientbridge[ros2].",
    )
    p.add_argument(
        "source",
        metavar="zenoh[:KEY]|ros2[:TOPIC]",
        help="zenoh, zenoh:KEY (wildcards * **), ros2 or ros2:TOPIC[?type=TYPE] (TYPE: "
        "sensor_msgs/msg/Imu, geometry_msgs/msg/QuaternionStamped, PoseStamped, PointStamped)",
    )
    add_output_arguments(p)
    _net.add_session_arguments(p)
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--count", type=int, metavar="N", help="stop after N samples")
    p.set_defaults(func=run)


class _Payloads:
    """JSONL output that prints each Zenoh sample's payload as it arrived (byte for byte)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, sample, t) -> None:
        self.stream.write(sample.extra["payload"].decode("utf-8") + "\n")
        self.stream.flush()

    def close(self) -> None:
        self.stream.flush()


def run(args) -> int:
    from orientbridge.net import scheme_of

    scheme = scheme_of(args.source)
    if scheme is None:
        raise CliError(
            f"cannot listen to {args.source!r}; type zenoh[:KEY] or ros2[:TOPIC] "
            "(e.g. orientbridge listen zenoh:orientbridge/xsens/imu, orientbridge listen "
            "ros2:/imu/data)"
        )
    if scheme != "zenoh" and (args.zenoh_connect or args.zenoh_listen):
        raise CliError("--zenoh-connect/--zenoh-listen apply to a zenoh source only")
    if args.count is not None and args.count <= 0:
        raise CliError(f"--count must be a positive number of samples, got {args.count}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise CliError(f"--duration must be > 0 seconds, got {args.duration}; e.g. --duration 10")
    source = _net.open_source(args.source, args)
    fmt = args.format or ("table" if sys.stdout.isatty() else "jsonl")
    args.format = fmt
    out = None
    status = _contract.OK
    try:
        if fmt == "jsonl" and scheme == "zenoh":
            out = _Payloads(sys.stdout)
        else:
            out = open_output(args, f"orientbridge listen  {source.url}", lambda: source.stats)
        where = f"Zenoh key {source.key}" if scheme == "zenoh" else _ros2_where(source)
        say(f"listening on {where} (Ctrl-C to stop)")
        pump(source, out, args)
    except _contract.INTERRUPTS as exc:
        say("interrupted")
        status = _contract.interrupted_status(exc)
    except BrokenPipeError:  # stdout's reader went away: the counters below still count
        _contract.stdout_gone()
    finally:
        close_output(out)
        source.close()
        say(counters_line(f"{scheme} {source.key}", source.stats))
        if source.stats.unknown_frames:
            say(f"{source.stats.unknown_frames} malformed payloads skipped ({source.last_error})")
        if source.stats.bad_quaternions:
            say(
                f"{source.stats.bad_quaternions} zero/NaN orientations refused "
                f"({source.last_error})"
            )
    if status == _contract.OK and source.stats.samples == 0:
        hint = getattr(source, "stall_hint", None) or f"is anything publishing on {source.key}?"
        say(f"no sample received: {hint}")
        status = _contract.FAILURE
    return status


def _ros2_where(source) -> str:
    return f"ROS 2 topic {source.topic} ({source.type_name}; {source.discovery.describe()})"


def pump(source, out, args) -> None:
    deadline = None if args.duration is None else time.monotonic() + args.duration
    n = 0
    while True:
        for sample in source.read(0.2):
            out.write(sample, source.seconds(sample))
            n += 1
            if args.count is not None and n >= args.count:
                return
        if deadline is not None and time.monotonic() >= deadline:
            return
