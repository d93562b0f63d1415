"""Benchmark of the follow loop (a benchmark, not a test): host cost, loop rate, tracking.

1. Host cost per cycle: one IMU `Sample` in -> mount, the target filter, the prediction,
   controller (lock, flip, unwrap, limits, rate limits, joint rates, servo lead), joint -> servo
   mapping, dynamixel-sdk GroupSyncWrite ->
   the moment the sync-write bytes are handed to the port. Median and p99 over many cycles.
   Anchor, same run: the bare SDK GroupSyncWrite of the same two goals (what any loop on the
   SDK pays), so the ratio shows what the gimbal layer adds.
2. Loop rate against `dxlsim://` at 1 Mbaud with wire time modelled: full cycles (sync write of
   both goals + sync read of both present positions, plus the periodic hardware-error read),
   against the wire-time limit of the very bytes that crossed the wire
   (10 bits per byte at the baud rate, return delay 0).

3. Tracking (issue 13): the demo's runs (`orientbridge demo`, 10 s, imusim:// at 100 Hz ->
   dxlsim:// XM430-W350 in real time), the error measured at every cycle's read against the
   simulated IMU's true motion: follow over the zenith (pan-tilt and pan-tilt-roll) and
   stabilize on a boat's deck (world pointing error). Anchor, same run: the lower bound, the
   angle the target turns in one sample interval plus the bus round trip (what a loop without
   prediction cannot beat); and the follow run again with prediction off. The same runs in
   virtual time give the error at any moment (every 1 ms between the cycles).
4. Step: a 90-degree pan step by `goto`: time to settle within 1 deg against the fastest move the
   joint's speed and acceleration limits allow, and the overshoot.

Targets (issue 5): host cost <= 200 us median; loop rate >= 80 % of the wire-time limit.
Targets (issue 13): follow, zenith pass p50 <= 0.5 deg, p95 <= 1.0 deg; stabilize, boat p95 <=
1.0 deg; the step settles within 1 deg in the limits' time + 50 ms, overshoot <= 1 deg.

    python tools/bench_gimbal.py [--cycles N] [--tracking-s S] [--skip-tracking]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from dynamixel_sdk import GroupSyncWrite

import orientbridge.ports  # noqa: F401  (registers dxlsim://)
from orientbridge.dynamixel.bus import DynamixelBus
from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.follow import FollowLoop
from orientbridge.gimbal.rig import GimbalRig
from orientbridge.imusim.motions import get_motion
from orientbridge.protocols.base import Sample

BAUD = 1_000_000
BITS_PER_BYTE = 10


def percentile(data, p):
    data = sorted(data)
    return data[max(0, math.ceil(p / 100 * len(data)) - 1)]


def make_samples(n, rate=1000.0):
    """Samples along the zenith-pass motion (locks, flips and all), with the gyro's rate."""
    motion = get_motion("zenith-pass")
    t = np.arange(n) / rate
    qs, gyros = motion.q(t), motion.angular_velocity(t)
    return [
        Sample(
            "bench",
            tuple(float(c) for c in q),
            int(ti * 1e9),
            device_t=float(ti),
            gyro=tuple(float(c) for c in g),
        )
        for q, g, ti in zip(qs, gyros, t, strict=True)
    ]


def open_loop(url):
    cfg = GimbalConfig()
    cfg = dataclasses.replace(
        cfg,
        port=url,
        tilt=dataclasses.replace(cfg.tilt, max_angle=math.radians(135)),
        control=dataclasses.replace(cfg.control, watchdog=0.0),
    )
    bus = DynamixelBus(url, BAUD, 2.0).open()
    rig = GimbalRig(bus, cfg)
    loop = FollowLoop(_NoReader(), rig, cfg)
    loop.start()
    return bus, loop


class _NoReader:
    def read(self, timeout):
        return []


