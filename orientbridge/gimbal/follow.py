"""The follow loop: IMU samples in, filtered and predicted targets, safe goals out, every cycle.

One cycle: fold the IMU samples that arrived into the target tracker (each re-expressed in
ENU/FLU and turned into the target by the mode: follow ``mount * q``, stabilize
``base^-1 * world target``, see `orientbridge.gimbal.stabilize`; timed by the device's clock,
with the gyro as the target's rate), predict the target to the moment this cycle's goal takes
effect (`orientbridge.gimbal.predict`), step the controller with it and its rate (limits,
lock, flip, rate limits: a prediction never carries a goal past them), send every goal in one
sync write, and read the present positions back (one sync read) to measure the error. Without
samples the loop still cycles at ``control.min_rate_hz`` holding its goal, which keeps the armed
bus watchdog fed; if the host dies the watchdog stops the servos. Past
``control.stall_timeout`` without samples the gimbal holds (a "stall" event) until samples
return.

The error is the angle between the target and where the camera is (forward kinematics of the
present positions): the pointing on a pan-tilt, the whole orientation on a pan-tilt-roll. It is
measured against the target at the moment the positions were read: the true one when the loop
is given the simulation's ``reference``, else the tracker's estimate.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from orientbridge.dynamixel.errors import CommunicationError, DynamixelError, ServoStatusError
from orientbridge.dynamixel.packets import StatusError as P2ErrorNumber
from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.controller import GimbalController, Goal
from orientbridge.gimbal.kinematics import forward_components, joints_error, roll_components
from orientbridge.gimbal.predict import SampleClock, TargetTracker
from orientbridge.gimbal.report import FollowReport
from orientbridge.gimbal.rig import GimbalRig
from orientbridge.gimbal.stabilize import FollowMode, TargetMode
from orientbridge.protocols.frames import to_ros_enu_flu

__all__ = ["CycleStatus", "FollowError", "FollowLoop", "FollowReport"]


#: --recover reboots one servo at most this often within RECOVERY_WINDOW_S; a fault that comes
#: back sooner (a jammed axis, a supply that sags) ends follow instead of rebooting for ever
MAX_RECOVERIES = 3
RECOVERY_WINDOW_S = 60.0
#: after a missed read, hardware error status is read at once, but not more often than this
#: (on a noisy bus a read misses now and then without any fault)
MISSED_READ_CHECK_S = 0.05
#: most extra reads a cycle makes to catch up with samples already waiting on the IMU port
MAX_CATCH_UP_READS = 1000
#: attempts after the first for each transaction of the set-up and the release (the loop's own:
#: the bus's)
SETUP_RETRIES = 5


class FollowError(RuntimeError):
    """The loop cannot go on (a servo fault without --recover); the message says what to do."""


#: weight of the newest cycle in the loop's running averages (bus time, cycle period)
AVERAGE_WEIGHT = 0.1
#: a trapezoidal profile re-planned at every goal lags its goals by this many cycles
SERVO_RESPONSE_CYCLES = 0.75


@dataclass
class CycleStatus:
    """What one cycle did; angles in radians, ``error`` None when the servos did not answer.
    ``present_roll`` None on a pan-tilt; ``lower_bound``: the angle the target turned in one
    sample interval plus the bus round trip (what a loop without prediction cannot beat)."""

    t: float
    goal: Goal
    present_pan: float | None
    present_tilt: float | None
    error: float | None
    residual_roll: float
    new_sample: bool
    stalled: bool
    events: list[str]
    present_roll: float | None = None
    lower_bound: float | None = None


def stall_text(reader, timeout: float, samples: int) -> str | None:
    """The event for a stall of ``reader`` past ``timeout`` s; what to check comes from the
    reader itself (``stall_hint``: a serial port's baud, a Zenoh key's publisher), since advice
    for another source points the wrong way. A reader whose ``stall_text`` gives None (the view's
    page target, which is quiet until dragged) reports no stall."""
    own = getattr(reader, "stall_text", None)
    if own is not None:
        return own(timeout, samples)
    hint = ""
    if not samples:
        advice = getattr(reader, "stall_hint", None) or "check --protocol and --imu-baud"
        hint = f" (no sample yet: {advice})"
    return f"IMU stalled for {timeout:g} s: holding{hint}"


class FollowLoop:
    """Drive a `GimbalRig` from an IMU sample source.

    ``reader`` is anything with ``read(timeout) -> list[Sample]`` (e.g.
    `orientbridge.streaming.SampleReader`). ``clock`` returns seconds (monotonic). ``mode``:
    where the target comes from (`FollowMode` with the config's mount by default, or
    `orientbridge.gimbal.stabilize.StabilizeMode`). ``reference``: for simulations, the true
    IMU orientation (ENU/FLU) at a time of ``clock``, to measure the error against the truth.
    ``keep_series``: keep every cycle's errors in the report's lists (the statistics are kept
    in fixed memory either way).

    The loop degrades instead of quitting on a noisy bus: a goal write or a read that fails
    skips that cycle's use of it and is counted; housekeeping (arming and re-arming the
    watchdog, a reboot with ``recover``) that fails is tried again on a later cycle. It ends
    (`FollowError`, the CLI then switches torque off) only on what is real: a servo that
    answers no read for ``control.servo_timeout``, a confirmed hardware error without
    ``recover``, a goal outside a joint's limits (refused by the bus), a port that is gone.
    """

    def __init__(
        self,
        reader,
        rig: GimbalRig,
        config: GimbalConfig,
        *,
        recover: bool = False,
        clock: Callable[[], float] = time.monotonic,
        mode: TargetMode | None = None,
        reference: Callable[[float], tuple] | None = None,
        keep_series: bool = False,
    ):
        self.reader = reader
        self.rig = rig
        self.config = config
        self.recover = recover
        self.clock = clock
        c = config.control
        self.mode = mode or FollowMode(config.mount)
        self.reference = reference
        self.controller = GimbalController(config.pan, config.tilt, c, roll=config.roll)
        # past the prediction's horizon a turn slows down as the slowest joint can
        self.tracker = TargetTracker(
            c.smoothing, brake_accel=min(axis.max_accel for axis in config.axes)
        )
        self.sample_clock = SampleClock(c.imu_latency)
        self.report = FollowReport(error_name=self.mode.error_name, keep_series=keep_series)
        self.period = 1.0 / c.min_rate_hz
        #: running averages (s): one write + read on the bus, one cycle, one sample interval
        self.bus_time = 0.0
        self.cycle_time = 0.0
        self.sample_interval = 0.0
        self._last_sample_at: float | None = None
        self._last_t: float | None = None
        self._last_sample_t: float | None = None
        self._stalled = False
        self._next_error_check = 0.0
        self._recovered_at: dict[int, list[float]] = {}
        self._t0: float | None = None
        self._watchdog_due = False  # armed by the next cycle, after its goal write
        self._heard: dict[int, float] = {}  # when each servo last answered a read
        self._last_check = -math.inf
        self.started = False

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Set up the servos, start from where they are, torque on; the bus watchdog is armed
        by the first cycle (`cycle`), once goals flow at the loop's rate.

        Armed here instead, whatever runs between start and the loop (a Zenoh session's first
        samples, lazy imports, a web server starting) would count as a host pause and trip it.
        """
        with _patient(self.rig.bus):
            self._start()

    def _start(self) -> None:
        self.rig.setup()
        self.started = True  # from here on, close() switches the torque off
        self.controller = GimbalController(
            self.rig.pan, self.rig.tilt, self.config.control, roll=self.rig.roll
        )
        self.controller.reset(*self.rig.present_joints())
        watchdog = self.config.control.watchdog or None
        if watchdog and self.config.protocol >= 2.0:
            self.rig.clear_watchdog()  # a trip left by an earlier run would refuse our goals
            self._watchdog_due = True
        self.rig.enable(None)
        if watchdog and self.config.protocol < 2.0:
            self.rig.arm_watchdog(watchdog)  # P1 has none: says so in the rig's notes
        self.rig.write_goal(self.controller.goal)
        self._t0 = self._last_t = self._last_sample_t = self.clock()
        self._heard = dict.fromkeys(self.rig.ids, self._t0)

    def close(self, keep_torque: bool = False) -> None:
        """Torque off (or, with ``keep_torque``, hold with the watchdog disarmed)."""
        if not self.started:
            return
        self.started = False
        with _patient(self.rig.bus):  # confirmed on a noisy bus too
            if keep_torque:
                self.rig.disarm_watchdog()
            else:
                self.rig.release()

    # ------------------------------------------------------------------ cycles

    @staticmethod
    def _enu(sample):
        """The sample in ENU world / FLU body (NED/FRD devices are re-expressed)."""
        if getattr(sample, "frame", "ENU") != "ENU" or getattr(sample, "body", "FLU") != "FLU":
            return to_ros_enu_flu(sample)
        return sample

    def target_from_sample(self, sample) -> tuple[float, float, float, float]:
        """The target (gimbal base frame, (w, x, y, z)) this sample asks for: its orientation
        re-expressed in ENU/FLU, then turned into the target by the mode (follow:
        mount * q; stabilize: base^-1 * world target)."""
        return self.mode.target(self._enu(sample).q)

    def observe(self, samples, now: float) -> bool:
        """Fold the samples (oldest first) that arrived by ``now`` into the target tracker:
        each timed by the device's clock and with the gyro, if it has one, as its rate.
        Returns False when the newest one is unusable (zero, NaN or infinite): refused."""
        accepted = True
        for sample in samples:
            try:
                target = self.target_from_sample(sample)
                gyro = getattr(sample, "gyro", None)
                if gyro is not None and sample is not self._enu(sample):
                    gyro = self._enu(sample).gyro
            except (TypeError, ValueError, ZeroDivisionError):  # a zero quaternion, say
                accepted = False
                continue
            t = self.sample_clock.time_of(getattr(sample, "device_t", None), now)
            if self._last_sample_at is not None and t > self._last_sample_at:
                self.sample_interval = _average(self.sample_interval, t - self._last_sample_at)
            self._last_sample_at = t
            try:
                rate = self.mode.rate(target, gyro)
            except (TypeError, ValueError):
                rate = None
            accepted = self.tracker.update(target, t, rate)
        return accepted

    def lookahead(self) -> float:
        """Seconds from a cycle's start to the moment its goal is aimed at: the write's half of
        the bus round trip, plus the servos' response, plus ``control.lead``.

        The response of a trapezoidal profile re-planned at every goal (X-series position mode,
        and dxlsim's model of it) is `SERVO_RESPONSE_CYCLES` of a cycle: the servo reaches the
        goal's aim point about half a cycle after the write, then brakes towards it until the
        next goal comes. Aiming three quarters of a cycle ahead centres the error on zero (on
        dxlsim in virtual time, the zenith pass's error at any moment had its median at 0.02
        deg aiming 0.75 of a cycle ahead, 0.10 at 0.5 and 0.11 at 1.0).
        """
        return (
            0.5 * self.bus_time + SERVO_RESPONSE_CYCLES * self.cycle_time + self.config.control.lead
        )

    def cycle(self, samples=(), now: float | None = None) -> CycleStatus:
        """One control cycle with the samples that arrived since the last one."""
        now = self.clock() if now is None else now
        dt = 0.0 if self._last_t is None else now - self._last_t
        if dt > 0.0:
            self.cycle_time = _average(self.cycle_time, min(dt, self.period))
        self._last_t = now
        new = bool(samples)
        refused = False
        if new:
            self.report.samples += len(samples)
            refused = not self.observe(samples, now)
            self._last_sample_t = now
            if self._stalled:
                self._stalled = False
                self.controller.stats.events.append("IMU samples back: following again")
        elif (
            not self._stalled
            and self._last_sample_t is not None
            and now - self._last_sample_t > self.config.control.stall_timeout
        ):
            self._stalled = True
            self.report.stalls += 1
            text = stall_text(self.reader, self.config.control.stall_timeout, self.report.samples)
            if text:
                self.controller.stats.events.append(text)
        if refused:
            goal = self.controller.refuse()
        elif not self.tracker.ready or self._stalled:
            goal = self.controller.hold()
        elif self.config.control.predict:
            q, rate = self.tracker.predict(now + self.lookahead())
            goal = self.controller.step(q, dt, rate)
        else:
            goal = self.controller.step(self.tracker.q, dt)
        t_write = self.clock()
        try:
            self.rig.write_goal(goal)
        except DynamixelError as exc:
            if not _transient(exc):
                raise
            self.report.missed_writes += 1  # the next cycle's goal goes instead
        self.report.cycles += 1
        joints = self.rig.read_joints()
        t_read = self.clock()
        self.bus_time = _average(self.bus_time, t_read - t_write)
        self._check_heard(joints, now)
        # the positions were sampled about half way through the write and the read
        error, roll, bound, orientation = self._measure(goal, joints, 0.5 * (t_write + t_read))
        if error is not None:
            self.report.add(
                error,
                t=now - (self._t0 if self._t0 is not None else now),
                tolerance=self.config.control.tolerance,
                orientation=orientation,
                bound=bound,
            )
        if self._watchdog_due:
            self._housekeeping(self._arm_watchdog)
        missed = None in joints and now - self._last_check >= MISSED_READ_CHECK_S
        if missed or now >= self._next_error_check:
            self._next_error_check = now + self.config.control.error_check_s
            self._last_check = now
            self._check_hardware(goal)
        return CycleStatus(
            now,
            goal,
            joints[0],
            joints[1],
            error,
            roll,
            new,
            self._stalled,
            self.controller.take_events(),
            joints[2] if len(joints) > 2 else None,
            bound,
        )

    def target_at(self, t: float):
        """(target, rate) at time ``t``: the truth with a ``reference``, else the tracker's
        prediction; None before the first sample."""
        if self.reference is not None:
            now, later = self.reference(t), self.reference(t + 1e-3)
            if now is None or later is None:
                return None
            q, ahead = self.mode.target(now), self.mode.target(later)
            return q, _rate_between(q, ahead, 1e-3)
        if not self.tracker.ready:
            return None
        return self.tracker.predict(t)

    def _measure(self, goal: Goal, joints, t: float):
        """(error, residual roll, lower bound, orientation error) of a cycle whose present
        positions ``joints`` were read at ``t``: None where unknown (the orientation error is
        measured in stabilize mode on three axes only)."""
        seen = self.target_at(t)
        if seen is None:
            return None, 0.0, None, None
        target, rate = seen
        pointing = self.mode.pointing_only
        orientation = None
        try:
            roll = roll_components(target, goal.pan, goal.tilt)
            if len(joints) > 2:
                roll = (roll - goal.roll + math.pi) % (2.0 * math.pi) - math.pi
            error = joints_error(target, joints[:2] if pointing else joints)
            if pointing and len(joints) > 2 and error is not None:
                orientation = joints_error(target, joints)
        except (ValueError, ZeroDivisionError, TypeError):
            return None, 0.0, None, None
        if error is None or not math.isfinite(error):
            return None, roll, None, None
        axes = 2 if pointing else len(joints)
        return error, roll, self._lower_bound(target, rate, axes), orientation

    def _lower_bound(self, target, rate, axes: int) -> float | None:
        """The angle the target turns in one sample interval plus one bus round trip: what the
        error cannot go below without prediction. Two axes count only the turn of the
        forward vector; three, the whole turn."""
        if rate is None or not self.sample_interval:
            return None
        wx, wy, wz = rate
        if axes == 2:
            fx, fy, fz = forward_components(*target)
            wx, wy, wz = wy * fz - wz * fy, wz * fx - wx * fz, wx * fy - wy * fx
        return math.sqrt(wx * wx + wy * wy + wz * wz) * (self.sample_interval + self.bus_time)

    def _check_heard(self, joints, now: float) -> None:
        """End the loop when a servo has answered no read for ``control.servo_timeout``."""
        limit = self.config.control.servo_timeout
        for axis, joint in zip(self.rig.axes, joints, strict=True):
            if joint is not None:
                self._heard[axis.id] = now
            elif now - self._heard.get(axis.id, now) > limit:
                silent = now - self._heard[axis.id]
                raise FollowError(
                    f"{axis.name} servo ID {axis.id} has answered no read for {silent:.2f} s "
                    f"([control] servo_timeout_s = {limit:g}); check its power, wiring and "
                    "connectors, then run again"
                )

    def _housekeeping(self, task, *args) -> bool:
        """Run a housekeeping ``task``; a failure on the bus (no reply, a damaged packet) is
        counted and the task tried again on a later cycle. Returns whether it ran."""
        try:
            task(*args)
            return True
        except DynamixelError as exc:
            if not _transient(exc):
                raise
            self.report.housekeeping_retries += 1
            self._next_error_check = self.clock()  # the next cycle checks again
            return False

    def _arm_watchdog(self) -> None:
        self.rig.arm_watchdog(self.config.control.watchdog)
        self._watchdog_due = False

    def _check_hardware(self, goal: Goal) -> None:
        """Read the servos' hardware error status (faults are acted on only once the bus has
        confirmed them), recover or end, then check the watchdog."""
        faults = self.rig.hardware_errors()
        for dxl_id, err in faults.items():
            msg = f"servo ID {dxl_id} reports a hardware error: {err}"
            self.controller.stats.events.append(msg)
            if not self.recover:
                raise FollowError(
                    f"{msg}; it has switched its torque off. Remove the cause (load, heat, "
                    "supply), then run again, or add --recover to reboot and restore it "
                    "automatically"
                )
            now = self.clock()
            recent = [t for t in self._recovered_at.get(dxl_id, []) if now - t < RECOVERY_WINDOW_S]
            if len(recent) >= MAX_RECOVERIES:
                raise FollowError(
                    f"{msg} again, after {len(recent)} reboots within {RECOVERY_WINDOW_S:g} s; "
                    "the fault keeps coming back, so remove the cause (a jammed axis, the load, "
                    "heat, the supply) before running again"
                )
            if not self._housekeeping(self.rig.recover, dxl_id, goal):
                self.controller.stats.events.append(
                    f"servo ID {dxl_id}: reboot failed on the bus; trying again"
                )
                continue
            self._recovered_at[dxl_id] = [*recent, now]
            self.controller.stats.events.append(f"servo ID {dxl_id} rebooted and restored")
        self._housekeeping(self._check_watchdog, goal)

    def _check_watchdog(self, goal: Goal) -> None:
        """Find a tripped bus watchdog, re-arm it and send the goal again, and say so.

        A host that pauses longer than the watchdog (a 2-core machine starting a browser will)
        leaves the servos refusing every goal, silently for sync writes, while the loop would
        otherwise go on reporting that it follows.
        """
        check = getattr(self.rig.bus, "check_watchdog", None)
        if check is None or not self.rig.torque_on or not self.rig.watchdog_armed:
            return
        try:
            tripped = check(self.rig.ids, rearm=True)
        except ServoStatusError as exc:
            if exc.status.error != P2ErrorNumber.DATA_RANGE:
                raise
            # the goal sent again after re-arming was refused: the re-arm did not reach the
            # servo, or it tripped once more; the next cycle checks again
            self.report.housekeeping_retries += 1
            self._next_error_check = self.clock()
            return
        if tripped:
            self.report.watchdog_trips += 1
            self.controller.stats.events.append(
                f"bus watchdog tripped on ID {', '.join(map(str, tripped))} (host paused over "
                f"{self.config.control.watchdog * 1000:g} ms): re-armed"
            )
            self.rig.write_goal(goal)

    def run(self, duration: float | None = None, on_cycle=None, should_stop=None) -> FollowReport:
        """Cycle until ``duration`` seconds pass or ``should_stop()`` is true; return the report."""
        if not self.started:
            self.start()
        end = None if duration is None else self._t0 + duration
        try:
            while True:
                now = self.clock()
                if end is not None and now >= end:
                    break
                if should_stop is not None and should_stop():
                    break
                timeout = self.period if end is None else max(0.0, min(self.period, end - now))
                samples = self._catch_up(self.reader.read(timeout))
                status = self.cycle(samples)
                self.report.events.extend(status.events)
                if on_cycle is not None:
                    on_cycle(status)
        finally:
            self.finish()
        return self.report

    def _catch_up(self, samples):
        """``samples`` and every sample already waiting on the reader's port: a loop that fell
        behind (a loaded host) folds them all into one cycle and aims at the newest, instead
        of working through a backlog one sample a cycle, ever later."""
        port = getattr(self.reader, "port", None)
        if not samples or port is None:
            return samples
        samples = list(samples)
        for _ in range(MAX_CATCH_UP_READS):
            try:
                if not port.in_waiting:
                    break
            except (OSError, AttributeError, TypeError):
                break
            more = self.reader.read(0.0)
            if not more:
                break
            samples += more
        return samples

    def finish(self) -> FollowReport:
        """Fold the controller's and rig's counters into the report."""
        r, s = self.report, self.controller.stats
        r.duration = (self._last_t or 0.0) - (self._t0 or 0.0)
        r.lock_events, r.clamp_events = s.lock_events, s.clamp_events
        r.clamped_cycles = s.clamped_cycles
        r.flips, r.refused = s.flips, s.refused
        r.read_misses = self.rig.stats.read_misses
        r.hardware_errors = self.rig.stats.hardware_errors
        r.recoveries = self.rig.stats.recoveries
        return r


