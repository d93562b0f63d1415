"""The follow loop and rig against in-test fakes: set-up order, safety on exit, stalls, faults."""

import dataclasses
import math

import pytest

from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.follow import FollowError, FollowLoop
from orientbridge.gimbal.kinematics import quat_from_pan_tilt
from orientbridge.gimbal.rig import GimbalRig, RigError

from .fakes import FakeBus, FakeClock, FakeReader

DEG = math.radians


def make_config(**control):
    cfg = GimbalConfig()
    return dataclasses.replace(
        cfg, control=dataclasses.replace(cfg.control, smoothing=0.0, **control)
    )


def make_loop(quats, bus=None, config=None, **kw):
    clock = FakeClock()
    bus = bus or FakeBus()
    config = config or make_config()
    reader = FakeReader(quats, clock, fail_after=kw.pop("fail_after", None))
    loop = FollowLoop(reader, GimbalRig(bus, config), config, clock=clock, **kw)
    return loop, bus, clock


def test_setup_order_configure_with_torque_off_then_torque_then_watchdog_in_the_first_cycle():
    # the fake bus refuses configure with torque on (EEPROM), as a servo does
    loop, bus, _ = make_loop([])
    loop.start()
    names = [c[0] for c in bus.calls]
    assert names[:2] == ["add_servo", "add_servo"]
    assert names.index("configure") < names.index("set_torque")
    torque_on = bus.calls.index(("set_torque", (1, 2), True))
    # start only clears a trip left by an earlier run; it arms nothing
    assert [c for c in bus.calls if c[0] == "arm_watchdog"] == [("arm_watchdog", (1, 2), 0.0)]
    assert names.index("arm_watchdog") < torque_on
    assert all(s.watchdog == 0.0 and s.torque for s in bus.servos.values())
    loop.cycle([])
    armed = bus.calls.index(("arm_watchdog", (1, 2), pytest.approx(0.1)))
    first_goal_of_the_loop = max(
        i for i, c in enumerate(bus.calls[:armed]) if c[0] == "write_goal_positions"
    )
    assert torque_on < first_goal_of_the_loop < armed
    assert all(s.watchdog == pytest.approx(0.1) for s in bus.servos.values())


def test_follow_tracks_and_releases_torque_at_the_end():
    target = quat_from_pan_tilt(DEG(40), DEG(-20))
    loop, bus, _ = make_loop([target] * 200)
    report = loop.run(duration=2.5)
    loop.close()
    assert report.samples == 200
    assert math.degrees(bus.servos[1].goal) == pytest.approx(40, abs=0.01)
    assert math.degrees(bus.servos[2].goal) == pytest.approx(-20, abs=0.01)
    assert report.error_percentiles()[50] < 45
    assert report.error_stats.min < DEG(0.1)
    assert not any(s.torque for s in bus.servos.values())


def test_direction_and_offset_map_joint_to_servo():
    cfg = make_config()
    cfg = dataclasses.replace(
        cfg, pan=dataclasses.replace(cfg.pan, direction=-1, centre_offset=DEG(10))
    )
    loop, bus, _ = make_loop([quat_from_pan_tilt(DEG(30), 0.0)] * 150, config=cfg)
    loop.run(duration=1.0)
    assert math.degrees(bus.servos[1].goal) == pytest.approx(-30 + 10, abs=0.01)
    assert math.degrees(loop.controller.goal.pan) == pytest.approx(30, abs=0.01)


def test_keep_torque_leaves_torque_on_and_disarms_the_watchdog():
    loop, bus, _ = make_loop([quat_from_pan_tilt(0.1, 0.1)] * 5)
    loop.start()
    loop.run(duration=0.03)
    loop.close(keep_torque=True)
    assert all(s.torque for s in bus.servos.values())
    assert all(s.watchdog == 0.0 for s in bus.servos.values())


def test_release_switches_torque_off_then_disarms_the_watchdog():
    loop, bus, _ = make_loop([quat_from_pan_tilt(0.1, 0.1)] * 5)
    loop.run(duration=0.03)
    loop.close()
    assert not any(s.torque for s in bus.servos.values())
    assert all(s.watchdog == 0.0 for s in bus.servos.values())
    names = [c[0] for c in bus.calls]
    torque_off = len(names) - 1 - names[::-1].index("set_torque")
    assert bus.calls[torque_off] == ("set_torque", (1, 2), False)
    assert bus.calls[-1] == ("arm_watchdog", (1, 2), 0.0)
    assert torque_off < len(names) - 1


