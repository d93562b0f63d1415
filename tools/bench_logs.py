"""Benchmark of the log commands on long logs (a benchmark, not a test): speed and peak memory.

Generates logs of simulated devices at 400 Hz (default 1 h; seeded, written in a temporary
folder and removed afterwards): raw captures (.bin) and .oblog recordings of xsens, witmotion,
bno08x-rvc and mpu6050-dmp, and .oblog recordings of the protocols without a batch decoder
(shorter, default 10 min; a BNO055 streams nothing: its log is the driver's poll/answer
conversation at the chip's 100 Hz fusion rate). Runs each command as its own process and
prints its CPU time (user + system: steadier than wall time on a shared machine; wall time
beside it), samples per CPU second, the ratio to two anchors measured in the same run on the
same log
(``cat LOG > /dev/null``, and the protocol's batch decoder alone over the log's received
bytes, both CPU time), and the process's peak RSS. With ``--long-minutes`` (default 180) the
same commands run on a 3 h log of some protocols, and the RSS growth from the short to the
long log is printed.

    python tools/bench_logs.py [--minutes 60] [--long-minutes 180] [--protocols xsens,...]
                               [--long-protocols xsens,bno08x-rvc] [--commands jsonl,csv,...]
    python tools/bench_logs.py --formats [--chunks N] [--size BYTES]   # .oblog write/read
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orientbridge.imusim.synth_log import write_synth_log  # noqa: E402
from orientbridge.logs import RX, OblogWriter, open_log  # noqa: E402
from orientbridge.protocols import get_protocol  # noqa: E402

BATCH = ("xsens", "witmotion", "bno08x-rvc", "mpu6050-dmp")
STREAMING = ("mavlink", "vectornav", "um7", "mip", "text", "bno08x-shtp", "bno055")
RATE = 400.0
LINK_MB_S = 921_600 / 10 / 1e6  #: the fastest IMU link, in MB/s (for --formats)
COMMANDS = {
    "replay jsonl": ["replay", "{log}", "--format", "jsonl", "--speed", "max"],
    "replay csv": ["replay", "{log}", "--format", "csv", "--speed", "max"],
    "export csv": ["export", "{log}", "-o", "{out}.csv", "--quiet"],
    "export jsonl": ["export", "{log}", "-o", "{out}.jsonl", "--quiet"],
    "export parquet": ["export", "{log}", "-o", "{out}.parquet", "--quiet"],
    "export mcap": ["export", "{log}", "-o", "{out}.mcap", "--quiet"],
    "plot": ["plot", "{log}", "-o", "{out}.png"],
    "plot 10 s": ["plot", "{log}", "-o", "{out}.png", "--from", "1800", "--to", "1810"],
}
#: binding figures of issue 10 (samples/s), for the verdict column
TARGETS = {
    "replay jsonl": 500e3,
    "replay csv": 1e6,
    "export csv": 1e6,
    "export parquet": 2e6,
    "export mcap": 300e3,
}


#: A small process that runs the command and reports the command's own peak RSS (a child
#: forked straight from this benchmark would start with the benchmark's memory counted).
_MEASURE = (
    "import resource, subprocess, sys; "
    "status = subprocess.call(sys.argv[1:], stdout=subprocess.DEVNULL); "
    "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
    "print(u.ru_maxrss, u.ru_utime + u.ru_stime, file=sys.stderr); "
    "sys.exit(status)"
)


def child_env(pycache: Path) -> dict[str, str]:
    """The commands' environment: this tree first, and its modules compiled once into
    ``pycache`` as an installed package's are (pip compiles them when it installs), so that
    no command pays for compiling orientbridge's sources (~1 s of CPU) in its figure."""
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONPYCACHEPREFIX=str(pycache))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(REPO / "orientbridge")],
        env=env, check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    return env


ENV: dict[str, str] = {}


def run(argv: list[str], protocol: str) -> tuple[float, float, int]:
    """(wall s, CPU s, peak RSS kB) of ``orientbridge ARGV`` as a process of its own."""
    env = ENV or dict(os.environ, PYTHONPATH=str(REPO))
    cmd = [sys.executable, "-m", "orientbridge", *argv, "--protocol", protocol]
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", _MEASURE, *cmd], env=env, capture_output=True, text=True
    )
    took = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stderr}")
    rss, cpu = done.stderr.strip().splitlines()[-1].split()
    return took, float(cpu), int(rss)


