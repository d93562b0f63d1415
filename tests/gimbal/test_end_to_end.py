"""The gimbal on the real code path: DynamixelBus on dynamixel-sdk -> dxlsim:// simulated
servos, IMU samples from imusim:// through SampleReader, and the CLI commands in-process."""

import itertools
import math
import os
import signal
import threading
import time
import uuid
from urllib.parse import urlparse

import pytest

import orientbridge.ports  # noqa: F401  (registers the URL handlers)
from orientbridge.cli import main
from orientbridge.dxlsim import registry
from orientbridge.dxlsim.faults import FaultConfig
from orientbridge.dynamixel.bus import DynamixelBus
from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.follow import FollowError, FollowLoop
from orientbridge.gimbal.rig import GimbalRig
from orientbridge.gimbal.simrun import VirtualImu
from orientbridge.streaming import SampleReader

IMU = "imusim://xsens?motion=sweep&rate=200"


def sim_url(**options):
    name = f"gimbal-{uuid.uuid4().hex[:8]}"
    query = "&".join(f"{k}={v}" for k, v in {"ids": "1,2", **options}.items())
    return name, f"dxlsim://{name}?{query}"


def torques(name):
    bus = registry.get_bus(name)
    return [bus.servo(i).torque_enabled for i in (1, 2)]


def VirtualClockImu(sim_bus, rate=200.0, **motion):
    """The simulated IMU of ``imusim://`` (xsens frames) on the servo simulator's virtual
    clock (`orientbridge.gimbal.simrun.VirtualImu`): nothing depends on the host's speed."""
    return VirtualImu(sim_bus, "xsens", rate, **motion)


def run_follow(
    url, duration, recover=False, imu=IMU, virtual_imu=None, before_close=None, cycles=None
):
    """Follow for ``duration`` seconds (or until ``cycles`` cycles, if given, ran first)."""
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    if virtual_imu is None:
        reader, clock = SampleReader(imu, "xsens"), time.monotonic
    else:
        sim = registry.get_bus(urlparse(url).netloc)
        reader, clock = VirtualClockImu(sim, **virtual_imu), sim.clock.now
    loop = FollowLoop(reader, GimbalRig(bus, config), config, recover=recover, clock=clock)
    with loop.reader:
        try:
            done = None if cycles is None else (lambda: loop.report.cycles >= cycles)
            report = loop.run(duration=duration, should_stop=done)
        finally:
            if before_close is not None:
                before_close()
            loop.close()
            bus.close()
    return report, bus


def test_follow_tracks_through_the_real_sdk_and_releases_torque():
    # On the virtual clock: how closely the servos track depends on how often the loop runs per
    # second of motion, which on the real clock is a measure of the machine's load, not of the
    # controller. The same 1 s of 200 Hz sweep, the real SDK, parser and simulator otherwise.
    name, url = sim_url(clock="virtual")
    report, bus = run_follow(url, 1.0, virtual_imu=dict(motion="sweep", period=12))
    assert report.samples > 150 and report.cycles >= report.samples * 0.9
    assert report.error_percentiles()[50] < 8.0, (
        report.error_percentiles(),
        report.summary_lines(),
    )
    assert bus.stats.timeouts == 0 and bus.stats.failures == 0
    sim = registry.get_bus(name)
    for i in (1, 2):
        goal = sim.servo(i).goal_raw
        assert 0 <= goal <= 4095
    assert torques(name) == [False, False]


def test_fault_injection_loop_goes_on_with_bounded_retries():
    # On the virtual clock; simulated time still follows real time while the SDK waits out a
    # dropped reply, so on a loaded machine those waits eat simulated seconds: the run is
    # bounded on cycles (within a generous simulated time), not on seconds.
    name, url = sim_url(drop=0.1, corrupt=0.1, seed=3, clock="virtual")

    def heal_the_bus():
        # The loop is what is under test here. Torque off on a bus that loses 20% of replies
        # fails after bounded retries (as it must) about once in a hundred runs, so how many
        # transactions came before would decide the outcome: release on a clean bus.
        registry.get_bus(name).faults.config = FaultConfig()

    report, bus = run_follow(
        url, 30.0, virtual_imu=dict(motion="sweep"), before_close=heal_the_bus, cycles=60
    )
    stats = bus.stats
    assert report.cycles >= 60
    assert stats.timeouts > 0 and stats.crc_errors > 0
    # retries are bounded: at most bus.retries per operation that expects a reply
    assert 0 < stats.retries <= bus.retries * (stats.tx - stats.sync_writes)
    assert stats.failures <= report.read_misses + 1
    assert report.read_misses == 0 or report.read_misses < report.cycles * 0.1
    assert report.measured >= report.cycles - report.read_misses
    assert torques(name) == [False, False]


