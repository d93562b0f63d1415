"""The follow loop's target filter: noise out without lag on steady motion, and the target
predicted to the moment a goal takes effect.

`TargetTracker` is an alpha-beta filter on the target quaternion: it keeps the orientation
and its angular rate, predicts each new sample from them, and moves both a fraction of the way
towards what the sample says (orientation by ``alpha`` of the residual rotation, rate by
``beta`` of it per second). A target turning at a steady rate is predicted exactly, so the
residual and the lag are zero; noise is cut by ``alpha`` = 1 - exp(-dt / tau). With a measured
rate (the IMU's gyro) the rate is taken from it instead (smoothed with the same alpha).
``tau = 0`` passes samples through and estimates the rate from the last two.

A sample further from its prediction than steady motion can take it (more than `JUMP_RAD`,
or what `MAX_ANGULAR_ACCEL` would explain over the interval) is a jump, not motion: a new
setpoint (a planner's or a page's target), a step. The tracker takes the sample as it is and
keeps its rate (the gyro's, when the sample has one), so a step is not turned into a rate and
extrapolated into an overshoot.

`SampleClock` turns device timestamps into the loop's clock: a sample's time is when a frame
that came straight through would have arrived, so USB and scheduling jitter do not shake the
prediction.

Quaternions (w, x, y, z) rotate base to camera; rates are rad/s in the gimbal base frame (so a
target turning at ``rate`` for ``h`` seconds is ``exp(rate h / 2) * q``); times are seconds.
"""

from __future__ import annotations

import math

__all__ = ["JUMP_RAD", "MAX_PREDICTION_S", "SampleClock", "TargetTracker", "rotate_by_rate"]

#: a prediction never reaches further ahead of the last sample than this (s): past it the
#: samples have stalled, and the loop holds instead of extrapolating
MAX_PREDICTION_S = 0.1
#: a sample this far (rad) from its prediction is a jump (a new setpoint), not motion ...
JUMP_RAD = math.radians(3.0)
#: ... or further than this angular acceleration (rad/s^2) explains over the sample interval
#: (10 000 deg/s^2: a fast head turn reaches a few thousand)
MAX_ANGULAR_ACCEL = math.radians(10_000.0)
#: a device clock may drift against the host's by this much (s/s) before the offset is re-fit
MAX_CLOCK_DRIFT = 1e-4
#: a device timestamp this far (s) from where the offset puts it is a clock reset: start again
CLOCK_RESET_S = 1.0


def _mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _exp(vx: float, vy: float, vz: float):
    """Unit quaternion of rotation vector v (radians)."""
    angle = math.sqrt(vx * vx + vy * vy + vz * vz)
    if angle < 1e-12:
        return (1.0, 0.5 * vx, 0.5 * vy, 0.5 * vz)
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), vx * s, vy * s, vz * s)


