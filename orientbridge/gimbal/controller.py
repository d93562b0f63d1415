"""Target quaternion -> safe joint goals for a pan-tilt or a pan-tilt-roll.

`GimbalController.step(q, dt, rate)` turns a target orientation (base frame, w-first, see
`orientbridge.gimbal.kinematics`) and, optionally, its angular rate into the next joint goals
(radians), and guarantees:

- no goal outside the joint limits, for any input (a goal that would be is clamped and counted);
- a zero, NaN or infinite target is refused: the previous goal is held and the refusal counted;
- pan (and roll) take the shortest way to their targets *within their limits* (never through
  an end stop: with limits -180..180 a joint goes the long way round rather than through the
  stop), but a target beyond an end stop by no more than ``tolerance`` (noise across the +-180
  seam) is held at the stop rather than swung a full turn towards;
- near the zenith or nadir (|tilt| within ``lock_margin`` of 90 degrees, the core's gimbal
  margin of the yaw-pitch-roll sequence) pan is undefined: pan holds where it can stop, tilt
  keeps pointing in the vertical plane of the held pan, and on three axes roll takes up the
  turn about the vertical that pan would have made (pan and roll turn about the same line
  there: only pan + roll at +90, pan - roll at -90 matters); if roll's limits stop it short,
  pan moves by the rest. Leaving the lock needs the margin to grow past 1.25 x
  ``lock_margin`` (hysteresis, so noise at the edge does not toggle the lock);
- two joint solutions reach the same orientation: the direct one (pan, tilt, roll) and the
  flipped one (pan + 180 deg, 180 deg - tilt, roll + 180 deg), "over the top". The controller
  keeps its current solution unless the other one needs less joint travel by more than
  ``flip_hysteresis``; a solution that would hit a limit loses to one that does not;
- no joint's planned motion moves faster than its ``max_speed`` or accelerates harder than its
  ``max_accel``; it brakes in time to stop at a limit, and at a resting target without passing
  it. Given the target's angular ``rate``, each joint tracks the target's joint velocity as
  well as its angle, so steady motion is followed without lag (a prediction upstream never
  carries a goal past a limit: the limits apply to whatever target comes in).

The goal sent to a servo is its joint's planned position when the servo's own profile is not
known; when it is (``AxisConfig.servo_accel``, set by the rig from the profile acceleration it
wrote), the goal leads the plan by the profile's braking distance ``v |v| / 2a``: the point the
servo's trapezoidal profile, braking at ``a``, stops on. A servo moving with the plan then stays
on it instead of braking early on every goal, and if the host dies it stops where the plan
would have stopped. The full policy is described in docs/gimbal.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from orientbridge.gimbal.config import AxisConfig, ControlConfig
from orientbridge.gimbal.kinematics import (
    angle_between,
    forward_components,
    quat_angle_components,
    quat_components_from_joints,
    roll_components,
)
from orientbridge.gimbal.predict import rotate_by_rate

__all__ = [
    "ControllerStats",
    "GimbalController",
    "Goal",
    "PanTiltController",
    "unwrap_within",
]

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
LOCK_EXIT_FACTOR = 1.25
#: a target this close (radians) to a limit counts as inside it (limits sit on the servo's raw
#: grid and a hair inside it, so an exact +-180 deg target must not count as clamped)
LIMIT_SLACK = 1e-6
MAX_DT = 0.2  # s; a longer gap (stall, first cycle) is treated as this long
#: time step (s) of the finite difference that turns a target's angular rate into joint rates
RATE_STEP = 0.01


class Goal(NamedTuple):
    """One cycle's result. Joint angles in radians (the servo mapping is the caller's).

    ``pan``, ``tilt``, ``roll``: the goals to send; ``target_*``: where the joints are heading
    (before the rate limit); ``ref_*``: the planned joint motion at this moment (rate- and
    acceleration-limited), which the goals lead by the servo profile's braking distance when
    that profile is known. ``roll`` is 0 on a pan-tilt.
    """

    pan: float
    tilt: float
    locked: bool = False
    flipped: bool = False
    clamped: bool = False
    refused: bool = False
    target_pan: float = 0.0
    target_tilt: float = 0.0
    roll: float = 0.0
    target_roll: float = 0.0
    ref_pan: float = 0.0
    ref_tilt: float = 0.0
    ref_roll: float = 0.0

    @property
    def settled(self) -> bool:
        """The last goal of a move: every goal is on its target."""
        return (
            self.pan == self.target_pan
            and self.tilt == self.target_tilt
            and self.roll == self.target_roll
        )


@dataclass
class ControllerStats:
    """Counters since the controller was made."""

    cycles: int = 0
    refused: int = 0
    clamped_cycles: int = 0
    clamp_events: int = 0
    lock_events: int = 0
    locked_cycles: int = 0
    flips: int = 0
    events: list[str] = field(default_factory=list)


def unwrap_within(angle: float, near: float, lo: float, hi: float) -> tuple[float, bool]:
    """The representative angle + 2 pi k inside [lo, hi] closest to ``near``.

    Returns (value, clamped): when no representative lies inside the limits, the limit that is
    angularly closest to ``angle`` and True.
    """
    k_lo = math.ceil((lo - LIMIT_SLACK - angle) / TWO_PI)
    k_hi = math.floor((hi + LIMIT_SLACK - angle) / TWO_PI)
    if k_lo <= k_hi:
        best = None
        for k in range(k_lo, k_hi + 1):
            cand = min(max(angle + k * TWO_PI, lo), hi)
            if best is None or abs(cand - near) < abs(best - near):
                best = cand
        return best, False
    d_lo = abs((angle - lo + math.pi) % TWO_PI - math.pi)
    d_hi = abs((angle - hi + math.pi) % TWO_PI - math.pi)
    return (lo if d_lo <= d_hi else hi), True


def reach_options(
    angle: float, near: float, lo: float, hi: float, tolerance: float
) -> list[tuple[float, bool]]:
    """The ways a turning joint (pan, roll) now at ``near`` may take up ``angle``: (value,
    clamped) pairs, the shortest way within the limits first.

    A target out of reach is clamped at the nearer stop, and the other stop is an option too,
    so a target behind a narrow range does not swing the joint from stop to stop on noise. At
    an end stop facing a target just beyond it (the +-180 seam), staying at the stop within the
    pointing tolerance is an option too: without it, noise across the seam would swing the
    joint the long way round, a full turn, back and forth.
    """
    value, clamped = unwrap_within(angle, near, lo, hi)
    options = [(value, clamped)]
    if clamped:
        options.append((hi if value == lo else lo, True))
    nearest = angle + TWO_PI * round((near - angle) / TWO_PI)
    stop = min(max(nearest, lo), hi)
    if stop != options[-1][0] and abs(stop - nearest) <= tolerance:
        options.append((stop, abs(stop - nearest) > LIMIT_SLACK))
    return options


def _unit(q) -> tuple[float, float, float, float] | None:
    """q / |q| as floats, scaled by its largest entry first (1e300 or 1e-300 entries are a
    rotation too); None for anything that is not a finite non-zero quaternion."""
    try:
        w, x, y, z = q
        w, x, y, z = float(w), float(x), float(y), float(z)
    except (TypeError, ValueError):
        return None
    big = max(abs(w), abs(x), abs(y), abs(z))
    if not math.isfinite(w + x + y + z) or big == 0.0:  # (max() passes a NaN over)
        return None
    w, x, y, z = w / big, x / big, y / big, z / big
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


def _wrap(angle: float) -> float:
    return (angle + math.pi) % TWO_PI - math.pi


class _AxisLimiter:
    """The planned motion of one joint: speed and acceleration limits, braking in time to stop
    at a resting target and at the joint's limits; position stays inside [lo, hi]."""

    __slots__ = ("accel", "hi", "lo", "position", "servo_accel", "speed", "velocity")

    def __init__(self, axis: AxisConfig, position: float):
        self.lo, self.hi = axis.min_angle, axis.max_angle
        self.speed, self.accel = axis.max_speed, axis.max_accel
        self.servo_accel = axis.servo_accel
        self.position = min(max(position, self.lo), self.hi)
        self.velocity = 0.0

    def stopping_point(self, accel: float | None = None) -> float:
        """Where the joint stops braking now at ``accel`` (default: its own), within limits."""
        a = self.accel if accel is None else accel
        v = self.velocity
        if math.isinf(a) or v == 0.0:
            return self.position
        return min(max(self.position + v * abs(v) / (2.0 * a), self.lo), self.hi)

    def goal(self) -> float:
        """The goal to send: the plan's position, led by the servo profile's braking distance
        when that profile is known (so the servo's own braking lands on the plan)."""
        if self.servo_accel is None:
            return self.position
        return self.stopping_point(self.servo_accel)

    def _braking_speed(self, dist: float, dt: float) -> float:
        """The largest speed v that can move for this step of ``dt`` and still stop within
        ``dist`` braking at ``accel``: v dt + v^2 / (2 a) = dist.

        Whatever the next step's length, the next speed this allows is at least v - a dt', so
        the goal never has to pass the target, even when cycles are irregular. The continuous
        sqrt(2 a dist) is too fast for stepped goals: they swing past the target and come back.

        Written as 2 d / (dt + sqrt(dt^2 + 2 d / a)), the same value without the cancellation
        of a (sqrt(...) - dt): for a tiny ``dist`` that difference rounds to 0 and the goal
        would stall a hair short of its target forever (it gives d / dt there: the last step
        lands on the target).
        """
        if dist <= 0.0:
            return 0.0
        return 2.0 * dist / (dt + math.sqrt(dt * dt + 2.0 * dist / self.accel))

    def step(self, target: float, dt: float, target_velocity: float = 0.0) -> float:
        """Advance ``dt`` seconds towards ``target`` moving at ``target_velocity`` (rad/s).

        The braking rule is applied to the motion relative to the target (where the target was
        at the step's start, by its velocity): a joint on a steadily moving target moves with
        it, one behind catches up without passing it, and a resting target (velocity 0) is
        approached exactly as a pure position goal.
        """
        if dt <= 0.0:
            return self.position
        vt = min(max(target_velocity, -self.speed), self.speed)
        behind = target - vt * dt - self.position  # the target's lead at the step's start
        reach = self._braking_speed(abs(behind), dt)
        v_want = vt + math.copysign(reach, behind)
        dv = self.accel * dt
        v = min(max(v_want, self.velocity - dv), self.velocity + dv)
        v = min(max(v, -self.speed), self.speed)
        # brake in time for the limits: never planned to arrive at a stop still moving
        v = min(v, self._braking_speed(self.hi - self.position, dt))
        v = max(v, -self._braking_speed(self.position - self.lo, dt))
        p = self.position + v * dt
        if p < self.lo or p > self.hi:
            p = min(max(p, self.lo), self.hi)
            v = (p - self.position) / dt
        self.position, self.velocity = p, v
        return p

    def hold(self) -> None:
        """Stop the plan where the last goal sent stops the servo."""
        self.position = self.goal()
        self.velocity = 0.0


