"""Benchmark the protocol parsers: live (streaming) and batch throughput, and per-frame latency.

Per protocol: a >= 10 MB stream of the device's own bytes (built with the parser's
``encode_sample`` along a simulated motion, garbage bursts mixed in), then

- live: `Parser.feed` in 4096-byte reads -> MB/s, samples/s and the ratio to the fastest link the
  device supports (8N1: baud / 10 bytes/s; target >= 100x);
- latency: one frame's bytes fed at a time, time of the `feed` call that returns its Sample
  (median and 99th percentile; target median <= 50 us);
- batch: ``decode_batch`` on the whole stream, if the protocol has one (target >= 1M samples/s);
- anchor: zlib.crc32 over the same stream in the same run, so results from noisy or different
  machines compare as ratios ("x crc32" = parser MB/s / crc32 MB/s).

Throughputs are the best of three runs in CPU time (`time.process_time`), which other processes
on a busy machine disturb less than wall time; latency is wall time per `feed` call.

Add a protocol: append a `BenchEntry` to `ENTRIES` (protocol name, fastest baud and why). A
polled device (BNO055) has no stream to encode: its entry names a function recording a two-way
session of its driver against its simulator, decoded as ``replay`` does (tx to ``feed_tx``).
``--all`` also benchmarks every other registered protocol that has an ``encode_sample``, taking
the highest of its parser's ``baud_rates`` as the link.
``--export`` adds a table of `orientbridge export` throughput: the same bytes as an ``.oblog``
(4096-byte records), exported to JSONL, CSV and MCAP (decode included; best of two, CPU time),
in samples/s and input MB/s, with the ratio to crc32 over the same log file.
Usage: ``python tools/bench_parsers.py [--mb 10] [--protocol NAME ...] [--all] [--export]``.
"""

from __future__ import annotations

import argparse
import importlib
import math
import random
import statistics
import sys
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orientbridge.protocols import Sample, get_parser, get_protocol, names
from orientbridge.protocols.conversions import zyx_to_quat

READ_SIZE = 4096
LIVE_TARGET = 100.0
LATENCY_TARGET_US = 50.0
BATCH_TARGET = 1_000_000


@dataclass(frozen=True)
class BenchEntry:
    """One benchmarked protocol: its registry name and the fastest link it runs over."""

    protocol: str
    link_baud: int
    link_note: str
    garbage: float = 0.05  #: probability of a garbage burst (1..32 random bytes) after a frame
    #: "module:function" encoding the frames instead of the parser's encode_sample (e.g. a
    #: device's binary output when encode_sample writes its ASCII one)
    encoder: str = ""
    #: "module:function(reads) -> [(t, "rx"|"tx", bytes)]" recording a polled device's two-way
    #: session (its driver against its simulator) instead of encoding a stream
    session: str = ""


ENTRIES = [
    BenchEntry("xsens", 921_600, "MTi RS-232/UART max"),
    BenchEntry("witmotion", 921_600, "WT901/HWT905 max setting"),
    BenchEntry("bno08x-rvc", 115_200, "fixed by the RVC mode"),
    BenchEntry("mpu6050-dmp", 921_600, "sketch default 115200; fastest common USB-UART"),
    BenchEntry("mavlink", 921_600, "companion-computer UART; radios run 57600"),
    BenchEntry("bno08x-shtp", 3_000_000, "fixed by the UART-SHTP mode"),
    BenchEntry("vectornav", 921_600, "VN-100/200 max; ASCII $VNQMR"),
    BenchEntry(
        "vectornav",
        921_600,
        "VN-100/200 max; binary 0xFA",
        encoder="orientbridge.protocols.vectornav:encode_binary",
    ),
    BenchEntry("um7", 921_600, "UM7 max setting; quaternion broadcast"),
    BenchEntry("mip", 921_600, "3DM-GX5 max; 0x80 IMU + 0x82 filter packets"),
    BenchEntry("text", 921_600, "fastest common USB-UART; $t,w,x,y,z*HH"),
    BenchEntry(
        "bno055",
        115_200,
        "UART mode, fixed; polled two-way session, every field",
        session="bench_bno055:record_session",
    ),
]

