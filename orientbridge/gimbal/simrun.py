"""Follow runs on simulated devices in virtual time: deterministic, as fast as the host allows.

`VirtualImu` is the simulated IMU of ``imusim://`` on a ``dxlsim://`` bus's virtual clock:
``read(timeout)`` moves simulated time (the servos with it) to the next sample, then returns what
the protocol's real parser decodes from the frames due by then, as `SampleReader.read` does on a
port. Nothing depends on how fast the host runs, so tests can bound errors tightly.

`simulated_follow` runs a `FollowLoop` with it on ``dxlsim://...&clock=virtual`` (the real
dynamixel-sdk and bus code, wire time modelled) and measures the error against the true motion
twice: at each cycle's read (the loop's own figure) and every ``probe_s`` in between, from the
simulated servos' positions (no bus traffic): what a camera on the gimbal sees at any moment.
`simulated_goto` does the same for one `goto` move (a step response).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.follow import FollowLoop, FollowReport
from orientbridge.gimbal.goto import GotoResult, goto
from orientbridge.gimbal.kinematics import joints_error, unit_quaternion
from orientbridge.gimbal.rig import GimbalRig
from orientbridge.gimbal.stabilize import TargetMode
from orientbridge.imusim.device import SimulatedImu
from orientbridge.protocols import get_parser

__all__ = ["SimulatedRun", "StepResponse", "VirtualImu", "simulated_follow", "simulated_goto"]

_names = itertools.count()


class VirtualImu:
    """A simulated IMU (``protocol`` frames at ``rate`` Hz along ``motion``) on the virtual
    clock of the simulated servo bus ``sim``. ``on_step(t)`` is called every ``step_s`` of
    simulated time while a read waits (``step_s`` None: time moves in one step)."""

    def __init__(self, sim, protocol="xsens", rate=100.0, *, step_s=None, on_step=None, **motion):
        self.device = SimulatedImu(protocol, rate=rate, **motion)
        self.parser = get_parser(protocol)
        self.sim = sim
        self.t0 = sim.clock.now()
        self.sent = 0
        self.step_s = step_s
        self.on_step = on_step

    def true_orientation(self, t: float):
        """The IMU's true orientation (ENU/FLU) at simulated time ``t``."""
        return tuple(float(c) for c in self.device.motion.q(t - self.t0))

    def read(self, timeout):
        now = self.sim.clock.now()
        due = self.t0 + self.sent / self.device.rate
        end = min(due, now + timeout)
        while now < end - 1e-12:
            self.sim.advance(end - now if self.step_s is None else min(self.step_s, end - now))
            now = self.sim.clock.now()
            if self.on_step is not None:
                self.on_step(now)
        n = math.floor((now - self.t0) * self.device.rate + 1e-9) + 1 - self.sent
        if n <= 0:
            return []
        data = b"".join(map(self.device.frame, self.device.samples(self.sent, n)))
        self.sent += n
        return self.parser.feed(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@dataclass
class SimulatedRun:
    """A simulated follow run: the loop's report, and the error (radians) every ``probe_s``
    from the simulated servos' positions (``continuous``, with its times ``times`` and the
    joint angles ``joints``)."""

    report: FollowReport
    continuous: list[float] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    joints: list[tuple[float, ...]] = field(default_factory=list)

    def percentiles(self, ps=(50, 95, 99), skip_s: float = 0.0) -> dict[int, float]:
        """Percentiles (degrees, nearest rank) of the continuous error after ``skip_s``."""
        t0 = self.times[0] if self.times else 0.0
        data = sorted(
            e for e, t in zip(self.continuous, self.times, strict=True) if t - t0 >= skip_s
        )
        return self.report.error_percentiles(ps, data)


def simulated_follow(
    config: GimbalConfig,
    duration: float,
    *,
    mode: TargetMode | None = None,
    protocol: str = "xsens",
    rate: float = 100.0,
    probe_s: float = 0.001,
    servo_options: str = "",
    **motion,
) -> SimulatedRun:
    """Follow ``motion`` (`SimulatedImu` keywords: motion=, period=, amplitude_deg=, noise_deg=
    ...) for ``duration`` simulated seconds on simulated XM430-W350 servos with the IDs of
    ``config``, in virtual time. ``servo_options`` are extra ``dxlsim://`` options
    (``"&drop=0.01"``)."""

    config, bus, sim = _simulated_rig(config, servo_options)
    run = SimulatedRun(FollowReport())
    rig = GimbalRig(bus, config)
    loop = None

    probes: list[tuple[float, tuple[float, ...]]] = []

    def probe(t: float) -> None:
        if loop is not None and loop.started:
            servos = tuple(sim.servo(axis.id).position_rad for axis in loop.rig.axes)
            probes.append((t, servos))

    imu = VirtualImu(sim, protocol, rate, step_s=probe_s, on_step=probe, **motion)
    loop = FollowLoop(
        imu,
        rig,
        config,
        clock=sim.clock.now,
        mode=mode,
        reference=imu.true_orientation,
        keep_series=True,
    )
    try:
        run.report = loop.run(duration=duration)
    finally:
        loop.close()
        bus.close()
    # the truth for every probe in one go (the motion is numpy code: slow one time at a time)
    times = np.array([t for t, _ in probes])
    truths = imu.device.motion.q(times - imu.t0) if probes else ()
    for (t, servos), truth in zip(probes, truths, strict=True):
        joints = tuple(axis.from_servo(v) for axis, v in zip(loop.rig.axes, servos, strict=True))
        target = loop.mode.target(tuple(float(c) for c in truth))
        run.continuous.append(
            joints_error(target, joints[:2] if loop.mode.pointing_only else joints)
        )
        run.times.append(t)
        run.joints.append(joints)
    return run


def _simulated_rig(config: GimbalConfig, servo_options: str = "", start: str = ""):
    """(config on a fresh virtual-clock dxlsim:// bus, the open DynamixelBus, the SimBus)."""
    from orientbridge.dxlsim import registry
    from orientbridge.dynamixel.bus import DynamixelBus

    name = f"simrun{next(_names)}"
    ids = ",".join(str(i) for i in config.ids)
    pos = f"&pos={start}" if start else ""
    url = f"dxlsim://{name}?ids={ids}&model=XM430-W350&clock=virtual{pos}{servo_options}"
    config = replace(config, port=url)
    bus = DynamixelBus(url, config.baudrate, config.protocol, latency_ms=1).open()
    return config, bus, registry.get_bus(name)


@dataclass
class StepResponse:
    """One simulated goto move: ``times`` (s from the first goal), the ``errors`` (radians:
    pointing on a pan-tilt, orientation on a pan-tilt-roll) and ``joints`` every probe, and
    goto's own result."""

    result: GotoResult
    times: list[float] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    joints: list[tuple[float, ...]] = field(default_factory=list)

    def settling_time(self, tolerance: float) -> float | None:
        """Seconds until the error enters ``tolerance`` (radians) for good; None if never."""
        inside = None
        for t, e in zip(self.times, self.errors, strict=True):
            if e <= tolerance:
                inside = t if inside is None else inside
            else:
                inside = None
        return inside


def simulated_goto(
    config: GimbalConfig, q, *, after_s: float = 0.5, probe_s: float = 0.001, timeout: float = 10.0
) -> StepResponse:
    """`goto` ``q`` (``wait``) on simulated XM430-W350 servos in virtual time, then ``after_s``
    more of holding, probing every ``probe_s``."""
    config, bus, sim = _simulated_rig(config)
    rig = GimbalRig(bus, config)
    target = unit_quaternion(q)
    response = StepResponse(None)
    start = None
    three = config.roll is not None

    def probe():
        joints = tuple(axis.from_servo(sim.servo(axis.id).position_rad) for axis in rig.axes)
        response.times.append(sim.clock.now() - start)
        response.joints.append(joints)
        response.errors.append(joints_error(target, joints if three else joints[:2]))

    def sleep(dt: float) -> None:
        nonlocal start
        if start is None:
            start = sim.clock.now()
        end = sim.clock.now() + dt
        while sim.clock.now() < end - 1e-12:
            sim.advance(min(probe_s, end - sim.clock.now()))
            probe()

    try:
        response.result = goto(
            rig, config, target, wait=True, timeout=timeout, clock=sim.clock.now, sleep=sleep
        )
        sleep(after_s)
    finally:
        bus.close()
    return response