def test_torque_off_after_an_exception():
    loop, bus, _ = make_loop([quat_from_pan_tilt(0.1, 0.1)] * 50, fail_after=10)
    with pytest.raises(RuntimeError, match="cable"):
        try:
            loop.run(duration=5.0)
        finally:
            loop.close()
    assert not any(s.torque for s in bus.servos.values())


def test_stall_holds_then_resumes():
    quats = [quat_from_pan_tilt(DEG(20), 0.0)] * 50 + [None] * 60
    quats += [quat_from_pan_tilt(DEG(-20), 0.0)] * 150
    loop, bus, _ = make_loop(quats, config=make_config(stall_timeout=0.3))
    held = []

    def watch(status):
        if status.stalled:
            held.append(status.goal.pan)

    report = loop.run(duration=2.5, on_cycle=watch)
    assert report.stalls == 1
    assert held and max(held) == min(held)
    assert any("stalled" in e for e in report.events)
    assert any("back" in e for e in report.events)
    assert math.degrees(bus.servos[1].goal) == pytest.approx(-20, abs=0.01)


def test_no_sample_at_all_says_what_to_check():
    # e.g. the wrong --protocol: bytes arrive, no frame decodes
    loop, _, _ = make_loop([None] * 100, config=make_config(stall_timeout=0.3))
    report = loop.run(duration=1.0)
    assert report.samples == 0 and report.stalls == 1
    assert any("check --protocol and --imu-baud" in e for e in report.events)


def test_refused_target_holds_previous_goal():
    good = quat_from_pan_tilt(DEG(15), DEG(5))
    loop, bus, _ = make_loop([good] * 100 + [(math.nan, 0, 0, 0)] * 5)
    report = loop.run(duration=1.05)
    assert report.refused == 5
    assert math.degrees(bus.servos[1].goal) == pytest.approx(15, abs=0.01)


@pytest.mark.parametrize("bad", [(math.nan, 0, 0, 0), (0, 0, 0, 0), (1, math.inf, 0, 0)])
def test_a_bad_sample_is_refused_with_smoothing_on_and_following_goes_on(bad):
    """With the default SLERP smoothing a zero/NaN/inf sample used to reach slerp, which raised
    and ended follow; it is refused like any bad target, and the next good ones are followed."""
    quats = [quat_from_pan_tilt(DEG(15), DEG(5))] * 50 + [bad]
    quats += [quat_from_pan_tilt(DEG(-30), 0.0)] * 100
    loop, bus, _ = make_loop(quats, config=GimbalConfig())  # smoothing_s 0.05
    report = loop.run(duration=1.6)
    assert report.refused >= 1
    assert math.degrees(bus.servos[1].goal) == pytest.approx(-30, abs=0.01)


def test_overload_without_recover_stops_with_a_clear_error():
    loop, bus, _ = make_loop([quat_from_pan_tilt(0.2, 0.0)] * 100)
    loop.start()
    for _ in range(5):
        loop.cycle(loop.reader.read(0.02))
    bus.overload(2)
    with pytest.raises(FollowError, match="--recover"):
        for _ in range(30):
            loop.cycle(loop.reader.read(0.02))
    loop.close()
    assert not any(s.torque for s in bus.servos.values())


def test_overload_with_recover_reboots_and_restores():
    loop, bus, _ = make_loop([quat_from_pan_tilt(0.2, 0.0)] * 100, recover=True)
    loop.start()
    bus.overload(2)
    for _ in range(30):
        loop.cycle(loop.reader.read(0.02))
    assert ("reboot", 2) in bus.calls
    servo = bus.servos[2]
    assert servo.torque and servo.watchdog == pytest.approx(0.1) and servo.error == 0
    assert loop.finish().recoveries == 1


def test_missing_servo_gives_an_actionable_error():
    loop, _, _ = make_loop([], bus=FakeBus(ids=(1,)))
    with pytest.raises(RigError, match=r"set \[tilt\] id"):
        loop.start()


def test_lost_reads_are_counted_and_the_loop_goes_on():
    loop, bus, _ = make_loop([quat_from_pan_tilt(0.3, 0.1)] * 40)
    loop.start()
    bus.drop_reads = True
    report = loop.run(duration=0.3)
    assert report.cycles > 10
    assert report.read_misses == report.cycles
    assert report.measured == 0 and report.errors == []


