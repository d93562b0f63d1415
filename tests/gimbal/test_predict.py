"""The target tracker (alpha-beta filter + prediction), the sample clock, and the two target
modes (follow, stabilize), against scipy as the oracle for the rotations."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from orientbridge.gimbal.predict import (
    MAX_PREDICTION_S,
    SampleClock,
    TargetTracker,
    rotate_by_rate,
)
from orientbridge.gimbal.stabilize import FollowMode, StabilizeMode

SETTINGS = settings(max_examples=60, deadline=None)
vec = st.tuples(*[st.floats(-3.0, 3.0, allow_nan=False)] * 3)


def rot(q):
    return Rotation.from_quat(np.asarray(q, float), scalar_first=True)


def angle(a, b):
    return (rot(a).inv() * rot(b)).magnitude()


def steady(rate, q0=(1.0, 0.0, 0.0, 0.0)):
    """q(t) = exp(rate t / 2) q0: a base-frame rotation at a constant rate (scipy)."""
    return lambda t: (Rotation.from_rotvec(np.asarray(rate) * t) * rot(q0)).as_quat(
        scalar_first=True
    )


@SETTINGS
@given(vec, st.floats(0.0, 0.1))
def test_rotate_by_rate_is_a_base_frame_turn(rate, h):
    q0 = Rotation.from_euler("ZYX", [0.3, -0.2, 0.5]).as_quat(scalar_first=True)
    assert angle(rotate_by_rate(tuple(q0), rate, h), steady(rate, q0)(h)) < 1e-9


@pytest.mark.parametrize("tau", [0.0, 0.02, 0.1])
@pytest.mark.parametrize("with_gyro", [False, True])
def test_a_steady_turn_is_predicted_without_lag(tau, with_gyro):
    rate = (0.4, -0.9, 1.3)
    truth = steady(rate)
    tracker = TargetTracker(tau)
    for k in range(400):  # (starting from rest, the rate estimate settles within ~2 s)
        t = 0.01 * k
        tracker.update(truth(t), t, rate if with_gyro else None)
    for h in (0.0, 0.005, 0.02):
        q, r = tracker.predict(3.99 + h)
        assert angle(q, truth(3.99 + h)) < 1e-6
        np.testing.assert_allclose(r, rate, atol=1e-5)


def test_noise_is_filtered_and_steady_motion_still_has_no_lag():
    rng = np.random.default_rng(1)
    rate = (0.0, 0.0, math.radians(45))
    truth = steady(rate)
    raw, filtered = [], []
    tracker = TargetTracker(0.05)
    for k in range(600):
        t = 0.01 * k
        noise = Rotation.from_rotvec(rng.normal(scale=math.radians(0.3), size=3))
        measured = (noise * rot(truth(t))).as_quat(scalar_first=True)
        tracker.update(measured, t)
        if k > 200:
            raw.append(angle(measured, truth(t)))
            filtered.append(angle(tracker.predict(t)[0], truth(t)))
    assert np.mean(filtered) < 0.5 * np.mean(raw)
    # no lag: the filtered error is centred on the truth, not behind it
    assert np.median(filtered) < math.radians(0.25)


def test_prediction_stops_at_the_horizon_and_never_goes_back():
    tracker = TargetTracker()
    tracker.update((1, 0, 0, 0), 0.0, (0.0, 0.0, 1.0))
    far, rate = tracker.predict(10.0)
    assert angle(far, steady((0, 0, 1.0))(MAX_PREDICTION_S)) < 1e-9
    assert rate == (0.0, 0.0, 0.0)  # the samples stopped: not said to turn any more
    assert tracker.predict(0.5 * MAX_PREDICTION_S)[1] == (0.0, 0.0, 1.0)
    # with a braking acceleration the predicted turn slows down to rest past the horizon
    braking = TargetTracker(brake_accel=4.0)
    braking.update((1, 0, 0, 0), 0.0, (0.0, 0.0, 1.0))
    mid, mid_rate = braking.predict(MAX_PREDICTION_S + 0.125)
    assert mid_rate == pytest.approx((0.0, 0.0, 0.5))
    assert angle(mid, steady((0, 0, 1.0))(MAX_PREDICTION_S + 0.125 - 0.5 * 4.0 * 0.125**2)) < 1e-9
    rest, rest_rate = braking.predict(5.0)  # stopped 0.25 s past the horizon, 0.125 rad on
    assert rest_rate == pytest.approx((0.0, 0.0, 0.0))
    assert angle(rest, steady((0, 0, 1.0))(MAX_PREDICTION_S + 0.125)) < 1e-9
    past, _ = tracker.predict(-1.0)
    assert angle(past, (1, 0, 0, 0)) < 1e-12
    with pytest.raises(RuntimeError, match="no target yet"):
        TargetTracker().predict(0.0)


@pytest.mark.parametrize(
    "bad", [(0, 0, 0, 0), (math.nan, 0, 0, 1), (1, math.inf, 0, 0), (1, 0, 0), "junk"]
)
def test_unusable_samples_are_refused_and_the_state_kept(bad):
    tracker = TargetTracker(0.02)
    assert tracker.update((1, 0, 0, 0), 0.0)
    assert not tracker.update(bad, 0.01)
    assert tracker.q == (1.0, 0.0, 0.0, 0.0) and tracker.t == 0.0
    big = TargetTracker()
    assert big.update((1e300, 0, 0, 1e300), 0.0)  # large entries are a rotation too
    assert angle(big.q, (1, 0, 0, 1)) < 1e-12


def test_the_sample_clock_takes_the_earliest_arrival_and_follows_drift_and_resets():
    clock = SampleClock(latency=0.002)
    # frames every 10 ms, arriving 1..4 ms late: the time is the 1 ms arrival's
    late = [0.003, 0.001, 0.004, 0.002, 0.001]
    times = [clock.time_of(0.01 * k, 5.0 + 0.01 * k + d) for k, d in enumerate(late)]
    np.testing.assert_allclose(np.diff(times[1:]), 0.01, atol=5e-6)  # (+ the drift allowance)
    assert times[-1] == pytest.approx(5.0 + 0.04 + 0.001 - 0.002, abs=1e-5)
    # a device clock 50 ppm slow is followed (the offset creeps up), a reboot starts over
    t = None
    for k in range(1, 2001):
        t = clock.time_of(0.04 + k * 0.01 * (1 - 50e-6), 5.041 + k * 0.01)
    assert t == pytest.approx(5.041 + 20.0 - 0.002, abs=2e-4)
    assert clock.time_of(0.0, 30.0) == pytest.approx(30.0 - 0.002)
    assert clock.time_of(None, 31.0) == pytest.approx(31.0 - 0.002)


@SETTINGS
@given(vec, st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(c * c for c in q) > 0.1))
def test_follow_mode_target_and_rate(gyro, q_imu):
    mount = Rotation.from_euler("ZYX", [90, 0, 10], degrees=True).as_quat(scalar_first=True)
    mode = FollowMode(tuple(mount))
    q_imu = np.asarray(q_imu) / np.linalg.norm(q_imu)
    target = mode.target(tuple(q_imu))
    assert angle(target, (rot(mount) * rot(q_imu)).as_quat(scalar_first=True)) < 1e-9
    # the IMU turning at body rate gyro: the target turns at mode.rate (base frame)
    h = 1e-6
    later = (rot(q_imu) * Rotation.from_rotvec(np.asarray(gyro) * h)).as_quat(scalar_first=True)
    expected = (rot(mode.target(tuple(later))) * rot(target).inv()).as_rotvec() / h
    np.testing.assert_allclose(mode.rate(target, gyro), expected, atol=1e-4)


@SETTINGS
@given(vec, st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(c * c for c in q) > 0.1))
def test_stabilize_commands_base_inverse_times_the_world_target(gyro, q_imu):
    mount = Rotation.from_euler("ZYX", [-30, 5, 180], degrees=True).as_quat(scalar_first=True)
    world = Rotation.from_euler("ZYX", [30, -10, 0], degrees=True).as_quat(scalar_first=True)
    mode = StabilizeMode(tuple(world), tuple(mount))
    q_imu = np.asarray(q_imu) / np.linalg.norm(q_imu)
    base = rot(q_imu) * rot(mount).inv()
    assert angle(mode.base(tuple(q_imu)), base.as_quat(scalar_first=True)) < 1e-9
    target = mode.target(tuple(q_imu))
    # the camera at `target` on that base looks exactly at the world target
    assert angle((base * rot(target)).as_quat(scalar_first=True), world) < 1e-9
    h = 1e-6
    later = (rot(q_imu) * Rotation.from_rotvec(np.asarray(gyro) * h)).as_quat(scalar_first=True)
    expected = (rot(mode.target(tuple(later))) * rot(target).inv()).as_rotvec() / h
    np.testing.assert_allclose(mode.rate(target, gyro), expected, atol=1e-4)
    assert mode.rate(target, None) is None


def test_a_zero_stabilize_target_is_refused():
    with pytest.raises(ValueError, match="not a usable quaternion"):
        StabilizeMode((0.0, 0.0, 0.0, 0.0))


@pytest.mark.parametrize("step_deg", [5.0, 50.0, 170.0])
def test_a_step_of_setpoints_is_not_extrapolated_into_an_overshoot(step_deg):
    """A planner's targets, republished every 20 ms, then a new one: a jump, not motion (an
    estimated rate from it would carry the prediction past the new target)."""
    tracker = TargetTracker(0.05)
    first, second = (1.0, 0.0, 0.0, 0.0), tuple(steady((0, 0, math.radians(step_deg)))(1.0))
    for k in range(50):
        tracker.update(first, 0.02 * k)
    for k in range(50, 100):
        tracker.update(second, 0.02 * k)
        ahead, rate = tracker.predict(0.02 * k + 0.015)
        assert angle(ahead, second) < 1e-9
        assert max(abs(c) for c in rate) < 1e-9
    assert tracker.jumps == 1


def test_small_noise_is_not_taken_for_jumps():
    rng = np.random.default_rng(4)
    tracker = TargetTracker(0.02)
    for k in range(500):
        noise = Rotation.from_rotvec(rng.normal(scale=math.radians(0.5), size=3))
        tracker.update(
            (noise * rot(steady((0, 0, 2.0))(0.01 * k))).as_quat(scalar_first=True), 0.01 * k
        )
    assert tracker.jumps == 0