class _WireSpy:
    """Wraps a PortHandler's writePort/readPort: byte counts and the time of each write."""

    def __init__(self, port, swallow=False):
        self.port = port
        self.tx = self.rx = 0
        self.last_write_ns = 0
        self._write, self._read = port.writePort, port.readPort
        self.swallow = swallow
        port.writePort = self.write
        port.readPort = self.read

    def write(self, packet):
        self.last_write_ns = time.perf_counter_ns()
        self.tx += len(packet)
        if self.swallow:
            return len(packet)
        return self._write(packet)

    def read(self, length):
        data = self._read(length)
        self.rx += len(data)
        return data

    def restore(self):
        self.port.writePort, self.port.readPort = self._write, self._read


def bench_host_cost(cycles):
    bus, loop = open_loop("dxlsim://?ids=1,2&model=XM430-W350")
    samples = make_samples(cycles)
    spy = _WireSpy(bus.port_handler, swallow=True)
    rig = loop.rig
    ours = []
    now = loop.clock()
    for s in samples:
        now += 0.001
        t0 = time.perf_counter_ns()
        # the host-side part of a cycle: sample in -> sync write bytes out
        loop.observe([s], now)
        q, rate = loop.tracker.predict(now + loop.lookahead())
        goal = loop.controller.step(q, 0.001, rate)
        rig.write_goal(goal)
        ours.append(spy.last_write_ns - t0)
    # anchor: the bare SDK sync write of the same two goals
    anchor = []
    port, packet = bus.port_handler, bus.packet_handler
    raw = [2048, 2100]
    for i in range(cycles):
        t0 = time.perf_counter_ns()
        writer = GroupSyncWrite(port, packet, 116, 4)
        for dxl_id, value in zip((1, 2), raw, strict=True):
            v = value + (i & 7)
            writer.addParam(dxl_id, [v & 0xFF, (v >> 8) & 0xFF, 0, 0])
        writer.txPacket()
        anchor.append(spy.last_write_ns - t0)
    spy.restore()
    loop.close()
    bus.close()
    return ours, anchor


def bench_loop_rate(cycles, repeats=5):
    """Best of ``repeats`` interleaved runs of (bare bus cycle, follow-loop cycle) at 1 Mbaud.

    Returns {name: (rate Hz, wire-time limit Hz, bytes per cycle)} and the follow report.
    """
    bus, loop = open_loop("dxlsim://?ids=1,2&model=XM430-W350&clock=real")
    # one zenith pass (8 s of motion) spread over the run: locks and flips happen
    samples = make_samples(cycles, rate=cycles / 8.0)
    best: dict[str, tuple[float, float, float]] = {}

    def record(name, elapsed, spy):
        wire_s = (spy.tx + spy.rx) * BITS_PER_BYTE / BAUD
        result = (cycles / elapsed, cycles / wire_s, (spy.tx + spy.rx) / cycles)
        if name not in best or result[0] > best[name][0]:
            best[name] = result

    for _ in range(repeats):
        spy = _WireSpy(bus.port_handler)
        t0 = time.perf_counter()
        for i in range(cycles):
            bus.write_goal_positions({1: 0.001 * (i % 100), 2: -0.001 * (i % 100)})
            bus.read_present_positions([1, 2])
        record("bare bus: sync write + sync read", time.perf_counter() - t0, spy)
        spy.restore()
        loop.controller.reset(0.0, 0.0)
        loop.tracker.reset()
        spy = _WireSpy(bus.port_handler)
        t0 = time.perf_counter()
        for s in samples:
            loop.cycle([s])
        record("follow loop cycle", time.perf_counter() - t0, spy)
        spy.restore()
    loop.close()
    bus.close()
    return best, loop.finish()


# --------------------------------------------------------------------------- tracking

RUNS = [  # (name, demo mode, demo rig)
    ("follow, zenith pass, pan-tilt", "follow", "2axis"),
    ("follow, zenith pass, pan-tilt-roll", "follow", "3axis"),
    ("stabilize, boat, pan-tilt", "stabilize", "2axis"),
    ("stabilize, boat, pan-tilt-roll", "stabilize", "3axis"),
]