#: Reference parsers run on the same bytes in the same run: protocol -> (label, MB/s function).
REFERENCES = {}


def _pymavlink_rate(stream: bytes) -> float:
    """pymavlink's own parser (``parse_buffer``, robust mode) on ``stream``, in bytes/s."""
    from pymavlink.dialects.v20 import ardupilotmega

    mav = ardupilotmega.MAVLink(None)
    mav.robust_parsing = True
    start = time.perf_counter()
    for k in range(0, len(stream), READ_SIZE):
        mav.parse_buffer(stream[k : k + READ_SIZE])
    return len(stream) / (time.perf_counter() - start)


try:  # pymavlink is a test extra, not a dependency
    import pymavlink  # noqa: F401

    REFERENCES["mavlink"] = ("pymavlink 2.x parse_buffer", _pymavlink_rate)
except ImportError:
    pass


def simulated_samples(protocol: str, count: int, rng: random.Random):
    """Samples along a smooth random motion, with the sensor fields every encoder may use."""
    yaw = pitch = roll = 0.0
    for k in range(count):
        yaw = math.remainder(yaw + rng.uniform(-0.05, 0.05), math.tau)
        pitch = max(-1.4, min(1.4, pitch + rng.uniform(-0.02, 0.02)))
        roll = math.remainder(roll + rng.uniform(-0.03, 0.03), math.tau)
        q = zyx_to_quat(yaw, pitch, roll)
        yield Sample(
            protocol,
            q,
            0,
            seq=k & 0xFFFF,
            device_t=k * 0.0025,
            accel=(rng.gauss(0, 0.2), rng.gauss(0, 0.2), 9.81 + rng.gauss(0, 0.2)),
            gyro=(rng.gauss(0, 0.1), rng.gauss(0, 0.1), rng.gauss(0, 0.1)),
            mag=(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)),
            temp_c=25.0,
            status=3,
        )


def build_stream(entry: BenchEntry, megabytes: float, seed: int = 1):
    """(stream bytes, clean frames for the latency run, samples per frame)."""
    encode = get_protocol(entry.protocol).encode_sample
    if entry.encoder:
        module, _, function = entry.encoder.partition(":")
        encode = getattr(importlib.import_module(module), function)
    rng = random.Random(seed)
    frames = [encode(s) for s in simulated_samples(entry.protocol, 20_000, rng)]
    block = bytearray()
    for frame in frames:
        block += frame
        if rng.random() < entry.garbage:
            block += rng.randbytes(rng.randint(1, 32))
    target = int(megabytes * 1_000_000)
    stream = bytes(block) * math.ceil(target / len(block))
    return stream, frames


