"""The controller on a pan-tilt-roll, and the tracking of a moving target on any rig: limits,
the lock policy with roll, the over-the-top pass, lag-free tracking with a known rate, the
servo-profile lead."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from orientbridge.gimbal.config import AxisConfig, ControlConfig
from orientbridge.gimbal.controller import GimbalController
from orientbridge.gimbal.kinematics import (
    joints_from_quat,
    orientation_error,
    pointing_error,
    quat_from_joints,
)

SETTINGS = settings(max_examples=60, deadline=None)
DEG = math.radians

PAN = AxisConfig("pan", 1, max_speed=DEG(180), max_accel=DEG(720))
TILT = AxisConfig("tilt", 2, min_angle=DEG(-90), max_angle=DEG(90), max_speed=DEG(180))
ROLL = AxisConfig("roll", 3, max_speed=DEG(180), max_accel=DEG(720))

component = st.one_of(
    st.floats(-1, 1, allow_nan=False),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e300]),
)
any_quat = st.tuples(component, component, component, component)


@st.composite
def limits(draw, span):
    lo = draw(st.floats(-span, span - 10))
    hi = draw(st.floats(lo + 5, span))
    return DEG(lo), DEG(hi)


def controller(pan=PAN, tilt=TILT, roll=ROLL, control=None, start=(0.0, 0.0, 0.0)):
    return GimbalController(pan, tilt, control or ControlConfig(), start=start, roll=roll)


def joints(goal):
    return goal.pan, goal.tilt, goal.roll


@SETTINGS
@given(
    limits(360),
    limits(180),
    limits(360),
    st.booleans(),
    st.lists(st.tuples(any_quat, st.floats(0.0, 0.3)), min_size=1, max_size=50),
)
def test_goals_never_leave_the_limits_on_three_axes(pan_lim, tilt_lim, roll_lim, flip, steps):
    axes = [
        dataclasses.replace(a, min_angle=lo, max_angle=hi, servo_accel=a.max_accel)
        for a, (lo, hi) in ((PAN, pan_lim), (TILT, tilt_lim), (ROLL, roll_lim))
    ]
    ctl = controller(*axes, ControlConfig(allow_flip=flip))
    for q, dt in steps:
        goal = ctl.step(q, dt, rate=(3.0, -2.0, 1.0))
        for axis, value in zip(axes, joints(goal), strict=True):
            assert math.isfinite(value)
            assert axis.min_angle <= value <= axis.max_angle


@SETTINGS
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_a_reachable_orientation_is_reached_whole(w, x, y, z):
    from hypothesis import assume

    assume(w * w + x * x + y * y + z * z > 1e-3)
    q = (w, x, y, z)
    ctl = controller()
    for _ in range(80):
        goal = ctl.step(q, 0.05)
    tilt = joints_from_quat(q)[1]
    if abs(tilt) < DEG(90 - 5 * 1.25):
        assert orientation_error(q, *joints(goal)) < 1e-6
        assert goal.settled
    else:  # pan held at the lock: roll still makes up the turn about the forward axis
        assert pointing_error(q, goal.pan, goal.tilt) <= DEG(5 * 1.25) + 1e-9
        assert orientation_error(q, *joints(goal)) <= DEG(5 * 1.25) + 1e-9


@SETTINGS
@given(st.floats(-170, 170), st.floats(-120, 120), st.floats(-170, 170), st.sampled_from([1, -1]))
def test_at_the_pole_pan_holds_and_roll_takes_the_turn(pan0, turn, roll0, side):
    ctl = controller(start=(DEG(pan0), side * DEG(80), DEG(roll0)))
    # straight up (or down), turned `turn` degrees about the vertical
    q = Rotation.from_euler("ZY", [DEG(turn), -side * DEG(90)]).as_quat(scalar_first=True)
    for _ in range(200):
        goal = ctl.step(q, 0.02)
        assert goal.locked and goal.pan == DEG(pan0)
    assert orientation_error(q, *joints(goal)) < 1e-6
    assert ctl.stats.lock_events == 1


def test_where_roll_cannot_take_the_turn_pan_moves_by_the_rest():
    roll = dataclasses.replace(ROLL, min_angle=DEG(-30), max_angle=DEG(30))
    ctl = controller(roll=roll, start=(0.0, DEG(85), 0.0))
    q = Rotation.from_euler("ZY", [DEG(70), DEG(-90)]).as_quat(scalar_first=True)
    for _ in range(300):
        goal = ctl.step(q, 0.02)
        assert DEG(-30) <= goal.roll <= DEG(30)
    assert goal.locked
    assert math.degrees(goal.roll) == pytest.approx(30, abs=1e-6)
    assert math.degrees(goal.pan) == pytest.approx(40, abs=1e-6)
    assert orientation_error(q, *joints(goal)) < 1e-6


def test_zenith_pass_goes_over_the_top_with_roll_steady():
    tilt = dataclasses.replace(TILT, max_angle=DEG(165))
    ctl = controller(tilt=tilt, start=(0.0, DEG(30), DEG(10)))
    goals = []
    for i in range(601):
        elev = 30 + 120 * i / 600
        goals.append(ctl.step(quat_from_joints(0.0, DEG(elev), DEG(10)), 0.01))
    assert max(abs(g.pan) for g in goals) < 1e-9
    assert max(abs(g.roll - DEG(10)) for g in goals) < 1e-9
    assert math.degrees(goals[-1].tilt) == pytest.approx(150, abs=1.5)
    assert ctl.stats.lock_events == 1 and ctl.stats.flips == 1


def test_the_flipped_solution_is_taken_when_roll_and_tilt_allow_it():
    # target behind and up (pan 180, tilt 60): over the top it is pan 0, tilt 120, roll 180
    tilt = dataclasses.replace(TILT, max_angle=DEG(165))
    pan = dataclasses.replace(PAN, min_angle=DEG(-90), max_angle=DEG(90))
    ctl = controller(pan=pan, tilt=tilt)
    q = quat_from_joints(math.pi, DEG(60), 0.0)
    for _ in range(400):
        goal = ctl.step(q, 0.02)
    assert goal.flipped and not goal.clamped
    assert math.degrees(goal.tilt) == pytest.approx(120, abs=1e-6)
    assert abs(math.degrees(goal.roll)) == pytest.approx(180, abs=1e-6)
    assert orientation_error(q, *joints(goal)) < 1e-6


def test_a_roll_out_of_reach_is_clamped_and_said():
    roll = dataclasses.replace(ROLL, min_angle=DEG(-45), max_angle=DEG(45))
    ctl = controller(roll=roll)
    q = quat_from_joints(DEG(20), DEG(10), DEG(80))
    for _ in range(300):
        goal = ctl.step(q, 0.02)
    assert goal.clamped and ctl.stats.clamp_events == 1
    assert math.degrees(goal.roll) == pytest.approx(45, abs=1e-6)
    assert orientation_error(q, *joints(goal)) == pytest.approx(DEG(35), abs=1e-6)
    assert any("clamped" in e for e in ctl.take_events())


@SETTINGS
@given(st.lists(st.tuples(any_quat, st.floats(0.001, 0.1)), min_size=2, max_size=60))
def test_the_plan_keeps_to_speed_and_acceleration_with_rates(steps):
    ctl = controller()
    prev = ctl.goal
    v_prev = (0.0, 0.0, 0.0)
    axes = (PAN, TILT, ROLL)
    for q, dt in steps:
        goal = ctl.step(q, dt, rate=(2.0, 0.5, -4.0))
        refs = (goal.ref_pan, goal.ref_tilt, goal.ref_roll)
        before = (prev.ref_pan, prev.ref_tilt, prev.ref_roll)
        v = tuple((a - b) / dt for a, b in zip(refs, before, strict=True))
        for axis, vi, vp in zip(axes, v, v_prev, strict=True):
            assert abs(vi) <= axis.max_speed * (1 + 1e-9)
            if not goal.refused:
                assert abs(vi - vp) <= axis.max_accel * dt * (1 + 1e-9) + 1e-9
        v_prev = (0.0, 0.0, 0.0) if goal.refused else v
        prev = goal


@pytest.mark.parametrize("roll", [None, ROLL])
def test_a_steadily_turning_target_is_tracked_without_lag_given_its_rate(roll):
    # yaw at 40 deg/s with the camera 20 deg up: told the rate, the plan sits on the target
    rate = DEG(40)
    ctl = GimbalController(PAN, TILT, ControlConfig(), roll=roll)
    worst_with, worst_without = 0.0, 0.0
    blind = GimbalController(PAN, TILT, ControlConfig(), roll=roll)
    for i in range(300):
        t = 0.01 * i
        q = quat_from_joints(rate * t, DEG(20), DEG(5))
        goal = ctl.step(q, 0.01, rate=(0.0, 0.0, rate))
        other = blind.step(q, 0.01)
        if t > 1.0:
            worst_with = max(worst_with, pointing_error(q, goal.ref_pan, goal.ref_tilt))
            worst_without = max(worst_without, pointing_error(q, other.ref_pan, other.ref_tilt))
    assert worst_with < DEG(0.01)
    assert worst_without > DEG(0.3)  # a position-only plan trails the target


def test_the_goal_leads_the_plan_by_the_servo_profiles_braking_distance():
    a = DEG(1500)
    pan = dataclasses.replace(PAN, servo_accel=a)
    ctl = GimbalController(pan, TILT, ControlConfig())
    q = quat_from_joints(DEG(90), 0.0)
    goals = [ctl.step(q, 0.01) for _ in range(200)]
    leads = [g.pan - g.ref_pan for g in goals]
    assert max(leads) > DEG(5)  # at 180 deg/s the profile brakes over 10.8 degrees
    assert min(leads) >= 0.0
    assert max(leads) <= PAN.max_speed**2 / (2 * a) + 1e-12
    assert max(g.pan for g in goals) <= DEG(90) + 1e-12  # the lead never passes the target
    assert goals[-1].settled and goals[-1].pan == pytest.approx(DEG(90), abs=1e-12)


@SETTINGS
@given(st.floats(60, 89), st.floats(5, 60))
def test_a_prediction_towards_a_limit_brakes_at_the_limit(start, speed):
    # the target runs into tilt's upper limit (70) at `speed` deg/s: the plan stops on it
    tilt = dataclasses.replace(TILT, min_angle=DEG(-70), max_angle=DEG(70), servo_accel=DEG(720))
    ctl = GimbalController(PAN, tilt, ControlConfig(), start=(0.0, DEG(50)))
    elev = 50.0
    ramp_steps = math.ceil((start - elev) / speed / 0.01)  # until the target stops at `start`
    for _ in range(ramp_steps + 300):  # then 3 s to settle on the limit or the target
        rate = (0.0, -DEG(speed), 0.0) if elev < start else (0.0, 0.0, 0.0)
        elev = min(elev + speed * 0.01, start)
        goal = ctl.step(quat_from_joints(0.0, DEG(elev), 0.0), 0.01, rate=rate)
        assert goal.tilt <= DEG(70) and goal.ref_tilt <= DEG(70)
    assert goal.tilt == pytest.approx(min(DEG(start), DEG(70)), abs=1e-6)


def test_rates_are_zero_for_the_held_pan_in_the_lock():
    ctl = controller(start=(0.0, DEG(88), 0.0))
    q = quat_from_joints(0.0, DEG(88), 0.0)
    solved = ctl.solve(q)
    assert ctl.locked
    pan_rate, tilt_rate, roll_rate = ctl.joint_rates(q, (0.0, 0.0, 1.0), solved)
    assert pan_rate == 0.0
    assert roll_rate == pytest.approx(1.0, rel=1e-3)  # the turn about the vertical is roll's
    assert abs(tilt_rate) < 1e-3  # (second order: the turn carries forward out of the plane)


@SETTINGS
@given(
    st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(c * c for c in q) > 1e-3),
    st.floats(0.5, 20.0),
)
def test_the_lock_starts_where_the_cores_gimbal_margin_says(q, margin_deg):
    from orientbridge.rotation import gimbal_margin

    margin = float(gimbal_margin(q, "ZYX"))
    if abs(margin - DEG(margin_deg)) < 1e-9:
        return  # on the edge: either answer is right
    ctl = controller(control=ControlConfig(lock_margin=DEG(margin_deg)))
    ctl.solve(q)
    assert ctl.locked == (margin < DEG(margin_deg))


@pytest.mark.parametrize("miss_deg", [0.5, 2.0, 4.0])
def test_a_pass_beside_the_zenith_holds_pan_and_turns_roll_smoothly(miss_deg):
    """The camera's forward passes ``miss_deg`` beside the zenith: its azimuth (pan) swings
    through 180 degrees in a moment there, which pan must not follow (a whip). Held pan, roll
    takes up the turn about the vertical without a jump, and the whole orientation is met."""
    tilt = dataclasses.replace(TILT, max_angle=DEG(165))
    ctl = controller(tilt=tilt, start=(0.0, DEG(30), 0.0))
    # a rotation about a horizontal axis tilted miss_deg from the y axis: forward rises from
    # the horizon to 150 degrees of elevation, missing the zenith by miss_deg
    axis = (math.sin(DEG(miss_deg)), -math.cos(DEG(miss_deg)), 0.0)
    previous = None
    for i in range(601):
        elev = DEG(30 + 120 * i / 600)
        q = Rotation.from_rotvec([c * elev for c in axis]).as_quat(scalar_first=True)
        goal = ctl.step(tuple(q), 0.01)
        if previous is not None:
            # the joints move at most at their speed (leaving the lock, the held pan has
            # a way to go to the target's azimuth: it goes there at that speed, no whip)
            assert abs(goal.pan - previous.pan) <= PAN.max_speed * 0.01 + 1e-9
            assert abs(goal.roll - previous.roll) <= ROLL.max_speed * 0.01 + 1e-9
            if goal.locked and previous.locked:  # held where pan could stop: no chase ...
                assert goal.target_pan == previous.target_pan
                # ... and roll's target turns smoothly through the pass
                assert abs(goal.target_roll - previous.target_roll) < DEG(5), "roll jumped"
        previous = goal
    assert ctl.stats.lock_events == 1
    for _ in range(200):
        goal = ctl.step(tuple(q), 0.01)
    assert orientation_error(tuple(q), *joints(goal)) < 1e-6
