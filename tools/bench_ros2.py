"""Benchmark ROS 2 publishing over DDS: latency from a sample parsed to the message received by
a subscriber in another process, and sustained 1 kHz with no loss.

The sender feeds one frame at a time of a real protocol's bytes (``encode_sample``) to the
parser and publishes the Sample with `Ros2Publisher` (``sensor_msgs/msg/Imu``, CDR over Cyclone
DDS). The receiver is a second process running `Ros2Source` (the code behind ``listen``,
``follow --imu-port ros2:``: take + CDR decode + Sample) with a reliable reader, ROS 2's
default profile. Both processes stamp with the system-wide monotonic clock (Linux
CLOCK_MONOTONIC); the receiver reports each message's header stamp and arrival time, which the
sender maps back to when it parsed that sample. Discovery is ROS 2's LOCALHOST range (loopback
only, multicast off), on a random domain.

Anchor (same run): the same CDR payloads sent over a plain UDP socket on loopback to a receiver
process that decodes them with the same CDR decoder, so machines compare as ratios ("x udp").
Usage: ``python tools/bench_ros2.py [--count 2000] [--rate 100 400 1000] [--sustain 10]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orientbridge.net.ros2.discovery import loopback_has_multicast_flag  # noqa: E402
from orientbridge.protocols import Sample, get_parser, get_protocol  # noqa: E402
from orientbridge.ros.cdr import decode, encode  # noqa: E402
from orientbridge.ros.messages import IMU, imu_message, stamp_ns  # noqa: E402

TOPIC = "/bench/imu"


def frames(protocol: str, count: int) -> list[bytes]:
    cls = get_protocol(protocol)
    out = []
    for k in range(count):
        a = 0.002 * k
        q = (math.cos(a / 2), 0.0, math.sin(a / 2) * 0.6, math.sin(a / 2) * 0.8)
        sample = Sample(protocol, q, 0, seq=k & 0xFFFF, device_t=k * 0.001,
                        accel=(0.1, 0.2, 9.8), gyro=(0.01, 0.02, 0.03), mag=(0.2, 0.1, -0.4),
                        temp_c=25.0, status=3)  # fmt: skip
        out.append(cls.encode_sample(sample))
    return out


def percentiles(values: list[float]) -> tuple[float, float, float]:
    data = sorted(values)

    def rank(p):
        return data[max(0, math.ceil(p / 100 * len(data)) - 1)]

    return rank(50), rank(99), data[-1]


def paced(count: int, rate: float):
    start = time.monotonic()
    for k in range(count):
        due = start + k / rate
        while (left := due - time.monotonic()) > 0:
            time.sleep(left if left > 0.002 else 0)
        yield k


# ------------------------------------------------------------------------------ receivers


def receive_ros2(count: int, seconds: float) -> None:
    """Subscriber process: print "ready", then [stamp_ns, arrival_ns] pairs as one JSON line."""
    from orientbridge.net.ros2.subscriber import Ros2Source

    got = []
    with Ros2Source(TOPIC, reliable=True) as source:
        print("ready", flush=True)
        end = time.monotonic() + seconds
        while not source.matched and time.monotonic() < end:
            time.sleep(0.005)
        # discovery runs on each side on its own: the sender waits for this line too, so no
        # message goes out before this reader has matched the writer
        print("matched", flush=True)
        while len(got) < count and time.monotonic() < end:
            for s in source.read(0.05):
                got.append((s.extra["stamp_ns"], s.t_ns))  # t_ns: monotonic at arrival
    print(json.dumps(got), flush=True)


def receive_udp(count: int, seconds: float) -> None:
    """Anchor receiver: the same payloads over UDP, decoded by the same CDR decoder."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    print(f"ready {sock.getsockname()[1]}", flush=True)
    got = []
    end = time.monotonic() + seconds
    while len(got) < count and time.monotonic() < end:
        try:
            data = sock.recv(65536)
        except TimeoutError:
            continue
        msg = decode(IMU, data)
        got.append((stamp_ns(msg["header"]["stamp"]), time.monotonic_ns()))
    print(json.dumps(got), flush=True)