def cat_seconds(path: Path) -> float:
    """CPU seconds of ``cat LOG > /dev/null`` (the file is in the page cache: just written)."""
    before = os.times()
    subprocess.run(["cat", str(path)], stdout=subprocess.DEVNULL, check=True)
    after = os.times()
    return (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )


def decoder_seconds(path: Path, protocol: str) -> float | None:
    """The protocol's batch decoder alone over the log's received bytes (read beforehand)."""
    cls = get_protocol(protocol)
    if getattr(cls, "decode_batch", None) is None:
        return None
    data = b"".join(r.data for r in open_log(path) if r.direction == RX)
    start = time.process_time()
    for k in range(0, len(data), 1 << 24):  # 16 MB at a time: the anchor's memory stays sane
        cls.decode_batch(data[k : k + (1 << 24)])
    return time.process_time() - start


def bench_log(path: Path, protocol: str, samples: int, commands, out: Path) -> list[tuple]:
    LOAD[:] = [os.getloadavg()[0]]
    cat = cat_seconds(path)
    decoder = decoder_seconds(path, protocol)
    rows = []
    for name in commands:
        argv = [a.format(log=path, out=out) for a in COMMANDS[name]]
        wall, took, rss = run(argv, protocol)
        rows.append((name, took, samples / took, rss, cat, decoder, wall))
        for suffix in (".csv", ".jsonl", ".parquet", ".mcap", ".png"):
            Path(f"{out}{suffix}").unlink(missing_ok=True)
    LOAD.append(os.getloadavg()[0])
    return rows


#: the machine's 1-minute load average when a log's commands started and when they ended
LOAD: list[float] = []