# the overload tests run on the virtual clock: on the real one, whether the fault is found and
# recovered within the run's duration depends on the machine's load


def test_overload_without_recover_stops_and_releases():
    name, url = sim_url(overload=2, overload_after=0.3, clock="virtual")
    with pytest.raises(FollowError, match=r"overload.*--recover"):
        run_follow(url, 2.0, virtual_imu=dict(motion="sweep"))
    assert torques(name) == [False, False]


def test_overload_with_recover_reboots_restores_and_goes_on():
    name, url = sim_url(overload=2, overload_after=0.3, clock="virtual")
    report, bus = run_follow(url, 1.0, recover=True, virtual_imu=dict(motion="sweep"))
    assert report.recoveries == 1 and bus.stats.reboots == 1
    assert report.hardware_errors >= 1
    assert any("rebooted" in e for e in report.events)
    sim = registry.get_bus(name)
    assert sim.servo(2).hardware_error == 0
    assert torques(name) == [False, False]


def test_recover_gives_up_on_a_fault_that_keeps_coming_back():
    """A jammed axis overloads again as soon as it is powered: --recover must not reboot it
    and drive it into the jam forever; after a few recoveries it stops with a clear error."""
    name, url = sim_url(clock="virtual", boot_ms=10)
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    sim = registry.get_bus(name)
    imu = VirtualClockImu(sim, motion="sweep")
    loop = FollowLoop(imu, GimbalRig(bus, config), config, recover=True, clock=sim.clock.now)

    def jam(status):
        servo = sim.servo(2)
        if servo.torque_enabled and not servo.hardware_error:
            servo.inject_hardware_error()

    try:
        with pytest.raises(FollowError, match=r"ID 2 .*again.*remove the cause"):
            loop.run(duration=30.0, on_cycle=jam)
    finally:
        loop.close()
        bus.close()
    assert 1 <= loop.report.recoveries <= 5
    assert torques(name) == [False, False]


def signal_once_following(name, sig):
    """Send ``sig`` to this process once both simulated servos have torque on (so the
    command is inside its loop, with its handlers installed), after 0.2 s more of following."""
    done = threading.Event()

    def watch():
        while not done.wait(0.01):
            bus = registry.lookup(name)
            if bus is not None and all(bus.servo(i).torque_enabled for i in (1, 2)):
                if not done.wait(0.2):  # the command may have ended on its own meanwhile
                    os.kill(os.getpid(), sig)
                return

    threading.Thread(target=watch, daemon=True).start()
    return done


# 128 + the signal's number, as a shell reports a process the signal ended
SIGNALS = [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)]


@pytest.mark.parametrize("sig, status", SIGNALS)
def test_follow_cli_torque_off_after_signal(sig, status, capsys):
    name, url = sim_url()
    done = signal_once_following(name, sig)
    try:
        rc = main(["follow", "--imu-port", IMU, "--protocol", "xsens", "--servo-port", url])
    finally:
        done.set()
    assert rc == status
    assert torques(name) == [False, False]
    assert "summary" in capsys.readouterr().out


@pytest.mark.parametrize("sig, status", SIGNALS)
def test_a_second_signal_during_the_torque_off_does_not_stop_it(monkeypatch, sig, status, capsys):
    """Ctrl-C pressed again (or SIGTERM) while follow is switching the torque off: the
    release still reaches both servos (the signal used to abort it, leaving torque on)."""
    original = DynamixelBus.set_torque

    def set_torque_interrupted(self, ids, enabled):
        if not enabled and self.servo(1).torque:
            signal.raise_signal(sig)  # arrives while the release is going out
        return original(self, ids, enabled)

    monkeypatch.setattr(DynamixelBus, "set_torque", set_torque_interrupted)
    name, url = sim_url()
    follow = ["follow", "--imu-port", IMU, "--protocol", "xsens", "--servo-port", url]
    rc = main([*follow, "--duration", "0.2", "--quiet"])
    assert torques(name) == [False, False]
    assert rc == status
    assert "summary" in capsys.readouterr().out


def test_follow_cli_keep_torque(capsys):
    name, url = sim_url()
    follow = ["follow", "--imu-port", IMU, "--protocol", "xsens", "--servo-port", url]
    rc = main([*follow, "--duration", "0.5", "--keep-torque", "--quiet"])
    assert rc == 0
    assert torques(name) == [True, True]