@contextlib.contextmanager
def _patient(bus):
    """The set-up and the release have no cycle to keep: on a noisy bus their transactions
    may try more often."""
    retries = getattr(bus, "retries", None)
    if isinstance(retries, int):
        bus.retries = max(retries, SETUP_RETRIES)
    try:
        yield
    finally:
        if isinstance(retries, int):
            bus.retries = retries


def _transient(exc: Exception) -> bool:
    """Whether a bus error is noise the loop rides through (no valid reply after the bus's
    retries, or the servo saw a damaged packet), not a fault, a limit or a port that is gone."""
    if isinstance(exc, CommunicationError):
        return True
    if isinstance(exc, ServoStatusError):
        return exc.status.protocol >= 2.0 and exc.status.error == P2ErrorNumber.CRC
    return False


def _average(mean: float, value: float) -> float:
    """A running average (the first value is taken whole)."""
    return value if mean == 0.0 else mean + AVERAGE_WEIGHT * (value - mean)


def _rate_between(a, b, h: float) -> tuple[float, float, float]:
    """The base-frame angular rate (rad/s) that turns orientation a into b in ``h`` seconds."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    # d = b a^-1
    dw = bw * aw + bx * ax + by * ay + bz * az
    dx = -bw * ax + bx * aw - by * az + bz * ay
    dy = -bw * ay + bx * az + by * aw - bz * ax
    dz = -bw * az - bx * ay + by * ax + bz * aw
    if dw < 0.0:
        dw, dx, dy, dz = -dw, -dx, -dy, -dz
    s = math.sqrt(dx * dx + dy * dy + dz * dz)
    k = 0.0 if s < 1e-15 else 2.0 * math.atan2(s, dw) / s / h
    return dx * k, dy * k, dz * k
