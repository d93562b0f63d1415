"""Profile motion timing (e-Manual formulas), position limits, and the bus watchdog."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from orientbridge.dxlsim.motion import ShaftMotion
from orientbridge.dynamixel.packets import Instruction as I
from orientbridge.dynamixel.packets import StatusError as E
from tests.dxlsim.helpers import ask, make_bus, read, write

TORQUE, GOAL, PRESENT, WATCHDOG = 64, 116, 132, 98
PROFILE_ACC, PROFILE_VEL, PRESENT_VEL, MOVING = 108, 112, 128, 122


def arrival_time(bus, dxl_id, goal, dt=0.001, limit=5.0):
    """Advance in ``dt`` steps until the servo rests on ``goal``; returns the elapsed time."""
    servo, elapsed = bus.servos[dxl_id], 0.0
    while elapsed < limit:
        bus.advance(dt)
        elapsed += dt
        if servo.motion.at_rest and servo.position_raw == goal:
            return elapsed
    raise AssertionError(f"servo {dxl_id} did not reach {goal} in {limit} s")


def start_move(bus, goal, pv, pa, drive_mode=0):
    assert write(bus, 1, 10, drive_mode, 1).error == 0
    assert write(bus, 1, PROFILE_VEL, pv, 4).error == 0
    assert write(bus, 1, PROFILE_ACC, pa, 4).error == 0
    assert write(bus, 1, TORQUE, 1, 1).error == 0
    assert write(bus, 1, GOAL, goal, 4).error == 0


def test_velocity_based_trapezoid_matches_the_emanual_formulas():
    # e-Manual: t1 = 64 ms * PV / PA (acceleration), t2 = 64 ms * distance / PV, end at t1 + t2
    bus = make_bus((1,))
    pv, pa, distance = 100, 10, 2000
    start_move(bus, 2048 + distance, pv, pa)
    t1, t2 = 0.064 * pv / pa, 0.064 * distance / pv
    bus.advance(t1 + 0.05)
    assert read(bus, 1, PRESENT_VEL, 4) == (0, pv)  # cruising at Profile Velocity
    assert read(bus, 1, MOVING, 1) == (0, 1)
    assert abs((t1 + 0.05) + arrival_time(bus, 1, 2048 + distance) - (t1 + t2)) < 0.005
    assert read(bus, 1, MOVING, 1) == (0, 0)


def test_short_move_is_a_triangle():
    bus = make_bus((1,))
    start_move(bus, 2248, 100, 10)
    accel = 10 * 214.577 * 4096 / 3600  # counts/s^2
    assert abs(arrival_time(bus, 1, 2248) - 2 * math.sqrt(200 / accel)) < 0.005


def test_time_based_profile_takes_profile_velocity_milliseconds():
    bus = make_bus((1,))
    start_move(bus, 3048, 800, 200, drive_mode=0x04)
    assert abs(arrival_time(bus, 1, 3048) - 0.8) < 0.005


def test_profile_velocity_zero_moves_at_the_velocity_limit():
    bus = make_bus((1,))
    start_move(bus, 3072, 0, 0)
    speed = 200 * 0.229 * 4096 / 60  # XM430-W350 Velocity Limit 200 (e-Manual), counts/s
    assert abs(arrival_time(bus, 1, 3072, dt=0.0005) - 1024 / speed) < 0.002


@settings(max_examples=40, deadline=None)
@given(
    low=st.integers(0, 2000),
    span=st.integers(10, 2095),
    start=st.floats(0, 1),
    goals=st.lists(st.tuples(st.floats(0, 1), st.floats(0.001, 0.3)), min_size=1, max_size=5),
    v_max=st.floats(50, 20000),
    accel=st.one_of(st.just(math.inf), st.floats(100, 1e6)),
)
def test_shaft_stays_within_limits_and_settles(low, span, start, goals, v_max, accel):
    high = low + span
    shaft = ShaftMotion(low + start * span, v_max=v_max, accel=accel, low=low, high=high)
    for fraction, dt in goals:
        shaft.goal = low + fraction * span
        shaft.run(dt)
        assert low <= shaft.position <= high
        assert abs(shaft.velocity) <= v_max + 1e-6
    shaft.run(span / v_max + 2 * v_max / accel + 1.0)
    assert shaft.position == shaft.goal and shaft.velocity == 0


def test_watchdog_trips_stops_motion_and_needs_a_zero_write():
    bus = make_bus((1, 2))
    servo = bus.servos[1]
    start_move(bus, 4000, 10, 0)  # slow: 156 counts/s
    assert write(bus, 1, WATCHDOG, 5, 1).error == 0  # 5 x 20 ms
    for _ in range(5):  # traffic to *any* ID keeps it fed
        bus.advance(0.08)
        assert ask(bus, 2, I.PING) is not None
    assert not servo.watchdog_tripped
    bus.advance(0.3)  # silence for 300 ms: trips at 100 ms
    where = servo.position_raw
    bus.advance(0.5)
    assert servo.watchdog_tripped and servo.position_raw == where  # stopped
    speed = 10 * 0.229 * 4096 / 60
    assert abs(where - (2048 + speed * (5 * 0.08 + 0.1))) < 2
    assert read(bus, 1, WATCHDOG, 1) == (0, 0xFF)  # reads back -1
    assert write(bus, 1, GOAL, 3000, 4).error == E.DATA_RANGE
    assert write(bus, 1, WATCHDOG, 5, 1).error == E.DATA_RANGE  # clear with 0 first
    assert servo.torque_enabled  # torque stays on
    assert write(bus, 1, WATCHDOG, 0, 1).error == 0
    assert write(bus, 1, WATCHDOG, 5, 1).error == 0  # re-arm
    assert write(bus, 1, GOAL, 3000, 4).error == 0
    bus.advance(0.05)
    assert servo.position_raw > where


def test_watchdog_sleeps_while_torque_is_off():
    bus = make_bus((1,))
    assert write(bus, 1, WATCHDOG, 1, 1).error == 0
    bus.advance(1.0)
    assert read(bus, 1, WATCHDOG, 1) == (0, 1)
    assert write(bus, 1, TORQUE, 1, 1).error == 0
    bus.advance(0.1)
    assert read(bus, 1, WATCHDOG, 1) == (0, 0xFF)


def test_protocol_1_moving_speed_and_its_no_load_cap():
    bus = make_bus((1,), model="AX-12A")
    assert write(bus, 1, 24, 1, 1).error == 0
    assert write(bus, 1, 32, 100, 2).error == 0  # 100 x 0.111 rpm
    assert write(bus, 1, 30, 812, 2).error == 0  # 300 counts of 1228.8 per revolution
    expected = 300 / (100 * 0.111 * 1228.8 / 60)
    assert abs(arrival_time(bus, 1, 812) - expected) < 0.005
    assert write(bus, 1, 32, 0, 2).error == 0  # 0: full speed, 59 rpm no-load
    assert write(bus, 1, 30, 212, 2).error == 0
    assert abs(arrival_time(bus, 1, 212) - 600 / (59 * 1228.8 / 60)) < 0.005