def test_follow_cli_imu_gone_ends_cleanly_with_torque_off(capsys):
    name, url = sim_url()
    imu = IMU + "&duration=0.4&eof=gone"
    rc = main(["follow", "--imu-port", imu, "--protocol", "xsens", "--servo-port", url])
    assert rc == 4
    assert torques(name) == [False, False]
    assert "IMU port gone" in capsys.readouterr().err


def test_an_interrupted_goto_brakes_instead_of_swinging_back():
    """Ctrl-C at full speed: the pan servo must stop ahead, braking at its acceleration limit,
    not be sent back to where it was when the key was pressed (it overshot that by v^2 / 2a,
    about 20 degrees, and swung back). What `goto` does on Ctrl-C: the move, then the hold."""
    from orientbridge.cli.goto import _hold_here
    from orientbridge.gimbal.goto import goto
    from orientbridge.gimbal.kinematics import look_at_quat

    name, url = sim_url(clock="virtual")
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    sim = registry.get_bus(name)
    rig = GimbalRig(bus, config)
    trace = []

    def sleep(dt):  # goto's pause between cycles, on the simulated clock; Ctrl-C at 60 deg
        sim.advance(dt)
        if sim.servo(1).position_rad > math.radians(60):
            raise KeyboardInterrupt

    try:
        with pytest.raises(KeyboardInterrupt):
            goto(rig, config, look_at_quat((-1, 0.1, 0)), clock=sim.clock.now, sleep=sleep)
        assert _hold_here(rig, 130) == 130
        for _ in range(100):  # the next second, every 10 ms
            sim.advance(0.01)
            trace.append(sim.servo(1).position_rad)
    finally:
        bus.close()
    assert all(b >= a - 1e-6 for a, b in itertools.pairwise(trace)), "pan swung back"
    assert trace[-1] == pytest.approx(max(trace), abs=1e-6)
    # it stops within its braking distance (180 deg/s, 720 deg/s^2: 22.5 deg) plus the lead
    assert math.degrees(trace[-1]) < 60 + 22.5 + 5


def test_goto_cli_waits_prints_and_holds(capsys):
    name, url = sim_url()
    rc = main(["goto", "--servo-port", url, "--euler", "ZYX:60,-30,20", "--degrees", "--wait"])
    out = capsys.readouterr().out
    assert rc == 0
    values = {line.split()[0]: float(line.split()[-2]) for line in out.splitlines()[:4]}
    # within the 1 degree pointing tolerance (pan error is larger by 1 / cos(tilt))
    assert values["pan"] == pytest.approx(60, abs=1.0 / math.cos(math.radians(30)))
    assert values["tilt"] == pytest.approx(30, abs=1.0)
    assert values["pointing"] <= 1.0
    assert values["residual"] == pytest.approx(20, abs=0.01)
    assert torques(name) == [True, True]
    sim = registry.get_bus(name)
    assert sim.servo(1).goal_raw == round(2048 + 60 * 4096 / 360)


def test_goto_cli_home_from_elsewhere_arrives(capsys):
    """Back to the home position (pan 0, tilt 0) from a few degrees away: --wait succeeds
    (the last braking steps used to stall a hair short of 0, so it timed out at home)."""
    name, url = sim_url(pos="1:2148,2:1948")
    rc = main(["goto", "--servo-port", url, "--quat", "1,0,0,0", "--wait", "--timeout", "5"])
    assert rc == 0, capsys.readouterr().err
    sim = registry.get_bus(name)
    assert [sim.servo(i).goal_raw for i in (1, 2)] == [2048, 2048]


def test_a_second_goto_keeps_the_holding_gimbal_powered(monkeypatch, capsys):
    """goto leaves the gimbal holding; the next goto must not switch the torque off to set up
    (a camera on the tilt axis would drop while the set-up is on the bus) when the servos'
    settings are already the ones it writes."""
    from orientbridge.dxlsim.bus import SimBus

    name, url = sim_url()
    assert main(["goto", "--servo-port", url, "--look-at", "1,0.2,0.1", "--wait"]) == 0
    sim = registry.get_bus(name)
    seen = []
    original = SimBus.write

    def write(self, data):
        result = original(self, data)
        if self is sim:
            seen.append([sim.servo(i).torque_enabled for i in (1, 2)])
        return result

    monkeypatch.setattr(SimBus, "write", write)
    assert main(["goto", "--servo-port", url, "--look-at", "1,-0.2,0", "--wait"]) == 0
    assert seen and all(torques == [True, True] for torques in seen)
    assert sim.servo(1).goal_raw == round(2048 - math.degrees(math.atan(0.2)) * 4096 / 360)
    capsys.readouterr()