def _log(q) -> tuple[float, float, float]:
    """Rotation vector (radians, |v| <= pi) of unit quaternion q, the short way round."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def _normalised(q):
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / n, x / n, y / n, z / n)


def rotate_by_rate(q, rate, h: float):
    """exp(rate h / 2) * q: orientation q turned for ``h`` seconds at base-frame ``rate``."""
    return _mul(_exp(rate[0] * h, rate[1] * h, rate[2] * h), q)


class SampleClock:
    """Device time (``Sample.device_t``, s) -> loop time (s) of a sample's measurement.

    The offset between the two clocks is the smallest arrival-minus-device time seen (a frame
    is never early, only late), allowed to creep up by `MAX_CLOCK_DRIFT` per second so that a
    device clock running slow is followed; a jump of more than `CLOCK_RESET_S` starts over.
    Samples without a device time are taken as measured when they arrived. ``latency`` (s):
    how long before its arrival a frame that came straight through was measured (its wire time
    plus the device's own filter delay), subtracted from every time.
    """

    def __init__(self, latency: float = 0.0):
        self.latency = latency
        self._offset: float | None = None
        self._fitted_at = 0.0

    def time_of(self, device_t: float | None, arrival: float) -> float:
        if device_t is None or not math.isfinite(device_t):
            return arrival - self.latency
        seen = arrival - device_t
        if self._offset is None or abs(seen - self._offset) > CLOCK_RESET_S:
            self._offset, self._fitted_at = seen, arrival
        else:
            crept = self._offset + MAX_CLOCK_DRIFT * max(0.0, arrival - self._fitted_at)
            self._offset, self._fitted_at = min(crept, seen), arrival
        return device_t + self._offset - self.latency


class TargetTracker:
    """Alpha-beta filter and predictor of one target orientation (see the module docstring).

    ``tau``: the noise filter's time constant (s, 0 = none). ``brake_accel`` (rad/s^2): how
    hard a predicted turn slows down once the samples stop, past `MAX_PREDICTION_S` (the
    follow loop gives the joints' smallest acceleration limit, so the gimbal can stop with it
    instead of running past and coming back); inf stops the prediction at once.
    """

    def __init__(self, tau: float = 0.0, brake_accel: float = math.inf):
        self.tau = max(0.0, float(tau))
        self.brake_accel = brake_accel
        self.q: tuple[float, float, float, float] | None = None
        self.rate: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.t: float | None = None
        self.measured_rate = False
        #: samples taken as jumps (new setpoints) rather than motion
        self.jumps = 0

    @property
    def ready(self) -> bool:
        return self.q is not None

    def reset(self) -> None:
        self.q, self.t = None, None
        self.rate = (0.0, 0.0, 0.0)

    def hold_at(self, q, t: float) -> None:
        """Make ``q`` a resting target from time ``t`` on (no rate, nothing to predict)."""
        self.q, self.t, self.rate = _normalised(q), t, (0.0, 0.0, 0.0)

    def update(self, q, t: float, rate=None) -> bool:
        """Fold in target ``q`` measured at time ``t``; ``rate``: its measured angular rate
        (rad/s, base frame), or None to estimate it. A zero, NaN or infinite sample is refused
        (False, the state is kept); one older than the last is passed over."""
        try:
            q = tuple(float(c) for c in q)
            big = max(abs(c) for c in q)
            q = tuple(c / big for c in q)  # scaled first: 1e300 entries are a rotation too
            n2 = sum(c * c for c in q)
        except (TypeError, ValueError, ZeroDivisionError):
            return False
        if len(q) != 4 or not (math.isfinite(n2) and n2 > 0.0) or not math.isfinite(t):
            return False
        q = _normalised(q)
        if rate is not None:
            rate = tuple(float(c) for c in rate)
            if len(rate) != 3 or not all(math.isfinite(c) for c in rate):
                rate = None
        self.measured_rate = rate is not None
        if self.q is None or self.t is None:
            self.q, self.t = q, t
            self.rate = rate if rate is not None else (0.0, 0.0, 0.0)
            return True
        dt = t - self.t
        if dt <= 0.0:
            if dt == 0.0:  # a repeat of the same moment: take the newer numbers, no rate change
                self.q = q
            return True
        predicted = rotate_by_rate(self.q, self.rate, dt)
        # residual rotation (base frame) from the prediction to the sample
        pw, px, py, pz = predicted
        rx, ry, rz = _log(_mul(q, (pw, -px, -py, -pz)))
        if math.sqrt(rx * rx + ry * ry + rz * rz) > max(
            JUMP_RAD, 0.5 * MAX_ANGULAR_ACCEL * dt * dt
        ):
            self.jumps += 1
            self.q, self.t = q, t
            if rate is not None:
                self.rate = rate
            return True
        alpha = 1.0 if self.tau <= 0.0 else 1.0 - math.exp(-dt / self.tau)
        self.q = _normalised(_mul(_exp(alpha * rx, alpha * ry, alpha * rz), predicted))
        wx, wy, wz = self.rate
        if rate is not None:
            self.rate = (
                wx + alpha * (rate[0] - wx),
                wy + alpha * (rate[1] - wy),
                wz + alpha * (rate[2] - wz),
            )
        else:
            beta = alpha * alpha / (2.0 - alpha) / dt  # Benedict-Bordner: no overshoot
            self.rate = (wx + beta * rx, wy + beta * ry, wz + beta * rz)
        self.t = t
        return True

    def predict(self, t: float) -> tuple[tuple[float, float, float, float], tuple]:
        """(orientation, rate) at time ``t`` (never before the last sample). Up to
        `MAX_PREDICTION_S` past the last sample the target turns on at its rate; past that the
        samples have stopped coming, and the predicted turn slows down at ``brake_accel`` to
        rest: nothing says the target still turns, and a gimbal told it stopped at once would
        run past that point (it cannot stop at once) and come back."""
        if self.q is None or self.t is None:
            raise RuntimeError("no target yet: update() first")
        h = max(t - self.t, 0.0)
        if h == 0.0:
            return self.q, self.rate
        if h <= MAX_PREDICTION_S:
            return _normalised(rotate_by_rate(self.q, self.rate, h)), self.rate
        wx, wy, wz = self.rate
        w = math.sqrt(wx * wx + wy * wy + wz * wz)
        q = rotate_by_rate(self.q, self.rate, MAX_PREDICTION_S)
        if w == 0.0 or math.isinf(self.brake_accel):
            return _normalised(q), (0.0, 0.0, 0.0)
        braking = min(h - MAX_PREDICTION_S, w / self.brake_accel)
        turned = w * braking - 0.5 * self.brake_accel * braking * braking  # radians, about w
        left = 1.0 - self.brake_accel * braking / w
        q = rotate_by_rate(q, (wx / w, wy / w, wz / w), turned)
        return _normalised(q), (wx * left, wy * left, wz * left)