def start_receiver(kind: str, count: int, seconds: float):
    cmd = [sys.executable, __file__, "--receiver", kind, "--count", str(count),
           "--seconds", str(seconds)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline().split()
    if not line or line[0] != "ready":
        proc.kill()
        raise RuntimeError(f"the {kind} receiver did not start")
    return proc, (int(line[1]) if len(line) > 1 else None)


def collect(proc) -> dict[int, int]:
    out, _ = proc.communicate(timeout=120)
    return dict(json.loads(out.strip().splitlines()[-1]))


# ------------------------------------------------------------------------------ senders


def run_ros2(protocol: str, raw: list[bytes], rate: float):
    """(latencies us, sent, received) for ``raw`` paced at ``rate`` over DDS."""
    from orientbridge.net.ros2.publisher import Ros2Publisher

    seconds = len(raw) / rate + 60
    proc, _ = start_receiver("ros2", len(raw), seconds)
    parsed: dict[int, int] = {}
    with Ros2Publisher(TOPIC) as pub:
        end = time.monotonic() + 30
        while not pub.matched.get(TOPIC) and time.monotonic() < end:
            time.sleep(0.01)
        if proc.stdout.readline().strip() != "matched":
            proc.kill()
            raise RuntimeError("the ros2 receiver did not match the writer")
        parser = get_parser(protocol)
        for k in paced(len(raw), rate):
            for sample in parser.feed(raw[k], 0):
                t = k / rate
                parsed[pub.stamp_ns(t)] = time.monotonic_ns()
                pub.write(sample, t)
        received = collect(proc)
        errors = pub.errors
    lat = [(received[s] - parsed[s]) / 1000 for s in parsed if s in received]
    lost = [k for k, s in enumerate(parsed) if s not in received]
    return lat, len(parsed), len(received), errors, lost


def _lost(lost: list[int]) -> str:
    """Which messages did not arrive (by index), for the table."""
    if not lost:
        return ""
    shown = ", ".join(f"#{k}" for k in lost[:3]) + (" ..." if len(lost) > 3 else "")
    return f" (lost {shown})"


def run_udp(protocol: str, raw: list[bytes], rate: float):
    proc, port = start_receiver("udp", len(raw), len(raw) / rate + 60)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    parser = get_parser(protocol)
    anchor = time.time_ns()
    parsed: dict[int, int] = {}
    for k in paced(len(raw), rate):
        for sample in parser.feed(raw[k], 0):
            ns = anchor + round(k / rate * 1e9)
            parsed[ns] = time.monotonic_ns()
            sock.sendto(encode(IMU, imu_message(sample, ns)), ("127.0.0.1", port))
    received = collect(proc)
    sock.close()
    lat = [(received[s] - parsed[s]) / 1000 for s in parsed if s in received]
    return lat, len(parsed), len(received)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=2000, help="messages per rate")
    ap.add_argument("--protocol", default="xsens")
    ap.add_argument("--rate", type=float, nargs="*", default=[100, 400, 1000], help="Hz")
    ap.add_argument("--sustain", type=float, default=10.0, help="seconds at 1 kHz (0: skip)")
    ap.add_argument("--receiver", choices=("ros2", "udp"), help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, default=60.0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    # a loopback benchmark: this machine only, multicast off, a domain of its own
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randrange(1, 233)))
    os.environ.pop("CYCLONEDDS_URI", None)
    if not loopback_has_multicast_flag():
        print(
            "bench_ros2: lo has no MULTICAST flag, so Cyclone DDS would send a multicast probe "
            "on it; run `ip link set lo multicast on` first",
            file=sys.stderr,
        )
        return 2
    if args.receiver == "ros2":
        receive_ros2(args.count, args.seconds)
        return 0
    if args.receiver == "udp":
        receive_udp(args.count, args.seconds)
        return 0
    raw = frames(args.protocol, args.count)
    size = len(encode(IMU, imu_message(get_parser(args.protocol).feed(raw[0], 0)[0], 0)))
    print(
        f"{args.protocol}: {args.count} sensor_msgs/msg/Imu per rate ({size} B CDR), "
        f"subscriber in another process, ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} LOCALHOST"
    )
    print(
        "| rate | received | ros2 p50 / p99 / max us | plain UDP p50 / p99 us (anchor) "
        "| x udp p50 / p99 |"
    )
    print("|---" * 5 + "|")
    for rate in args.rate:
        lat, sent, got, _, lost = run_ros2(args.protocol, raw, rate)
        udp, _, _ = run_udp(args.protocol, raw, rate)
        r50, r99, rmax = percentiles(lat)
        u50, u99, _ = percentiles(udp)
        print(
            f"| {rate:g} Hz | {got}/{sent}{_lost(lost)} | {r50:.0f} / {r99:.0f} / {rmax:.0f} "
            f"| {u50:.0f} / {u99:.0f} | {r50 / u50:.1f} / {r99 / u99:.1f} |"
        )
    if args.sustain > 0:
        n = round(args.sustain * 1000)
        raw = frames(args.protocol, n)
        start = time.monotonic()
        lat, sent, got, errors, lost = run_ros2(args.protocol, raw, 1000.0)
        took = time.monotonic() - start
        r50, r99, rmax = percentiles(lat)
        print()
        print("| sustained | sent | received | lost | write errors | p50 / p99 / max us |")
        print("|---" * 6 + "|")
        print(
            f"| 1000 Hz for {args.sustain:g} s | {sent} | {got} | {sent - got}{_lost(lost)} "
            f"| {errors} | {r50:.0f} / {r99:.0f} / {rmax:.0f} |"
        )
        print(f"(wall time {took:.1f} s including the receiver's start)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