def test_goto_refuses_a_servo_with_a_latched_hardware_error(capsys):
    """An overloaded servo keeps its torque off and ignores goals until rebooted: goto says so
    (it used to print "goal sent; the servos finish the move" while tilt stayed limp)."""
    name, url = sim_url()
    assert main(["goto", "--servo-port", url, "--look-at", "1,0.3,0"]) == 0
    registry.get_bus(name).servo(2).inject_hardware_error()
    capsys.readouterr()
    assert main(["goto", "--servo-port", url, "--look-at", "1,-0.3,0.3"]) == 3
    captured = capsys.readouterr()
    assert "servo ID 2" in captured.err and "overload" in captured.err
    assert "finish the move" not in captured.out
    assert torques(name) == [False, False]


def test_goto_into_the_lock_band_says_why_it_cannot_arrive(capsys):
    """87 degrees up towards +Y: within the 5 degree lock margin pan holds at 0, so the error
    stays near 3 degrees; "raise --timeout" would never help, the lock margin would."""
    _, url = sim_url()
    goto = ["goto", "--servo-port", url, "--look-at", "0,0.05,1", "--wait", "--timeout", "1"]
    assert main(goto) == 1
    err = capsys.readouterr().err
    assert "lock_margin_deg" in err and "raise --timeout" not in err


def test_goto_cli_release_and_timeout(capsys):
    name, url = sim_url()
    goto = ["goto", "--servo-port", url, "--look-at", "-1,0,0", "--wait"]
    rc = main([*goto, "--timeout", "0.2", "--release"])
    assert rc == 1
    assert "not within" in capsys.readouterr().err
    assert torques(name) == [False, False]


def test_goto_cli_without_wait_says_when_the_timeout_cut_the_move_short(tmp_path, capsys):
    """A slow pan (20 deg/s) needs 9 s for 180 deg: stopped by --timeout, goto must not report
    "goal sent; the servos finish the move" (they stay where the stream stopped)."""
    config = tmp_path / "slow.toml"
    config.write_text("[pan]\nmax_speed_deg_s = 20\n")
    name, url = sim_url()
    goto = ["goto", "--servo-port", url, "--config", str(config), "--look-at", "-1,0.1,0"]
    rc = main([*goto, "--timeout", "0.3"])
    captured = capsys.readouterr()
    assert rc == 1
    assert "servos finish the move" not in captured.out
    assert "raise --timeout" in captured.err
    assert torques(name) == [True, True]  # it holds where the move stopped