def build_session(entry: BenchEntry, megabytes: float):
    """(records, rx bytes) of a polled device's session, repeated to ``megabytes`` of rx."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    module, _, function = entry.session.partition(":")
    record_session = getattr(importlib.import_module(module), function)
    records = [(d, data) for _t, d, data in record_session(4000)]
    rx = sum(len(data) for d, data in records if d == "rx")
    records = records * math.ceil(megabytes * 1_000_000 / rx)
    return records, b"".join(data for d, data in records if d == "rx")


def bench_session(name: str, records, runs: int = 3):
    """Live decode of a two-way session as replay does it (tx to ``feed_tx``, rx to ``feed``):
    (rx bytes/s, samples/s, stats, latency median us, p99 us) of the best run."""
    rx = sum(len(data) for d, data in records if d == "rx")

    def run():
        parser = get_parser(name)
        feed, feed_tx = parser.feed, parser.feed_tx
        count = 0
        for direction, data in records:
            if direction == "tx":
                feed_tx(data)
            else:
                count += len(feed(data, 0))
        return count, parser.stats

    elapsed, (count, stats) = best_of(runs, run)
    parser = get_parser(name)
    clock, times = time.perf_counter_ns, []
    for direction, data in records[:200_000]:
        if direction == "tx":
            parser.feed_tx(data)
            continue
        t0 = clock()
        out = parser.feed(data, 0)
        t1 = clock()
        if out:
            times.append(t1 - t0)
    times.sort()
    median, p99 = statistics.median(times) / 1000, times[int(len(times) * 0.99)] / 1000
    return rx / elapsed, count / elapsed, stats, median, p99


def best_of(runs: int, fn):
    """(best CPU seconds, last result) of ``runs`` calls: CPU time, so that other processes on a
    loaded machine disturb the figures less; the best run, as is usual for throughput."""
    best, result = math.inf, None
    for _ in range(runs):
        start = time.process_time()
        result = fn()
        best = min(best, time.process_time() - start)
    return max(best, 1e-9), result


def bench_live(name: str, stream: bytes, runs: int = 3):
    def run():
        parser = get_parser(name)
        feed = parser.feed
        count = 0
        for k in range(0, len(stream), READ_SIZE):
            count += len(feed(stream[k : k + READ_SIZE], 0))
        return count, parser.stats

    elapsed, (count, stats) = best_of(runs, run)
    return len(stream) / elapsed, count / elapsed, stats


def bench_latency(name: str, frames: list[bytes], repeat: int = 3):
    parser = get_parser(name)
    feed, clock = parser.feed, time.perf_counter_ns
    times = []
    for _ in range(repeat):
        for frame in frames:
            t0 = clock()
            out = feed(frame, 0)
            t1 = clock()
            if out:
                times.append(t1 - t0)
    times.sort()
    return statistics.median(times) / 1000, times[int(len(times) * 0.99)] / 1000


def bench_batch(name: str, stream: bytes, runs: int = 3):
    cls = get_protocol(name)
    if getattr(cls, "decode_batch", None) is None:
        return None
    elapsed, result = best_of(runs, lambda: cls.decode_batch(stream))
    return len(result) / elapsed, len(stream) / elapsed


def crc32_rate(stream: bytes) -> float:
    elapsed, _ = best_of(5, lambda: zlib.crc32(stream))
    return len(stream) / elapsed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=10.0, help="stream size per protocol (MB)")
    ap.add_argument("--protocol", action="append", help="only these protocols (repeatable)")
    ap.add_argument("--all", action="store_true", help="add every other simulable protocol")
    ap.add_argument("--export", action="store_true", help="add export throughput (.oblog ->)")
    ap.add_argument("--export-mb", type=float, default=2.0, help="log size for --export (MB)")
    args = ap.parse_args(argv)
    table = list(ENTRIES)
    if args.all:
        table += [
            BenchEntry(name, max(get_protocol(name).baud_rates), "highest of its baud_rates")
            for name in names()
            if name not in {e.protocol for e in ENTRIES} and get_protocol(name).encode_sample
        ]
    entries = [e for e in table if not args.protocol or e.protocol in args.protocol]
    unknown = set(args.protocol or ()) - {e.protocol for e in table}
    if unknown:
        ap.error(
            f"no bench entry for {', '.join(sorted(unknown))}; known: "
            + ", ".join(e.protocol for e in ENTRIES)
        )
    header = (
        "| protocol | link (fastest) | live MB/s | live samples/s | x link | x crc32 "
        "| latency median / p99 us | batch samples/s | batch MB/s | targets |"
    )
    print(header)
    print("|---" * 10 + "|")
    failed = False
    references = []
    for entry in entries:
        if entry.session:
            records, stream = build_session(entry, args.mb)
            anchor = crc32_rate(stream)
            live_bps, live_sps, stats, median_us, p99_us = bench_session(entry.protocol, records)
            batch = None
        else:
            try:
                stream, frames = build_stream(entry, args.mb)
            except Exception as exc:  # an encoder that needs more than the simulated fields
                print(f"| {entry.protocol} | not benchmarked: encode_sample failed ({exc}) |")
                continue
            anchor = crc32_rate(stream)
            live_bps, live_sps, stats = bench_live(entry.protocol, stream)
            median_us, p99_us = bench_latency(entry.protocol, frames)
            batch = bench_batch(entry.protocol, stream)
        link = entry.link_baud / 10
        ratio = live_bps / link
        ok = ratio >= LIVE_TARGET and median_us <= LATENCY_TARGET_US
        batch_cells = "n/a | n/a"
        if batch is not None:
            ok = ok and batch[0] >= BATCH_TARGET
            batch_cells = f"{batch[0] / 1e6:.2f} M | {batch[1] / 1e6:.1f}"
        failed |= not ok
        print(
            f"| {entry.protocol} | {entry.link_baud} baud = {link / 1000:.1f} KB/s "
            f"({entry.link_note}) | {live_bps / 1e6:.1f} | {live_sps / 1e3:.0f} k | "
            f"{ratio:.0f}x | {live_bps / anchor:.4f} | {median_us:.1f} / {p99_us:.1f} | "
            f"{batch_cells} | {'met' if ok else 'MISSED'} |"
        )
        if entry.protocol in REFERENCES:
            label, rate = REFERENCES[entry.protocol]
            references.append((entry.protocol, label, live_bps, rate(stream)))
        print(
            f"    ({len(stream) / 1e6:.1f} MB, {stats.samples} samples, "
            f"{stats.checksum_errors} checksum errors, {stats.skipped_bytes} bytes skipped; "
            f"crc32 anchor {anchor / 1e6:.0f} MB/s)",
            file=sys.stderr,
        )
    if references:
        print(
            "\n| protocol | reference parser, same bytes and run | ours MB/s | its MB/s | ratio |"
        )
        print("|---" * 5 + "|")
        for protocol, label, ours, theirs in references:
            print(
                f"| {protocol} | {label} | {ours / 1e6:.2f} | {theirs / 1e6:.2f} | "
                f"{ours / theirs:.1f}x |"
            )
    if args.export:
        bench_export(entries, args.export_mb)
    return 1 if failed else 0


def bench_export(entries, megabytes: float) -> None:
    """Export throughput per protocol and format (see the module docstring)."""
    import tempfile

    from orientbridge.export import export_log
    from orientbridge.logs import OblogWriter

    formats = ("jsonl", "csv", "mcap")
    print(
        "\n| protocol | log MB | samples | "
        + " | ".join(f"{f} samples/s (MB/s in, x crc32)" for f in formats)
        + " |"
    )
    print("|---" * (3 + len(formats)) + "|")
    for entry in entries:
        stream, _ = build_stream(entry, megabytes)
        with tempfile.TemporaryDirectory() as tmp:
            log = Path(tmp) / "bench.oblog"
            with OblogWriter(log) as w:
                for i, k in enumerate(range(0, len(stream), READ_SIZE)):
                    w.write("rx", stream[k : k + READ_SIZE], i * 1_000_000)
            size = log.stat().st_size
            data = log.read_bytes()
            anchor = crc32_rate(data)
            cells, count = [], 0
            for fmt in formats:
                out = Path(tmp) / f"out.{fmt}"
                try:
                    elapsed, report = best_of(
                        2, lambda o=out, src=log, name=entry.protocol: export_log(src, o, name)
                    )
                except ImportError as exc:  # the mcap extra missing
                    cells.append(f"n/a ({exc})")
                    continue
                count = report.samples
                rate = size / elapsed
                cells.append(
                    f"{count / elapsed / 1e3:.0f} k ({rate / 1e6:.1f}, {rate / anchor:.4f})"
                )
        print(f"| {entry.protocol} | {size / 1e6:.1f} | {count} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    raise SystemExit(main())
