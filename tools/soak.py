"""Soak: follow, record and view on the simulators, with a faulty servo bus, for hours.

    python tools/soak.py [--duration 3600] [--drop 0.03 --corrupt 0.03 --late 0.03]
                         [--late-ms 30] [--parts follow,record,view] [--csv FILE]

Three programs run side by side for ``--duration`` seconds (default one hour):

- follow: the follow loop (`orientbridge.gimbal.follow.FollowLoop` on `DynamixelBus`, as
  ``orientbridge follow`` runs it) at 200 Hz, ``imusim://xsens`` tumbling with 1 % garbage
  bytes, on ``dxlsim://`` servos that drop, corrupt and delay replies (``--drop``,
  ``--corrupt``, ``--late``, ``--late-ms``), in a worker process of its own that reports every
  sample period;
- record: ``orientbridge record`` of a 200 Hz simulated IMU to a temporary log (deleted after);
- view: ``orientbridge view`` with the same faulty servo bus, its gimbal following the IMU.

``--parts`` picks among those and the other long-running commands, for their memory: ``stream``,
``listen`` (a Zenoh listener, with a ``stream --publish`` on loopback as its source) and
``simulate`` (``simulate servos`` on a pty, with ``follow`` over that pty as its client).

Every ``--every`` seconds (10) it samples each program's RSS and CPU, and follow's loop rate,
tracking error (p50/p95 over the period), the IMU samples it got, bus counters and faults; it
prints a row every
``--row-every`` seconds (default: about 24 rows in all) as it goes, then a verdict against the
issue's figures: no quit, no false hardware error (none is injected), RSS growth under 10 MB
after the first minute, the loop rate of the last stretch within 5 % of the first stretch's
(an hour each, or a quarter of the run when shorter), and bus counters that add up. Exit status
0 when the verdict passes, 1 when not. Not a timed test: a soak, run by hand (the test suite has
a short one, ``tests/gimbal/test_soak.py``, on a virtual clock).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMU = "imusim://xsens?rate={rate:g}&motion=tumble&garbage=0.01&seed=4"
WARM_UP_S = 60.0
#: what --parts may name: the soak's three, and the other long-running commands (stream;
#: listen, with a publisher; simulate servos, with follow over its pty as the client)
PARTS = ("follow", "record", "view", "stream", "listen", "simulate")
RSS_LIMIT_MB = 10.0
RATE_LIMIT = 0.05
_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def servo_url(args, seed: int) -> str:
    return (
        f"dxlsim://?ids=1,2&drop={args.drop:g}&corrupt={args.corrupt:g}&late={args.late:g}"
        f"&late_ms={args.late_ms:g}&seed={seed}"
    )


# --- the follow worker (a process of its own: its memory is follow's) ------------------------


def follow_worker(args) -> int:
    """Run the follow loop; print one JSON line per sample period, then a final one."""
    from orientbridge.cli._gimbal import open_bus
    from orientbridge.gimbal.config import GimbalConfig
    from orientbridge.gimbal.follow import FollowError, FollowLoop
    from orientbridge.gimbal.report import angle_histogram
    from orientbridge.gimbal.rig import GimbalRig
    from orientbridge.streaming import SampleReader

    config = GimbalConfig(port=servo_url(args, seed=5))
    bus = open_bus(config)
    rig = GimbalRig(bus, config)
    window = {"hist": angle_histogram(), "next": 0.0, "cycles": 0, "samples": 0}

    def emit(loop, now, **extra):
        report, stats = loop.report, bus.stats
        hist = window["hist"]
        line = {
            "t": now - loop._t0,
            "cycles": report.cycles,
            "samples": report.samples,
            "window_cycles": report.cycles - window["cycles"],
            "window_samples": report.samples - window["samples"],
            "p50": math.degrees(hist.quantile(50)) if hist else None,
            "p95": math.degrees(hist.quantile(95)) if hist else None,
            "missed_reads": loop.rig.stats.read_misses,
            "missed_writes": report.missed_writes,
            "housekeeping": report.housekeeping_retries,
            "hardware_errors": loop.rig.stats.hardware_errors,
            "watchdog_trips": report.watchdog_trips,
            "unaccounted": stats.unaccounted,
            "bus": stats.as_dict(),
            **extra,
        }
        print(json.dumps(line), flush=True)
        window.update(hist=angle_histogram(), cycles=report.cycles, samples=report.samples)

    with SampleReader(IMU.format(rate=args.rate), "xsens") as reader:
        loop = FollowLoop(reader, rig, config)

        def on_cycle(status):
            if status.error is not None:
                window["hist"].add(status.error)
            now = time.monotonic()
            if now >= window["next"]:
                if window["next"]:
                    emit(loop, now)
                window["next"] = now + args.every

        quit_reason = None
        try:
            loop.start()
            window["next"] = time.monotonic() + args.every
            loop.run(duration=args.duration, on_cycle=on_cycle)
        except FollowError as exc:
            quit_reason = str(exc)
        finally:
            try:
                loop.close()
            finally:
                bus.close()
        emit(
            loop, time.monotonic(), done=True, quit=quit_reason, summary=loop.report.summary_lines()
        )
    return 0


# --- the soak ------------------------------------------------------------------------------------


@dataclass
class Part:
    """One program of the soak: its process and what was sampled of it."""

    name: str
    proc: subprocess.Popen
    cpu_ticks: int = 0
    rss_mb: list[float] = field(default_factory=list)
    lines: queue.Queue = field(default_factory=queue.Queue)
    last: dict = field(default_factory=dict)
    url: str | None = None

    def sample(self, seconds: float) -> tuple[float | None, float | None]:
        """(RSS MB, CPU % over the last ``seconds``) from /proc; None once it has ended."""
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                rss = next(int(x.split()[1]) for x in f if x.startswith("VmRSS:")) / 1024
            with open(f"/proc/{self.proc.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            ticks = int(fields[11]) + int(fields[12])
        except (OSError, StopIteration, IndexError, ValueError):
            return None, None
        cpu = 100.0 * (ticks - self.cpu_ticks) / _TICK / seconds if self.cpu_ticks else None
        self.cpu_ticks = ticks
        return rss, cpu


def _pump(stream, lines: queue.Queue) -> None:
    for line in stream:
        lines.put(line)


def start_parts(args, tmp: Path) -> dict[str, Part]:
    """Start the programs of ``args.parts``; follow's and view's output is read, the others'
    goes to a log file in ``tmp``."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    ob = [sys.executable, "-m", "orientbridge"]
    imu = ["--protocol", "xsens"]
    d = ["--duration", f"{args.duration:g}"]
    zenoh = f"tcp/127.0.0.1:{_free_port()}"
    link = tmp / "servos"
    commands = {
        "follow": [sys.executable, __file__, "--worker", *_forward(args)],
        "record": [*ob, "record", "--port", IMU.format(rate=args.rate), *imu,
                   "-o", str(tmp / "soak.oblog"), *d],
        "view": [*ob, "view", "--port", IMU.format(rate=args.rate), *imu,
                 "--servo-port", servo_url(args, seed=6), "--http", "127.0.0.1:0", *d],
        "stream": [*ob, "stream", "--port", IMU.format(rate=args.rate), *imu, *d],
        "publish": [*ob, "stream", "--port", IMU.format(rate=args.rate), *imu,
                    "--publish", "zenoh", "--zenoh-listen", zenoh, *d],
        "listen": [*ob, "listen", "zenoh", "--format", "jsonl", "--zenoh-connect", zenoh, *d],
        "simulate": [*ob, "simulate", "servos", "--ids", "1,2", "--pty-link", str(link),
                     "--duration", f"{args.duration + 30:g}"],
        "pty-follow": [*ob, "follow", "--servo-port", str(link), "--imu-port",
                       IMU.format(rate=args.rate), *imu, "--quiet", *d],
    }  # fmt: skip
    wanted = []
    for name in args.parts:
        wanted += {"listen": ["publish", "listen"], "simulate": ["simulate", "pty-follow"]}.get(
            name, [name]
        )
    parts = {}
    for name in wanted:
        if name == "pty-follow":  # the simulator's pty must exist first
            deadline = time.monotonic() + 20
            while not link.exists() and time.monotonic() < deadline:
                time.sleep(0.1)
        read = name in ("follow", "view")
        out = subprocess.PIPE if read else open(tmp / f"{name}.log", "w")  # noqa: SIM115
        proc = subprocess.Popen(
            commands[name], stdout=out, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp
        )
        part = Part(name, proc)
        if read:
            threading.Thread(target=_pump, args=(proc.stdout, part.lines), daemon=True).start()
        parts[name] = part
    return parts


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _forward(args) -> list[str]:
    return [
        "--duration", f"{args.duration:g}", "--every", f"{args.every:g}",
        "--drop", f"{args.drop:g}", "--corrupt", f"{args.corrupt:g}", "--late", f"{args.late:g}",
        "--late-ms", f"{args.late_ms:g}", "--rate", f"{args.rate:g}",
    ]  # fmt: skip