def test_no_start_without_knowing_where_the_servos_are():
    """Unread present positions used to start the controller at (0, 0): the first goal sent a
    servo standing at 80 degrees back to the centre at full speed."""
    bus = FakeBus(start={1: DEG(80)}, drop_reads=True)
    loop, bus, _ = make_loop([quat_from_pan_tilt(DEG(80), 0.0)] * 40, bus=bus)
    with pytest.raises(RigError, match="present position"):
        loop.start()
    assert not any(c[0] == "write_goal_positions" for c in bus.calls)
    loop.close()
    assert not any(s.torque for s in bus.servos.values())


def test_ned_frd_samples_are_re_expressed_in_enu_before_pointing():
    from orientbridge.gimbal.kinematics import pan_tilt
    from orientbridge.protocols.base import Sample

    loop, _, _ = make_loop([])
    # NED identity: body forward = north, which is ENU +Y: pan +90
    q = loop.target_from_sample(Sample("vn", (1.0, 0.0, 0.0, 0.0), 0, frame="NED", body="FRD"))
    pan, tilt = pan_tilt(q)
    assert math.degrees(pan) == pytest.approx(90) and tilt == pytest.approx(0, abs=1e-12)


def test_mount_rotation_applies_before_the_controller():
    from orientbridge.gimbal.kinematics import pan_tilt
    from orientbridge.protocols.base import Sample

    s = math.sqrt(0.5)
    loop, _, _ = make_loop([], config=dataclasses.replace(make_config(), mount=(s, 0, 0, s)))
    q = loop.target_from_sample(Sample("x", (1.0, 0.0, 0.0, 0.0), 0))
    assert math.degrees(pan_tilt(q)[0]) == pytest.approx(90)


def test_a_failure_after_torque_on_still_releases_on_close():
    class NoWatchdogBus(FakeBus):
        def arm_watchdog(self, ids, timeout_s):
            raise RuntimeError("watchdog write failed")

    loop, bus, _ = make_loop([], bus=NoWatchdogBus())
    with pytest.raises(RuntimeError, match="watchdog"):
        loop.start()
    loop.close()
    assert not any(s.torque for s in bus.servos.values())


# --- a noisy bus: degrade, do not quit (issue 17) ---------------------------------------------


def _no_reply(operation, dxl_id=1):
    from dynamixel_sdk import COMM_RX_TIMEOUT

    from orientbridge.dynamixel.errors import CommunicationError

    return CommunicationError(operation, dxl_id, COMM_RX_TIMEOUT, 3)


def test_a_goal_write_that_fails_is_counted_and_the_next_cycle_goes_on():
    class FlakyWrites(FakeBus):
        writes = 0

        def write_goal_positions(self, goals):
            self.writes += 1
            if self.writes % 3 == 0:
                raise _no_reply("write goal positions", None)
            super().write_goal_positions(goals)

    target = quat_from_pan_tilt(DEG(20), 0.0)
    loop, bus, _ = make_loop([target] * 60, bus=FlakyWrites())
    report = loop.run(duration=0.6)
    assert report.cycles >= 59 and report.missed_writes == report.cycles // 3
    assert math.degrees(bus.servos[1].goal) == pytest.approx(20, abs=0.01)


def test_a_servo_silent_longer_than_servo_timeout_ends_the_loop():
    class SilentTilt(FakeBus):
        silent = False

        def read_present_positions(self, ids):
            present = super().read_present_positions(ids)
            return {i: v for i, v in present.items() if not (self.silent and i == 2)}

    loop, bus, clock = make_loop([], bus=SilentTilt(), config=make_config(servo_timeout=0.3))
    loop.start()
    bus.silent = True
    t0 = clock.t
    with pytest.raises(FollowError, match=r"tilt servo ID 2 has answered no read.*servo_timeout_s"):
        while True:
            loop.cycle([])
            clock.t += 0.02
    assert 0.3 < clock.t - t0 <= 0.3 + 0.05  # not before, and at the first cycle after
    assert loop.report.cycles > 10  # every cycle until then went on
    loop.close()
    assert not any(s.torque for s in bus.servos.values())