def _mode(mode, config):
    from orientbridge.cli.demo import stabilize_target
    from orientbridge.gimbal.stabilize import StabilizeMode

    return StabilizeMode(stabilize_target(), config.mount) if mode == "stabilize" else None


def tracking_real_time(mode, rig, seconds, predict=True):
    """The demo's run in real time (imusim:// + dxlsim://, as `orientbridge demo`)."""
    from orientbridge.cli.demo import (
        DEMO_MOTIONS,
        demo_config,
        demo_protocol,
        true_orientation,
    )
    from orientbridge.streaming import SampleReader

    config = demo_config(rig)
    if not predict:
        config = dataclasses.replace(
            config, control=dataclasses.replace(config.control, predict=False)
        )
    protocol = demo_protocol()
    bus = DynamixelBus(config.port, config.baudrate, config.protocol).open()
    with SampleReader(f"imusim://{protocol}?{DEMO_MOTIONS[mode]}", protocol) as reader:
        loop = FollowLoop(
            reader,
            GimbalRig(bus, config),
            config,
            mode=_mode(mode, config),
            reference=true_orientation(reader),
        )
        try:
            report = loop.run(duration=seconds)
        finally:
            loop.close()
            bus.close()
    return report


def tracking_virtual_time(mode, rig, seconds):
    """The same run in virtual time: the error every millisecond."""
    from orientbridge.cli.demo import demo_config
    from orientbridge.gimbal.simrun import simulated_follow

    config = demo_config(rig)
    motion = (
        dict(motion="zenith-pass", period=8, amplitude_deg=150)
        if mode == "follow"
        else dict(motion="boat")
    )
    return simulated_follow(config, seconds, mode=_mode(mode, config), **motion)


def step_response(rig):
    """A 90-degree pan step by goto in virtual time: (settle s, fastest s, overshoot deg)."""
    from orientbridge.cli.demo import demo_config
    from orientbridge.gimbal.kinematics import quat_from_joints
    from orientbridge.gimbal.simrun import simulated_goto

    config = demo_config(rig)
    step = simulated_goto(config, quat_from_joints(math.radians(90), 0.0, 0.0))
    v, a, d = config.pan.max_speed, config.pan.max_accel, math.radians(90)
    fastest = d / v + v / a if d > v * v / a else 2 * math.sqrt(d / a)
    overshoot = math.degrees(max(j[0] for j in step.joints)) - 90.0
    return step.settling_time(math.radians(1.0)), fastest, max(0.0, overshoot)


def _pct(values: dict) -> str:
    return " | ".join(f"{values[p]:.2f}" for p in (50, 95, 99))


def _verdict(run_mode: str, pct: dict) -> str:
    from orientbridge.gimbal.tracking import TARGETS

    wanted = TARGETS[run_mode]
    met = all(pct[p] <= limit for p, limit in wanted)
    told = ", ".join(f"p{p} <= {limit:g}" for p, limit in wanted)
    return f"{told} ({'met' if met else 'MISSED'})"