def read_lines(part: Part) -> list[str]:
    out = []
    while True:
        try:
            out.append(part.lines.get_nowait())
        except queue.Empty:
            return out


def view_state(part: Part) -> dict:
    """The view's gimbal state (first call: find its address, switch it to follow the IMU)."""
    for line in read_lines(part):
        if part.url is None and "open http://" in line:
            part.url = line.split("open ", 1)[1].split()[0].rstrip("/")
            body = json.dumps({"mode": "imu"}).encode()
            request = urllib.request.Request(
                part.url + "/mode", body, {"Content-Type": "application/json"}
            )
            try:
                urllib.request.urlopen(request, timeout=5).read()
            except OSError as exc:
                print(f"soak: could not switch view's gimbal to the IMU: {exc}", file=sys.stderr)
    if part.url is None:
        return {}
    try:
        with urllib.request.urlopen(part.url + "/state", timeout=5) as reply:
            return json.loads(reply.read()).get("gimbal") or {}
    except (OSError, ValueError):
        return {}


COLUMNS = (
    ("min", 6), ("IMU Hz", 6), ("follow Hz", 9), ("err p50", 7), ("err p95", 7), ("RSS MB", 7),
    ("CPU %", 6),
    ("timeouts", 8), ("crc", 6), ("late refused", 12), ("missed r/w", 10), ("hk retry", 8),
    ("hw err", 6), ("record MB/%", 11), ("view MB/%", 9), ("view Hz", 7),
)  # fmt: skip