def print_rows(title: str, path: Path, samples: int, rows) -> None:
    size = path.stat().st_size / 1e6
    cat, decoder = rows[0][4], rows[0][5]
    anchor = f"cat {size:.0f} MB: {cat:.2f} s CPU"
    if decoder is not None:
        anchor += f"; batch decoder alone: {decoder:.2f} s ({samples / decoder / 1e6:.2f} M/s)"
    print(f"\n{title}: {samples} samples, {anchor}; load average {LOAD[0]:.1f} -> {LOAD[-1]:.1f}")
    print(f"  {'command':<16} {'CPU s':>7} {'wall s':>7} {'samples/s':>11} {'x cat':>7} "
          f"{'x decoder':>9} {'peak RSS MB':>11}  target")  # fmt: skip
    for name, took, rate, rss, cat, decoder, wall in rows:
        vs_decoder = f"{decoder / took:9.3f}" if decoder else f"{'-':>9}"
        target = TARGETS.get(name)
        verdict = "" if target is None else (" ok" if rate >= target else f" < {target:,.0f}")
        if name.startswith("plot"):
            verdict = " ok" if took < 15 else " > 15 s"
        if name == "plot 10 s":
            rate = float("nan")  # a window: the whole log's count says nothing
        print(f"  {name:<16} {took:7.2f} {wall:7.2f} {rate:11,.0f} {cat / took:7.3f} "
              f"{vs_decoder} {rss / 1024:11.1f} {verdict}")  # fmt: skip


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def formats(args) -> None:
    """The log formats alone: writing and reading the same chunks as raw bytes (anchor),
    .oblog and JSON Lines with hex payloads."""
    chunks = [os.urandom(args.size) for _ in range(args.chunks)]
    payload_mb = args.chunks * args.size / 1e6
    tmp = tempfile.mkdtemp()
    raw, oblog, jsonl = (os.path.join(tmp, n) for n in ("a.bin", "a.oblog", "a.jsonl"))

    def write_raw():
        with open(raw, "wb") as f:
            for c in chunks:
                f.write(c)
                f.flush()

    def write_oblog():
        with OblogWriter(oblog) as w:
            for i, c in enumerate(chunks):
                w.write(RX, c, i * 2_500_000)

    def write_jsonl():
        with open(jsonl, "w") as f:
            for i, c in enumerate(chunks):
                f.write(json.dumps({"t": i * 2_500_000, "d": "rx", "hex": c.hex()}) + "\n")
                f.flush()

    def read_raw():
        with open(raw, "rb") as f:
            f.read()

    def read_oblog():
        for _ in open_log(oblog):
            pass

    def read_jsonl():
        with open(jsonl) as f:
            for line in f:
                rec = json.loads(line)
                bytes.fromhex(rec["hex"])

    rows = []
    for name, write, read, path in (
        ("raw bytes (anchor)", write_raw, read_raw, raw),
        (".oblog", write_oblog, read_oblog, oblog),
        ("JSONL + hex", write_jsonl, read_jsonl, jsonl),
    ):
        tw = min(_timed(write) for _ in range(3))
        tr = min(_timed(read) for _ in range(3))
        rows.append((name, os.path.getsize(path) / 1e6, payload_mb / tw, payload_mb / tr))
    anchor_w, anchor_r = rows[0][2], rows[0][3]
    print(f"{args.chunks} chunks of {args.size} bytes ({payload_mb:.1f} MB of payload)")
    print(
        f"{'format':<20} {'file MB':>8} {'write MB/s':>11} {'x anchor':>9} "
        f"{'read MB/s':>10} {'x anchor':>9} {'x 921.6k link':>14}"
    )
    for name, size, w, r in rows:
        print(
            f"{name:<20} {size:8.1f} {w:11.1f} {w / anchor_w:9.2f} {r:10.1f} "
            f"{r / anchor_r:9.4f} {r / LINK_MB_S:14.0f}"
        )
    for p in (raw, oblog, jsonl):
        os.remove(p)
    os.rmdir(tmp)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--long-minutes", type=float, default=180.0, help="0: no long logs")
    ap.add_argument("--streaming-minutes", type=float, default=10.0)
    ap.add_argument("--protocols", default=",".join(BATCH + STREAMING))
    ap.add_argument("--long-protocols", default="xsens,bno08x-rvc")
    ap.add_argument("--commands", default=",".join(COMMANDS))
    ap.add_argument(
        "--formats", action="store_true", help="only the log formats' write/read throughput"
    )
    ap.add_argument("--chunks", type=int, default=200_000, help="--formats: chunks written")
    ap.add_argument("--size", type=int, default=48, help="--formats: bytes per chunk")
    args = ap.parse_args()
    if args.formats:
        formats(args)
        return
    protocols = [p for p in args.protocols.split(",") if p]
    commands = [c for c in args.commands.split(",") if c]
    tmp = Path(tempfile.mkdtemp(prefix="bench-logs-"))
    ENV.update(child_env(tmp / "pycache"))
    python = sys.version.split()[0]
    print(f"orientbridge log benchmark: {RATE:g} Hz simulated devices, python {python}, "
          f"{os.cpu_count()} cores")  # fmt: skip
    short_rss: dict[tuple, int] = {}
    try:
        for protocol in protocols:
            batch = protocol in BATCH
            minutes = args.minutes if batch else args.streaming_minutes
            kinds = (".bin", ".oblog") if batch else (".oblog",)
            for kind in kinds:
                path = tmp / f"{protocol}{kind}"
                n = write_synth_log(path, protocol, minutes * 60, RATE, garbage=0.001)
                cmds = [c for c in commands if c != "plot 10 s" or minutes >= 31]
                rows = bench_log(path, protocol, n, cmds, tmp / "out")
                rate = f" polled at {n / (minutes * 60):g} Hz" if protocol == "bno055" else ""
                print_rows(f"{protocol} {kind} {minutes:g} min{rate}", path, n, rows)
                short_rss.update({(protocol, kind, r[0]): r[3] for r in rows})
                path.unlink()
        long_protocols = [p for p in args.long_protocols.split(",") if p in protocols]
        for protocol in long_protocols if args.long_minutes else ():
            for kind in (".bin", ".oblog"):
                path = tmp / f"{protocol}-long{kind}"
                n = write_synth_log(path, protocol, args.long_minutes * 60, RATE, garbage=0.001)
                rows = bench_log(path, protocol, n, commands, tmp / "out")
                print_rows(f"{protocol} {kind} {args.long_minutes:g} min", path, n, rows)
                print(f"  RSS growth from {args.minutes:g} to {args.long_minutes:g} min:")
                for name, rss in [(r[0], r[3]) for r in rows]:  # (name, .., rss, ...)
                    before = short_rss.get((protocol, kind, name))
                    if before:
                        print(f"    {name:<16} {before / 1024:7.1f} -> {rss / 1024:7.1f} MB "
                              f"({(rss / before - 1) * 100:+5.1f} %)")  # fmt: skip
                path.unlink()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