def test_demo_runs_end_to_end(capsys):
    rc = main(["demo", "--duration", "2.6"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "gimbal lock" in out
    summary = out[out.index("summary") :]
    for field in ("samples", "cycles", "tracking error", "lock events    1", "limit clamps"):
        assert field in summary
    sim = registry.get_bus("dxlsim://?ids=1,2&model=XM430-W350")
    assert [sim.servo(i).torque_enabled for i in (1, 2)] == [False, False]


def test_demo_stabilize_on_three_axes_holds_the_world_and_says_the_targets(capsys):
    rc = main(["demo", "--mode", "stabilize", "--rig", "3axis", "--duration", "1.5", "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "roll ID 3" in out and "a boat's deck" in out
    summary = out[out.index("summary") :]
    for field in ("world pointing error p50", "world orientation error p50", "lower bound    p50"):
        assert field in summary
    assert "targets        world pointing error: p95 <= 1.0 deg" in summary
    sim = registry.get_bus("dxlsim://?ids=1,2,3&model=XM430-W350")
    assert [sim.servo(i).torque_enabled for i in (1, 2, 3)] == [False, False, False]


def test_follow_stabilize_holds_a_direction_while_the_base_moves(capsys):
    name, url = sim_url()
    imu = "imusim://xsens?motion=boat&rate=100"
    follow = ["follow", "--imu-port", imu, "--protocol", "xsens", "--servo-port", url]
    rc = main([*follow, "--mode", "stabilize", "--look-at", "1,0,0.2", "--duration", "1.0"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "world pointing error p50" in out
    assert torques(name) == [False, False]


def test_goto_cli_on_a_three_axis_rig_reaches_the_whole_orientation(tmp_path, capsys):
    config = tmp_path / "rig.toml"
    config.write_text("[roll]\n")
    name, url = sim_url(ids="1,2,3")
    goto = ["goto", "--servo-port", url, "--config", str(config), "--wait"]
    rc = main([*goto, "--euler", "ZYX:60,-30,20", "--degrees"])
    out = capsys.readouterr().out
    assert rc == 0, out
    values = {line.split()[0]: float(line.split()[-2]) for line in out.splitlines()[:5]}
    assert values["roll"] == pytest.approx(20, abs=1.0)
    assert values["orientation"] <= 1.0
    assert values["residual"] == pytest.approx(0, abs=1.0)
    sim = registry.get_bus(name)
    assert [sim.servo(i).torque_enabled for i in (1, 2, 3)] == [True, True, True]


def test_goto_cli_names_the_missing_roll_servo(tmp_path, capsys):
    config = tmp_path / "rig.toml"
    config.write_text("[roll]\n")  # roll ID 3 by default, and the bus has only 1 and 2
    rc = main(["goto", "--servo-port", sim_url()[1], "--config", str(config), "--quat", "1,0,0,0"])
    err = capsys.readouterr().err
    assert rc == 3
    assert "roll servo ID 3" in err and "set [roll] id in the gimbal file" in err


def test_bus_watchdog_stops_the_servos_when_the_host_goes_silent():
    name, url = sim_url(clock="virtual")
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    loop = FollowLoop(None, GimbalRig(bus, config), config)
    loop.start()
    sim = registry.get_bus(name)
    for _ in range(5):
        loop.cycle([])
        sim.advance(0.02)
    assert not sim.servo(1).watchdog_tripped
    sim.advance(0.5)  # the host died: nothing reaches the bus for 500 ms
    assert sim.servo(1).watchdog_tripped and sim.servo(2).watchdog_tripped
    loop.close()
    bus.close()


class SlowFirstRead:
    """A sample source whose first read takes ``pause`` s of simulated time (a Zenoh session's
    first samples, lazy imports), then reads ``reader``."""

    def __init__(self, reader, sim, pause):
        self.reader, self.sim, self.pause = reader, sim, pause

    def read(self, timeout):
        if self.pause:
            self.sim.advance(self.pause)
            self.pause = 0.0
        return self.reader.read(timeout)


def test_a_slow_start_of_the_source_does_not_trip_the_watchdog_armed_by_the_loop():
    """Issue 9.8: what runs between torque on and the loop (here a 300 ms first read on the
    virtual clock) is not a host pause; the watchdog is armed by the first cycle and then
    watches: a later 300 ms silence trips it."""
    name, url = sim_url(clock="virtual")
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    sim = registry.get_bus(name)
    reader = SlowFirstRead(VirtualClockImu(sim, motion="sweep"), sim, 0.3)
    loop = FollowLoop(reader, GimbalRig(bus, config), config, clock=sim.clock.now)
    try:
        loop.start()
        assert [sim.servo(i).get("bus_watchdog") for i in (1, 2)] == [0, 0]
        report = loop.run(duration=0.5)
        assert report.watchdog_trips == 0 and report.cycles > 10
        assert [sim.servo(i).watchdog_tripped for i in (1, 2)] == [False, False]
        assert [sim.servo(i).get("bus_watchdog") for i in (1, 2)] == [5, 5]  # 100 ms
        sim.advance(0.3)  # now a real host pause: the armed watchdog stops the servos
        assert [sim.servo(i).watchdog_tripped for i in (1, 2)] == [True, True]
    finally:
        loop.close()
        bus.close()


class ExplodingReader:
    """A sample source that fails mid-run with a plain bug-like exception."""

    def __init__(self, reader, after):
        self.reader, self.after = reader, after

    def read(self, timeout):
        self.after -= 1
        if self.after < 0:
            raise ZeroDivisionError("a bug in the middle of the loop")
        return self.reader.read(timeout)


def test_torque_off_after_an_unexpected_exception():
    name, url = sim_url()
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    with SampleReader(IMU, "xsens") as reader:
        loop = FollowLoop(ExplodingReader(reader, 40), GimbalRig(bus, config), config)
        with pytest.raises(ZeroDivisionError):
            try:
                loop.run(duration=5.0)
            finally:
                loop.close()
    assert torques(name) == [False, False]
    bus.close()


def test_goto_protocol_1_ax12_uses_the_models_own_centre_and_resolution(tmp_path, capsys):
    config = tmp_path / "ax.toml"
    config.write_text("[bus]\nprotocol = 1.0\n")
    name, url = sim_url(model="AX-12A")
    rc = main(["goto", "--servo-port", url, "--config", str(config), "--look-at", "1,1,0"])
    assert rc == 0
    # AX-12A: centre 512, 1024 counts per 300 degrees; pan limits narrowed to its +-150
    assert registry.get_bus(name).servo(1).goal_raw == round(512 + 45 * 1024 / 300)
    assert "narrowed" in capsys.readouterr().err


def test_goto_and_follow_pass_on_the_latency_timer_warning(monkeypatch, capsys):
    from orientbridge.dynamixel import latency

    seen = []

    def fake_warning(port, sysfs_root=None):
        seen.append(port)
        return f"{port}: USB latency timer is 16 ms"

    monkeypatch.setattr(latency, "latency_warning", fake_warning)
    _, url = sim_url()
    assert main(["goto", "--servo-port", url, "--look-at", "1,0,0"]) == 0
    follow = ["follow", "--imu-port", IMU, "--protocol", "xsens", "--servo-port", url]
    assert main([*follow, "--duration", "0.2", "--quiet"]) == 0
    assert seen == [url, url]
    assert capsys.readouterr().err.count("latency timer is 16 ms") == 2


def test_a_host_pause_longer_than_the_watchdog_is_found_and_rearmed():
    """A 250 ms stall of the host trips the 100 ms bus watchdog; the loop re-arms it and the
    servos take goals again, instead of silently ignoring every sync write. On the virtual
    clock: on the real one, any later hiccup of a loaded machine over 100 ms trips it again."""
    name, url = sim_url(clock="virtual")
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=1).open()
    sim = registry.get_bus(name)
    imu = VirtualClockImu(sim, motion="sweep")
    loop = FollowLoop(imu, GimbalRig(bus, config), config, clock=sim.clock.now)
    paused = []

    def pause_once(status):
        if status.t - loop._t0 > 0.2 and not paused:
            paused.append(status.t)
            sim.advance(0.25)  # the host freezes: nothing reaches the bus for 250 ms

    with loop.reader:
        try:
            report = loop.run(duration=1.0, on_cycle=pause_once)
            sim = registry.get_bus(name)
            tripped_now = [sim.servo(i).watchdog_tripped for i in (1, 2)]
            goals_taken = [sim.servo(i).goal_raw for i in (1, 2)]
        finally:
            loop.close()
            bus.close()
    assert paused and report.watchdog_trips >= 1
    assert any("watchdog tripped" in e for e in report.events)
    assert tripped_now == [False, False]
    assert goals_taken == [bus.servo(i).goal_raw for i in (1, 2)]


def test_roll_limits_the_servo_cannot_reach_are_refused_before_any_move(tmp_path, capsys):
    config = tmp_path / "rig.toml"
    # the joint's -10..10 deg sit at servo angles 290..310: outside what an XM430 reaches
    config.write_text("[roll]\nmin_deg = -10\nmax_deg = 10\ncentre_offset_deg = 300\n")
    name, url = sim_url(ids="1,2,3")
    rc = main(["goto", "--servo-port", url, "--config", str(config), "--quat", "1,0,0,0"])
    err = capsys.readouterr().err
    assert rc == 3
    assert "roll joint limits map to servo angles outside what XM430-W350 reaches" in err
    assert "fix [roll] min_deg/max_deg or centre_offset_deg" in err
    sim = registry.get_bus(name)
    assert not any(sim.servo(i).torque_enabled for i in (1, 2, 3))


def test_follow_summary_says_what_the_bus_refused_and_why(capsys):
    """A fifth of the replies 25 ms late: the loop goes on, and the summary counts the packets
    refused as replies to no request waiting, by reason, and the unconfirmed fault reports."""
    import re

    name, url = sim_url(late=0.2, late_ms=25, seed=7)
    follow = ["follow", "--imu-port", IMU, "--protocol", "xsens", "--servo-port", url]
    rc = main([*follow, "--duration", "1.5", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "hardware error" not in err
    line = next(x for x in out.splitlines() if x.strip().startswith("bus refused"))
    found = re.search(
        r"bus refused\s+(\d+) replies to no request waiting \((\d+) late, (\d+) wrong length, "
        r"(\d+) other ID\), (\d+) unconfirmed fault reports",
        line,
    )
    assert found, line
    total, late, wrong, other, _ = map(int, found.groups())
    assert total == late + wrong + other and late > 0
    assert torques(name) == [False, False]