def _cell(value, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def print_row(row: dict) -> None:
    bus = row.get("bus") or {}
    cells = [
        _cell(row["t"] / 60, ".1f"),
        _cell(row.get("imu_rate"), ".1f"),
        _cell(row.get("rate"), ".1f"),
        _cell(row.get("p50"), ".2f"),
        _cell(row.get("p95"), ".2f"),
        _cell(row.get("follow_rss"), ".1f"),
        _cell(row.get("follow_cpu"), ".0f"),
        _cell(bus.get("timeouts"), "d"),
        _cell(bus.get("crc_errors"), "d"),
        _cell(bus.get("stale_replies"), "d"),
        f"{row.get('missed_reads', '-')}/{row.get('missed_writes', '-')}",
        _cell(row.get("housekeeping"), "d"),
        _cell(row.get("hardware_errors"), "d"),
        f"{_cell(row.get('record_rss'), '.1f')}/{_cell(row.get('record_cpu'), '.0f')}",
        f"{_cell(row.get('view_rss'), '.1f')}/{_cell(row.get('view_cpu'), '.0f')}",
        _cell(row.get("view_rate"), ".1f"),
    ]
    print("| " + " | ".join(c.rjust(w) for c, (_, w) in zip(cells, COLUMNS, strict=True)) + " |")
    sys.stdout.flush()


def soak(args) -> int:
    with tempfile.TemporaryDirectory(prefix="soak-") as tmp:
        parts = start_parts(args, Path(tmp))
        faults = f"drop {args.drop:.0%}, corrupt {args.corrupt:.0%}, late {args.late:.0%}"
        print(
            f"soak: {', '.join(parts)} for {args.duration:g} s; servo bus faults {faults} "
            f"({args.late_ms:g} ms late); follow at {args.rate:g} Hz; a row every "
            f"{args.row_every:g} s of the samples taken every {args.every:g} s"
        )
        table = bool({"follow", "record", "view"} & set(parts))
        if table:
            print("| " + " | ".join(name.rjust(w) for name, w in COLUMNS) + " |")
            print("|" + "|".join("-" * (w + 2) for _, w in COLUMNS) + "|")
        sys.stdout.flush()
        rows, final = [], {}
        start = time.monotonic()
        next_row = args.row_every
        view_cycles = (None, None)
        for k in range(1, int(args.duration // args.every) + 2):
            time.sleep(max(0.0, start + k * args.every - time.monotonic()))
            row = {"t": time.monotonic() - start}
            for name, part in parts.items():
                rss, cpu = part.sample(args.every)
                row[f"{name}_rss"], row[f"{name}_cpu"] = rss, cpu
                if rss is not None:
                    part.rss_mb.append(rss)
            follow = parts.get("follow")
            if follow is not None:
                for line in read_lines(follow):
                    try:
                        status = json.loads(line)
                    except ValueError:
                        print(f"follow: {line.rstrip()}", file=sys.stderr)
                        continue
                    follow.last = status
                    if status.get("done"):
                        final = status
                status = follow.last
                row.update({k: v for k, v in status.items() if k not in ("t", "summary")})
                if status.get("window_cycles") is not None:
                    row["rate"] = status["window_cycles"] / args.every
                if status.get("window_samples") is not None:
                    row["imu_rate"] = status["window_samples"] / args.every
            if "view" in parts:
                state = view_state(parts["view"])
                cycles, t = state.get("cycles"), row["t"]
                if cycles is not None and view_cycles[0] is not None:
                    row["view_rate"] = (cycles - view_cycles[0]) / (t - view_cycles[1])
                if cycles is not None:
                    view_cycles = (cycles, t)
                row["view_status"] = state.get("status")
            rows.append(row)
            done = all(p.proc.poll() is not None for p in parts.values())
            if table and (row["t"] >= next_row or done):
                print_row(row)
                next_row += args.row_every
            if all(p.proc.poll() is not None for p in parts.values()):
                break
        for part in parts.values():
            try:
                part.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                part.proc.terminate()
                part.proc.wait(timeout=10)
        if "follow" in parts and not final:
            for line in read_lines(parts["follow"]):
                if line.startswith("{") and json.loads(line).get("done"):
                    final = json.loads(line)
        return verdict(args, parts, rows, final)


def verdict(args, parts: dict[str, Part], rows: list[dict], final: dict) -> int:
    problems, facts = [], []
    if "follow" in parts:
        if not final:
            problems.append("follow's worker ended without its final report")
        elif final.get("quit"):
            problems.append(f"follow quit: {final['quit']}")
        hw = final.get("hardware_errors", 0) if final else 0
        facts.append(f"{hw} hardware errors reported (none injected)")
        if hw:
            problems.append(f"{hw} false hardware errors")
        unaccounted = final.get("unaccounted") if final else None
        facts.append(f"bus counters add up ({unaccounted} unaccounted)")
        if unaccounted:
            problems.append(f"{unaccounted} bus replies unaccounted for")
        rates = [(r["t"], r["rate"]) for r in rows if r.get("rate") is not None]
        stretch = min(3600.0, args.duration / 4)
        first = [v for t, v in rates if WARM_UP_S <= t <= WARM_UP_S + stretch]
        last = [v for t, v in rates if t >= rates[-1][0] - stretch] if rates else []
        if first and last:
            a, b = sum(first) / len(first), sum(last) / len(last)
            change = (b - a) / a if a else math.inf
            facts.append(
                f"loop rate {b:.1f} Hz in the last {stretch / 60:g} min vs {a:.1f} Hz in the "
                f"first ({change:+.1%}, limit {RATE_LIMIT:.0%})"
            )
            if abs(change) > RATE_LIMIT:
                problems.append(f"loop rate changed by {change:+.1%}")
        if final and final.get("samples"):
            cycles, samples = final["cycles"], final["samples"]
            facts.append(
                f"{cycles} cycles for {samples} IMU samples ({cycles / samples:.3f} per sample: "
                "a loop slower than the IMU folds the samples waiting into one cycle, aimed at the "
                "newest)"
            )
    print(f"memory (RSS, MB) after the first {WARM_UP_S:g} s, and CPU")
    print("| program | RSS then | RSS at the end | RSS max | growth | CPU % (mean) |")
    print("|---|---|---|---|---|---|")
    for name, part in parts.items():
        samples = [r for r in rows if r["t"] >= WARM_UP_S and r.get(f"{name}_rss") is not None]
        cpu = [r[f"{name}_cpu"] for r in rows if r.get(f"{name}_cpu") is not None]
        mean_cpu = f"{sum(cpu) / len(cpu):.0f}" if cpu else "-"
        if len(samples) >= 2:
            first, last = samples[0][f"{name}_rss"], samples[-1][f"{name}_rss"]
            peak = max(r[f"{name}_rss"] for r in samples)
            growth = peak - first
            print(
                f"| {name} | {first:.1f} | {last:.1f} | {peak:.1f} | {growth:+.1f} | {mean_cpu} |"
            )
            if growth > RSS_LIMIT_MB:
                problems.append(f"{name} RSS grew by {growth:.1f} MB")
        else:
            print(f"| {name} | - | - | - | - | {mean_cpu} |")
        if part.proc.returncode not in (0, None):
            problems.append(f"{name} exited with status {part.proc.returncode}")
    facts.append(f"RSS growth of every program under {RSS_LIMIT_MB:g} MB after the first minute")
    if final.get("summary"):
        print("follow summary")
        for line in final["summary"]:
            print(f"  {line}")
        bus = final.get("bus", {})
        print("  bus counters   " + ", ".join(f"{k} {v}" for k, v in bus.items() if v))
    print("verdict: " + ("PASS" if not problems else "FAIL: " + "; ".join(problems)))
    for fact in facts:
        print(f"  {fact}")
    return 0 if not problems else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=3600.0, help="seconds (default 3600)")
    p.add_argument("--every", type=float, default=10.0, help="sample period, s (default 10)")
    p.add_argument("--row-every", type=float, help="seconds between printed rows")
    p.add_argument("--drop", type=float, default=0.03)
    p.add_argument("--corrupt", type=float, default=0.03)
    p.add_argument("--late", type=float, default=0.03)
    p.add_argument("--late-ms", type=float, default=30.0)
    p.add_argument("--rate", type=float, default=200.0, help="IMU rate, Hz (default 200)")
    p.add_argument("--parts", default="follow,record,view", help="which programs to run")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if not args.duration > 0 or not args.every > 0:
        p.error("--duration and --every must be > 0")
    if args.worker:
        return follow_worker(args)
    args.parts = [x for x in args.parts.split(",") if x]
    unknown = set(args.parts) - set(PARTS)
    if unknown or not args.parts:
        p.error(f"--parts takes {', '.join(PARTS)} (comma-separated), not {args.parts}")
    if args.row_every is None:
        args.row_every = max(args.every, args.every * round(args.duration / 24 / args.every))
    return soak(args)


if __name__ == "__main__":
    sys.exit(main())
