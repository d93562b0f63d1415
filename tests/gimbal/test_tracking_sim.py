"""Tracking on the simulated devices in virtual time (the real SDK, bus, parser and dxlsim's
servo model; nothing depends on the host's speed): follow over the zenith, stabilize on a
moving base, goto on a three-axis rig, a 90-degree step, and the limits kept after prediction.
The errors are measured against the simulated IMU's true motion every millisecond."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orientbridge.cli.demo import demo_config, stabilize_target
from orientbridge.gimbal.config import parse_config
from orientbridge.gimbal.kinematics import joints_error, quat_from_joints
from orientbridge.gimbal.simrun import simulated_follow, simulated_goto
from orientbridge.gimbal.stabilize import StabilizeMode

DEG = math.radians
ZENITH_PASS = dict(motion="zenith-pass", period=8, amplitude_deg=150)


@pytest.mark.parametrize("rig", ["2axis", "3axis"])
def test_the_zenith_pass_is_followed_within_the_targets_and_below_the_lower_bound(rig):
    run = simulated_follow(demo_config(rig), 3.5, **ZENITH_PASS)
    report = run.report
    assert report.lock_events >= 1 and report.flips >= 1  # through the lock, over the top
    at_any_moment = run.percentiles(skip_s=0.2)
    at_reads = report.error_percentiles()
    bound = report.error_percentiles((50, 95), report.lower_bounds)
    for errors in (at_any_moment, at_reads):
        assert errors[50] <= 0.5 and errors[95] <= 1.0, (errors, report.summary_lines())
    # the prediction beats what a loop without one cannot (measured here at 0.02-0.1 deg)
    assert at_any_moment[50] < 0.5 * bound[50]


def test_without_prediction_the_pass_lags_by_about_the_lower_bound():
    config = demo_config()
    config = dataclasses.replace(config, control=dataclasses.replace(config.control, predict=False))
    run = simulated_follow(config, 3.0, **ZENITH_PASS)
    report = run.report
    bound = report.error_percentiles((50,), report.lower_bounds)[50]
    assert run.percentiles(skip_s=0.2)[50] > bound


@pytest.mark.parametrize("rig", ["2axis", "3axis"])
def test_stabilize_holds_the_world_target_on_a_boat(rig):
    config = demo_config(rig)
    mode = StabilizeMode(stabilize_target(), config.mount)
    run = simulated_follow(config, 4.0, mode=mode, motion="boat")
    report = run.report
    assert report.error_name == "world pointing error"
    # after the first move from the rest position to the target (about 0.2 s)
    assert run.percentiles(skip_s=0.5)[95] <= 1.0, run.percentiles(skip_s=0.5)
    assert report.error_percentiles()[50] <= 0.5
    assert bool(report.orientation_errors) == (rig == "3axis")
    if rig == "3axis":  # the horizon is held level too: the whole world orientation
        tail = sorted(report.orientation_errors[100:])
        assert math.degrees(tail[int(0.95 * len(tail))]) <= 1.0


def test_a_stabilize_target_beyond_the_limits_is_clamped_and_said():
    # tilt reaches only 25 deg up; the world target is 10 deg up and the deck pitches 20
    config = parse_config({"tilt": {"min_deg": -60, "max_deg": 25}}).with_port(None)
    mode = StabilizeMode(stabilize_target(), config.mount)
    run = simulated_follow(config, 3.0, mode=mode, motion="boat", period=4)
    report = run.report
    assert report.clamp_events >= 1 and report.clamped_cycles > 0
    assert any("clamped" in e for e in report.events)


def test_prediction_never_carries_a_goal_past_a_limit():
    # the zenith pass on a rig whose tilt stops at 60 deg and pan at +-90: the predicted target
    # runs into the stops; every goal the servos got stayed inside, and they never passed them
    config = parse_config(
        {"pan": {"min_deg": -90, "max_deg": 90}, "tilt": {"min_deg": -30, "max_deg": 60}}
    )
    run = simulated_follow(config, 3.0, **ZENITH_PASS)
    report = run.report
    assert report.clamp_events >= 1
    assert report.refused == 0 and report.read_misses == 0
    one_count = math.tau / 4096  # the servos' raw grid
    for joints in run.joints:
        for axis, value in zip(config.axes, joints, strict=True):
            assert axis.min_angle - one_count <= value <= axis.max_angle + one_count
    assert max(j[1] for j in run.joints) > DEG(59)  # it did run into the tilt stop


@settings(max_examples=8, deadline=None)
@given(
    st.floats(-170, 170),
    st.floats(-80, 80),
    st.floats(-170, 170),
)
def test_goto_on_a_three_axis_rig_reaches_random_orientations(pan, tilt, roll):
    config = parse_config({"roll": {}})
    q = quat_from_joints(DEG(pan), DEG(tilt), DEG(roll))
    step = simulated_goto(config, q, after_s=0.05)
    assert step.result.reached and step.result.three_axes
    assert step.result.error <= config.control.tolerance
    final = step.joints[-1]
    assert math.degrees(joints_error(tuple(q), final)) <= 1.0
    for joints in step.joints:
        for axis, value in zip(config.axes, joints, strict=True):
            assert axis.min_angle - 1e-3 <= value <= axis.max_angle + 1e-3


@pytest.mark.parametrize("rig", ["2axis", "3axis"])
def test_a_90_degree_step_settles_in_the_limits_time_plus_50_ms_without_overshoot(rig):
    config = demo_config(rig)
    pan = config.pan
    step = simulated_goto(config, quat_from_joints(DEG(90), 0.0, 0.0))
    # fastest 90-degree move the speed and acceleration limits allow: accelerate, cruise, brake
    v, a, d = pan.max_speed, pan.max_accel, DEG(90)
    fastest = d / v + v / a if d > v * v / a else 2 * math.sqrt(d / a)
    assert step.settling_time(DEG(1.0)) <= fastest + 0.050
    overshoot = max(j[0] for j in step.joints) - DEG(90)
    assert overshoot <= DEG(1.0)
    assert math.degrees(step.errors[-1]) < 0.1