def test_housekeeping_that_fails_on_the_bus_is_tried_again_on_a_later_cycle():
    class FlakyWatchdog(FakeBus):
        failures = 2

        def arm_watchdog(self, ids, timeout_s):
            if timeout_s and self.failures:
                self.failures -= 1
                raise _no_reply("arm bus watchdog")
            super().arm_watchdog(ids, timeout_s)

    loop, bus, _ = make_loop([])
    loop.rig.bus = bus = FlakyWatchdog()
    loop.start()
    for _ in range(3):
        assert all(s.watchdog == 0.0 for s in bus.servos.values())
        loop.cycle([])
    assert all(s.watchdog == pytest.approx(0.1) for s in bus.servos.values())
    assert loop.report.housekeeping_retries == 2


def test_when_the_samples_stop_the_prediction_stops_short_of_a_run_away():
    """A target panning at 60 deg/s, then no sample for 0.4 s (below the stall timeout): the
    prediction runs on 0.1 s past the last sample, then slows down to rest as pan can (720
    deg/s^2: 2.5 deg more), so the gimbal stops there instead of running on at the last rate,
    and does not come back either."""
    rate = DEG(60)
    quats = [quat_from_pan_tilt(rate * 0.01 * (k + 1), 0.0) for k in range(100)] + [None] * 40
    loop, _, _ = make_loop(quats)
    goals = []
    loop.run(duration=1.4, on_cycle=lambda status: goals.append(status.goal.pan))
    loop.close()
    last_sample = rate * 1.0
    braking = rate**2 / (2 * GimbalConfig().pan.max_accel)
    assert max(goals) <= last_sample + rate * 0.1 + braking + DEG(0.5)
    assert goals[-1] == pytest.approx(max(goals), abs=DEG(0.05))  # at rest, not swinging back


def test_a_loop_that_fell_behind_aims_at_the_newest_sample_not_at_the_backlog():
    """A reader with samples already waiting on its port (a loaded host left them there) is
    read until the port is empty: one cycle takes them all and aims at the newest."""
    from orientbridge.protocols.base import Sample

    class Backlog:
        def __init__(self, quats, clock):
            self.queue = [Sample("fake", q, k) for k, q in enumerate(quats)]
            self.port, self.clock = self, clock

        @property
        def in_waiting(self):
            return len(self.queue)

        def read(self, timeout):
            if not self.queue:
                self.clock.t += timeout
                return []
            return [self.queue.pop(0)]

    old, new = quat_from_pan_tilt(DEG(-40), 0.0), quat_from_pan_tilt(DEG(40), 0.0)
    loop, bus, clock = make_loop([])
    loop.reader = Backlog([old] * 49 + [new], clock)
    loop.run(duration=0.5)
    assert loop.report.samples == 50 and loop.report.cycles < 50
    assert math.degrees(bus.servos[1].goal) == pytest.approx(40, abs=0.01)


def test_a_long_follow_keeps_no_memory_per_cycle():
    """Issue 17: a day at 200 Hz is 17 million cycles. The memory the library holds (traced
    allocations made in orientbridge's own code) is the same after 2,500 cycles as after 500:
    the summary's statistics are histograms of fixed size, the events a bounded queue. (One
    float kept per cycle, the old summary's way, would be some 60 kB more here.)"""
    import gc
    import os
    import tracemalloc

    import orientbridge
    from orientbridge.protocols.base import Sample

    library = tracemalloc.Filter(True, os.path.join(os.path.dirname(orientbridge.__file__), "*"))
    loop, bus, clock = make_loop([])
    loop.start()

    def run(cycles):
        for _ in range(cycles):
            clock.t += 0.005
            q = quat_from_pan_tilt(DEG(60.0 * math.sin(clock.t)), DEG(10.0 * math.cos(clock.t)))
            loop.cycle([Sample("fake", tuple(q), int(clock.t * 1e9))])
        bus.calls.clear()  # the fake bus's own call log, not the library's

    def held():
        gc.collect()  # a cycle's short-lived reference cycles are garbage, not kept memory
        snapshot = tracemalloc.take_snapshot().filter_traces([library])
        return sum(stat.size for stat in snapshot.statistics("filename"))

    tracemalloc.start()
    try:
        run(500)
        before = held()
        run(2000)
        after = held()
    finally:
        tracemalloc.stop()
        loop.close()
    assert loop.report.cycles == 2500 and loop.report.measured > 2000
    assert after - before < 8 * 1024, f"{before} -> {after} bytes"