class GimbalController:
    """Stateful converter of target quaternions into rate-limited joint goals (radians).

    ``roll`` None is a pan-tilt (two axes: the forward vector is reached, roll about it is the
    residual roll); an `AxisConfig` makes it a pan-tilt-roll that reaches whole orientations.
    """

    def __init__(
        self,
        pan: AxisConfig,
        tilt: AxisConfig,
        control: ControlConfig | None = None,
        start: tuple[float, ...] = (0.0, 0.0),
        roll: AxisConfig | None = None,
    ):
        self.pan_axis, self.tilt_axis, self.roll_axis = pan, tilt, roll
        self.axes = 2 if roll is None else 3
        self.control = control or ControlConfig()
        self.stats = ControllerStats()
        self.reset(*start)

    # ------------------------------------------------------------------ state

    def reset(self, pan: float, tilt: float, roll: float = 0.0) -> None:
        """Start from the joints' present angles (radians), at rest."""
        if not (math.isfinite(pan) and math.isfinite(tilt) and math.isfinite(roll)):
            pan, tilt, roll = 0.0, 0.0, 0.0
        self._pan = _AxisLimiter(self.pan_axis, pan)
        self._tilt = _AxisLimiter(self.tilt_axis, tilt)
        self._roll = None if self.roll_axis is None else _AxisLimiter(self.roll_axis, roll)
        self.flipped = abs(self._tilt.position) > HALF_PI
        self.locked = False
        self._hold_pan = self._pan.position
        self._clamped = False
        p, t, r = self._pan.position, self._tilt.position, self._roll_position()
        self._last = Goal(p, t, flipped=self.flipped, roll=r, ref_pan=p, ref_tilt=t, ref_roll=r)

    def _roll_position(self) -> float:
        return 0.0 if self._roll is None else self._roll.position

    @property
    def goal(self) -> Goal:
        """The last goal handed out."""
        return self._last

    def hold(self) -> Goal:
        """Keep the last goal (e.g. while the IMU stalls); the plan stops where it stops the
        servos, at rest."""
        for limiter in self._limiters():
            limiter.hold()
        self._last = self._last._replace(
            ref_pan=self._pan.position, ref_tilt=self._tilt.position, ref_roll=self._roll_position()
        )
        return self._last

    def _limiters(self) -> list[_AxisLimiter]:
        return [self._pan, self._tilt] + ([] if self._roll is None else [self._roll])

    # ------------------------------------------------------------------ solving

    def solve(self, q) -> tuple[float, float, float, bool, bool] | None:
        """Instantaneous inverse kinematics with lock, branch choice, unwrap and clamping.

        Returns (pan, tilt, roll, clamped, flipped) in radians (roll 0 on a pan-tilt), or None
        for an unusable target. Updates the lock and branch state; no rate limit.
        """
        q = _unit(q)
        if q is None:
            return None
        f = forward_components(*q)
        # distance of the yaw-pitch-roll pitch (= -tilt) from +-90 deg, pi/2 - |tilt|: the
        # core's gimbal_margin(q, "ZYX"), from the forward vector already at hand
        margin = math.atan2(math.hypot(f[0], f[1]), abs(f[2]))
        c = self.control
        if self.locked:
            if margin > LOCK_EXIT_FACTOR * c.lock_margin:
                self.locked = False
        elif margin < c.lock_margin:
            self.locked = True
            self._hold_pan = self._pan.stopping_point()
            self.stats.lock_events += 1
            self.stats.events.append(
                f"gimbal lock: tilt within {math.degrees(margin):.1f} deg of 90"
            )
        if self.locked:
            return self._solve_locked(q, f)
        return self._solve_free(q, f)

    def _tilt_in_plane(self, f, pan: float) -> tuple[float, bool]:
        """Tilt (clamped, and whether it was) pointing closest to f in the plane of ``pan``."""
        fx, fy, fz = f
        tilt = math.atan2(fz, fx * math.cos(pan) + fy * math.sin(pan))
        if not self.control.allow_flip and abs(tilt) > HALF_PI:
            tilt = math.copysign(HALF_PI, tilt)
        tilt_c = min(max(tilt, self.tilt_axis.min_angle), self.tilt_axis.max_angle)
        return tilt_c, abs(tilt_c - tilt) > LIMIT_SLACK

    def _solve_locked(self, q, f):
        """Pan held at the lock; tilt in the held pan's vertical plane (through 90 degrees and
        beyond it if the limits allow); roll takes up the turn about the vertical, and where
        roll's limits stop it, pan moves by what is left."""
        pan = self._hold_pan
        tilt, clamped = self._tilt_in_plane(f, pan)
        # the solution label is left alone while locked (tilt wanders across 90 degrees
        # continuously there); it is settled by the choice made when the lock ends
        flipped = abs(tilt) > HALF_PI
        if self._roll is None:
            return pan, tilt, 0.0, clamped, flipped
        r0 = self._roll.position
        lo, hi = self.roll_axis.min_angle, self.roll_axis.max_angle
        wanted = roll_components(q, pan, tilt)
        wanted = wanted + TWO_PI * round((r0 - wanted) / TWO_PI)
        roll, roll_clamped = min(
            reach_options(wanted, r0, lo, hi, self.control.tolerance),
            key=lambda o: (self._miss(q, pan, tilt, o[0]), abs(o[0] - r0)),
        )
        if roll_clamped:
            # at +90 only pan + roll matters (pan - roll at -90): pan takes the rest
            side = 1.0 if math.sin(tilt) >= 0.0 else -1.0
            pan2, pan_clamped = unwrap_within(
                pan + side * (wanted - roll),
                pan,
                self.pan_axis.min_angle,
                self.pan_axis.max_angle,
            )
            tilt2, tilt2_clamped = self._tilt_in_plane(f, pan2)
            roll2, roll2_clamped = unwrap_within(roll_components(q, pan2, tilt2), r0, lo, hi)
            if self._miss(q, pan2, tilt2, roll2) < self._miss(q, pan, tilt, roll):
                pan, tilt, roll = pan2, tilt2, roll2
                clamped = pan_clamped or tilt2_clamped
                roll_clamped = roll2_clamped
        return pan, tilt, roll, clamped or roll_clamped, abs(tilt) > HALF_PI

    def _miss(self, q, pan: float, tilt: float, roll: float) -> float:
        """Angle (radians) by which joints (pan, tilt, roll) miss target q: the whole
        orientation on three axes, the forward vector on two."""
        if self._roll is None:
            ct = math.cos(tilt)
            g = (ct * math.cos(pan), ct * math.sin(pan), math.sin(tilt))
            return angle_between(forward_components(*q), g)
        return quat_angle_components(quat_components_from_joints(pan, tilt, roll), q)

    def _solve_free(self, q, f):
        """Outside the lock: the direct and the over-the-top solution, each unwrapped within
        the limits, the cheapest in joint travel (with clamping and switching penalties)."""
        c = self.control
        fx, fy, fz = f
        p0, t0 = self._pan.position, self._tilt.position
        pan_d = math.atan2(fy, fx)
        tilt_d = math.atan2(fz, math.hypot(fx, fy))
        roll_d = roll_components(q, pan_d, tilt_d) if self._roll is not None else 0.0
        tilt_lo, tilt_hi = self.tilt_axis.min_angle, self.tilt_axis.max_angle
        candidates = [(False, pan_d, tilt_d, roll_d)]
        # the flipped solution only exists where the tilt limits reach beyond 90 degrees
        if c.allow_flip and (tilt_hi > HALF_PI if tilt_d >= 0.0 else tilt_lo < -HALF_PI):
            candidates.append(
                (True, pan_d + math.pi, math.copysign(math.pi, tilt_d) - tilt_d, roll_d + math.pi)
            )
        clamp_weight = math.pi / max(c.flip_hysteresis, math.radians(1.0))
        best = None
        for flipped, pan_c, tilt_c, roll_c in candidates:
            for pan_u, pan_clamped in reach_options(
                pan_c, p0, self.pan_axis.min_angle, self.pan_axis.max_angle, c.tolerance
            ):
                tilt_u = min(max(tilt_c, tilt_lo), tilt_hi)
                clamped = pan_clamped or abs(tilt_u - tilt_c) > LIMIT_SLACK
                for roll_u, roll_clamped in self._roll_options(q, pan_u, tilt_u, roll_c, clamped):
                    missed = clamped or roll_clamped
                    error = self._miss(q, pan_u, tilt_u, roll_u) if missed else 0.0
                    travel = max(abs(pan_u - p0), abs(tilt_u - t0))
                    if self._roll is not None:
                        travel = max(travel, abs(roll_u - self._roll.position))
                    # missing the target by the hysteresis because of a limit weighs as much
                    # as a half-turn of travel, so a solution that reaches the target wins
                    cost = travel + clamp_weight * error
                    if flipped != self.flipped:
                        cost += c.flip_hysteresis
                    if best is None or cost < best[0]:
                        best = (cost, pan_u, tilt_u, roll_u, missed, flipped)
        _, pan, tilt, roll, clamped, flipped = best
        self._note_branch(flipped)
        return pan, tilt, roll, clamped, flipped

    def _roll_options(self, q, pan: float, tilt: float, roll: float, clamped: bool):
        """Roll values to weigh with (pan, tilt): none to weigh on a pan-tilt; where pan or tilt
        is clamped, the roll that comes closest from there."""
        if self._roll is None:
            return ((0.0, False),)
        if clamped:
            roll = roll_components(q, pan, tilt)
        axis = self.roll_axis
        return reach_options(
            roll, self._roll.position, axis.min_angle, axis.max_angle, self.control.tolerance
        )

    def _note_branch(self, flipped: bool) -> None:
        if flipped != self.flipped:
            self.flipped = flipped
            self.stats.flips += 1
            what = "over the top (pan + 180, tilt mirrored)" if flipped else "direct"
            self.stats.events.append(f"solution switched to {what}")

    def joint_rates(self, q, rate, solved) -> tuple[float, float, float]:
        """Joint velocities (rad/s) that follow target q turning at base-frame ``rate``
        (rad/s), on the solution ``solved`` (from `solve`): a finite difference over
        `RATE_STEP` on the same branch and lock decision. A joint held (pan in the lock) or
        stopped at a limit the rate pushes it against gets 0."""
        pan, tilt, roll, _, flipped = solved
        q = _unit(q)
        try:
            rate = tuple(float(c) for c in rate)
            if q is None or len(rate) != 3 or not all(math.isfinite(c) for c in rate):
                return 0.0, 0.0, 0.0
            ahead = rotate_by_rate(q, rate, RATE_STEP)
            fh = forward_components(*ahead)
        except (TypeError, ValueError, ZeroDivisionError):
            return 0.0, 0.0, 0.0
        if self.locked:
            pan_h = pan
            tilt_h = math.atan2(fh[2], fh[0] * math.cos(pan) + fh[1] * math.sin(pan))
        else:
            pan_h = math.atan2(fh[1], fh[0])
            tilt_h = math.atan2(fh[2], math.hypot(fh[0], fh[1]))
            if flipped:
                pan_h += math.pi
                tilt_h = math.copysign(math.pi, tilt) - tilt_h
        roll_h = roll_components(ahead, pan_h, tilt_h) if self._roll is not None else roll
        rates = []
        for limiter, now, later in zip(
            self._limiters(), (pan, tilt, roll), (pan_h, tilt_h, roll_h), strict=False
        ):
            v = _wrap(later - now) / RATE_STEP
            if (now >= limiter.hi - LIMIT_SLACK and v > 0) or (
                now <= limiter.lo + LIMIT_SLACK and v < 0
            ):
                v = 0.0
            rates.append(min(max(v, -limiter.speed), limiter.speed))
        while len(rates) < 3:
            rates.append(0.0)
        return rates[0], rates[1], rates[2]

    # ------------------------------------------------------------------ stepping

    def step(self, q, dt: float, rate=None) -> Goal:
        """Advance by ``dt`` seconds towards target ``q`` (w, x, y, z); return the new goal.

        ``rate``: the target's angular velocity (rad/s, base frame, 3 floats) when known, so
        the joints follow its motion without lag; None for a resting target.
        """
        solved = self.solve(q)
        if solved is None:
            return self.refuse()
        self.stats.cycles += 1
        pan_t, tilt_t, roll_t, clamped, flipped = solved
        rates = (0.0, 0.0, 0.0) if rate is None else self.joint_rates(q, rate, solved)
        if not math.isfinite(dt) or dt < 0.0:
            dt = 0.0
        dt = min(dt, MAX_DT)
        self._pan.step(pan_t, dt, rates[0])
        self._tilt.step(tilt_t, dt, rates[1])
        if self._roll is not None:
            self._roll.step(roll_t, dt, rates[2])
        goals = []
        for limiter in self._limiters():
            # belt and braces: a goal outside the limits is never handed out
            goals.append(min(max(limiter.goal(), limiter.lo), limiter.hi))
        if clamped:
            self.stats.clamped_cycles += 1
            if not self._clamped:
                self.stats.clamp_events += 1
                self.stats.events.append("target beyond a joint limit: goal clamped to the limit")
        self._clamped = clamped
        if self.locked:
            self.stats.locked_cycles += 1
        self._last = Goal(
            goals[0],
            goals[1],
            self.locked,
            flipped,
            clamped,
            False,
            pan_t,
            tilt_t,
            goals[2] if len(goals) > 2 else 0.0,
            roll_t,
            self._pan.position,
            self._tilt.position,
            self._roll_position(),
        )
        return self._last

    def refuse(self) -> Goal:
        """A cycle whose target is unusable (zero, NaN, infinite): hold the previous goal and
        count the refusal."""
        self.stats.cycles += 1
        self.stats.refused += 1
        self.hold()
        self._last = self._last._replace(locked=self.locked, clamped=False, refused=True)
        return self._last

    def take_events(self) -> list[str]:
        """Events (lock, flip, clamp) since the last call, oldest first."""
        events, self.stats.events = self.stats.events, []
        return events


#: The two-axis name of the controller (it drives three axes when given a roll axis).
PanTiltController = GimbalController
