"""A short soak (issue 17): follow on a very noisy simulated bus rides through it.

Virtual time (the servos' and the IMU's clock) and bounds on counts: 1,000 cycles of follow at
200 Hz (about 5 s) with a tenth of all replies dropped, a tenth corrupted and a tenth 20 ms late
(the issue's rates were 2-3 %). The loop must not quit, must report no hardware error (none was
injected), and the bus's counters must add up. (A lost reply waits its timeout in real time, and
the virtual clock follows real time meanwhile, so the cycles per virtual second depend on the
host's load: nothing is asserted about them.)
"""

import uuid

from orientbridge.dxlsim import registry
from orientbridge.dynamixel.bus import DynamixelBus
from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.follow import FollowLoop
from orientbridge.gimbal.rig import GimbalRig
from orientbridge.gimbal.simrun import VirtualImu

FAULTS = "drop=0.1&corrupt=0.1&late=0.1&late_ms=20"
CYCLES = 1000
RATE = 200.0


def test_follow_rides_through_heavy_faults_without_a_false_hardware_error():
    name = f"soak-{uuid.uuid4().hex[:8]}"
    url = f"dxlsim://{name}?ids=1,2&{FAULTS}&seed=5&clock=virtual"
    config = GimbalConfig(port=url)
    bus = DynamixelBus(url, latency_ms=0.5).open()
    sim = registry.get_bus(name)
    bus.guard.clock = sim.clock.now  # lateness on the simulated wire's clock
    imu = VirtualImu(sim, "xsens", RATE, step_s=1.0 / RATE, motion="tumble", seed=4)
    loop = FollowLoop(imu, GimbalRig(bus, config), config, clock=sim.clock.now)
    try:
        # raises FollowError if the loop quits
        report = loop.run(duration=120.0, should_stop=lambda: loop.report.cycles >= CYCLES)
    finally:
        loop.close()
        bus.close()
        registry.clear()
    stats, injected = bus.stats, sim.faults.counters
    assert injected.dropped > 50 and injected.corrupted > 50 and injected.late > 50
    assert report.hardware_errors == 0 and report.recoveries == 0
    assert report.cycles == CYCLES
    assert report.measured >= 0.9 * report.cycles  # most cycles still measure their error
    # counters that add up: every reply asked for has exactly one outcome ...
    assert stats.unaccounted == 0
    assert stats.rx_ok + stats.timeouts + stats.crc_errors + stats.status_errors == stats.replies
    # ... the faults show up as failed attempts, the late replies as refused or held ones ...
    assert stats.timeouts + stats.crc_errors >= 0.5 * (injected.dropped + injected.corrupted)
    assert stats.stale_replies > 0
    # ... and what the loop skipped is what the bus could not do after its retries
    assert report.read_misses <= stats.read_misses
    assert report.missed_writes == 0  # a sync write never waits for a reply
    assert "hardware error" not in " ".join(report.events)