def print_tracking(seconds):
    print()
    print(
        f"| tracking, the demo's runs ({seconds:g} s, real time), error at each read, deg "
        "| p50 | p95 | p99 | lower bound p50 / p95 | target |"
    )
    print("|---|---|---|---|---|---|")
    for name, mode, rig in RUNS:
        report = tracking_real_time(mode, rig, seconds)
        pct = report.error_percentiles()
        bound = report.error_percentiles((50, 95), report.bound_stats)
        what = report.error_name
        print(
            f"| {name} ({what}) | {_pct(pct)} | {bound[50]:.2f} / {bound[95]:.2f} "
            f"| {_verdict(mode, pct)} |"
        )
        if (mode, rig) == ("follow", "2axis"):
            plain = tracking_real_time(mode, rig, seconds, predict=False)
            pb = plain.error_percentiles((50, 95), plain.bound_stats)
            print(
                f"| anchor: the same without prediction | {_pct(plain.error_percentiles())} "
                f"| {pb[50]:.2f} / {pb[95]:.2f} | |"
            )
    print()
    print(
        f"| the same runs in virtual time ({seconds:g} s), error every 1 ms after the first "
        "0.5 s, deg | p50 | p95 | p99 | lower bound p50 / p95 | target |"
    )
    print("|---|---|---|---|---|---|")
    for name, mode, rig in RUNS:
        run = tracking_virtual_time(mode, rig, seconds)
        pct = run.percentiles(skip_s=0.5)
        report = run.report
        bound = report.error_percentiles((50, 95), report.bound_stats)
        print(
            f"| {name} | {_pct(pct)} | {bound[50]:.2f} / {bound[95]:.2f} | {_verdict(mode, pct)} |"
        )
    print()
    print(
        "| 90-degree pan step (goto, virtual time) | settles within 1 deg | fastest the "
        "limits allow | target | overshoot | target |"
    )
    print("|---|---|---|---|---|---|")
    for rig, name in (("2axis", "pan-tilt"), ("3axis", "pan-tilt-roll")):
        settle, fastest, overshoot = step_response(rig)
        ok = settle is not None and settle <= fastest + 0.050
        shown = "never" if settle is None else f"{settle * 1000:.0f} ms"
        print(
            f"| {name} | {shown} | {fastest * 1000:.0f} ms | <= {fastest * 1000 + 50:.0f} ms "
            f"({'met' if ok else 'MISSED'}) | {overshoot:.2f} deg "
            f"| <= 1 deg ({'met' if overshoot <= 1.0 else 'MISSED'}) |"
        )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=5000, help="host-cost cycles (default 5000)")
    ap.add_argument("--loop-cycles", type=int, default=400, help="cycles per loop-rate run")
    ap.add_argument("--repeats", type=int, default=12, help="interleaved loop-rate runs (best)")
    ap.add_argument("--tracking-s", type=float, default=10.0, help="tracking runs' length (10)")
    ap.add_argument("--skip-tracking", action="store_true", help="host cost and loop rate only")
    args = ap.parse_args(argv)
    ours, anchor = bench_host_cost(args.cycles)
    rates, report = bench_loop_rate(args.loop_cycles, args.repeats)
    om, o99 = statistics.median(ours) / 1e3, percentile(ours, 99) / 1e3
    am, a99 = statistics.median(anchor) / 1e3, percentile(anchor, 99) / 1e3
    print(f"follow loop benchmark ({BAUD} baud, 2 x XM430-W350 on dxlsim://)")
    print()
    print("| host cost per cycle (sample in -> sync write bytes out) | median | p99 | target |")
    print("|---|---|---|---|")
    print(
        f"| follow loop ({args.cycles} cycles) | {om:.1f} us | {o99:.1f} us "
        f"| <= 200 us median ({'met' if om <= 200 else 'MISSED'}) |"
    )
    print(f"| anchor: bare SDK GroupSyncWrite of the same 2 goals | {am:.1f} us | {a99:.1f} us | |")
    print(f"| ratio follow / anchor | {om / am:.1f}x | {o99 / a99:.1f}x | |")
    print()
    print(
        f"| loop rate, best of {args.repeats} x {args.loop_cycles} cycles | bytes/cycle | rate "
        "| wire-time limit | % of limit | target |"
    )
    print("|---|---|---|---|---|---|")
    for name, (rate, limit, nbytes) in rates.items():
        target = ""
        if name.startswith("follow"):
            target = f">= 80 % ({'met' if rate >= 0.8 * limit else 'MISSED'})"
        print(
            f"| {name} | {nbytes:.1f} | {rate:.0f} Hz | {limit:.0f} Hz "
            f"| {100 * rate / limit:.0f} % | {target} |"
        )
    names = list(rates)
    print(f"| ratio follow / bare bus | | {rates[names[1]][0] / rates[names[0]][0]:.2f} | | | |")
    print()
    print(
        f"(follow runs: {report.cycles} cycles, {report.lock_events} lock events, "
        f"{report.flips} flips, {report.read_misses} missed reads)"
    )
    if not args.skip_tracking:
        print_tracking(args.tracking_s)


if __name__ == "__main__":
    main()
