"""Move the gimbal to one target orientation, rate-limited, and optionally wait for arrival.

The target is in the gimbal base frame (no IMU mount applies). Goals are streamed by the same
controller the follow loop uses, so goto obeys the limits, the speed and acceleration limits
and the lock/flip policy. A pan-tilt reaches the target's direction (the roll about it is
reported as residual roll); a pan-tilt-roll reaches the whole orientation, and arrives when the
angle between the target and the orientation of the present joint positions is within
``tolerance_deg``. The bus watchdog is disarmed (and a tripped one cleared), because the
torque stays on after goto returns and no host will keep talking to the bus.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from orientbridge.gimbal.config import GimbalConfig
from orientbridge.gimbal.controller import GimbalController
from orientbridge.gimbal.kinematics import joints_error, roll_components, unit_quaternion
from orientbridge.gimbal.rig import GimbalRig, RigError

__all__ = ["GotoResult", "goto"]


@dataclass
class GotoResult:
    """Where the gimbal ended up (radians). ``error`` None when the servos did not answer: the
    pointing error on a pan-tilt, the whole orientation's on a pan-tilt-roll. ``residual_roll``
    is the roll about the forward axis the target asks beyond the final goal pose (what two
    axes cannot do; on three axes what the roll joint's limits left). ``finished``: the last
    goal of the move was sent (False when the timeout stopped the rate-limited move on its
    way: the servos stay there). ``roll`` None on a pan-tilt."""

    pan: float | None
    tilt: float | None
    error: float | None
    residual_roll: float
    reached: bool
    clamped: bool
    elapsed: float
    goal_pan: float
    goal_tilt: float
    finished: bool = True
    #: the target lies in the gimbal-lock band: pan holds, so the error stays up to the margin
    locked: bool = False
    roll: float | None = None
    three_axes: bool = False

    def lines(self) -> list[str]:
        def deg(value):
            return "n/a (no reply)" if value is None else f"{math.degrees(value) + 0.0:8.2f} deg"

        if self.three_axes:
            rows = [
                ("pan", self.pan),
                ("tilt", self.tilt),
                ("roll", self.roll),
                ("orientation error", self.error),
                ("residual roll", self.residual_roll),
            ]
            out = [f"{name:<17} {deg(value)}" for name, value in rows]
        else:
            out = [
                f"pan            {deg(self.pan)}",
                f"tilt           {deg(self.tilt)}",
                f"pointing error {deg(self.error)}",
                f"residual roll  {deg(self.residual_roll)}",
            ]
        if self.clamped:
            out.append("note: the target lies beyond a joint limit; the goal was clamped to it")
        return out


def _residual_roll(target, goal, three_axes: bool) -> float:
    roll = roll_components(target, goal.pan, goal.tilt)
    if three_axes:
        roll = (roll - goal.roll + math.pi) % (2.0 * math.pi) - math.pi
    return roll


def goto(
    rig: GimbalRig,
    config: GimbalConfig,
    q,
    *,
    wait: bool = False,
    timeout: float = 10.0,
    period: float = 0.01,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> GotoResult:
    """Drive the rig to target ``q`` (w, x, y, z, base frame); torque is left on.

    Without ``wait`` it returns once the last goal is sent (the servos' own profiles finish the
    move); with ``wait`` once the pointing error is within ``control.tolerance``, or at
    ``timeout`` seconds with ``reached = False``.
    """
    target = unit_quaternion(q)  # scaled first: 1e200 or 1e-200 entries are a rotation too
    rig.setup()
    rig.clear_watchdog()
    faults = rig.hardware_errors()
    if faults:  # such a servo keeps its torque off: the move would silently not happen
        names = {rig.pan.id: rig.pan.name, rig.tilt.id: rig.tilt.name}
        listed = "; ".join(f"{names.get(i, 'the')} servo {err}" for i, err in faults.items())
        raise RigError(
            f"{listed}: a servo with a hardware error keeps its "
            "torque off and ignores goals until it is rebooted. Remove the cause (load, heat, "
            "supply), then power the servos off and on, or run `orientbridge follow --recover`, "
            "which reboots them"
        )
    controller = GimbalController(rig.pan, rig.tilt, config.control, roll=rig.roll)
    controller.reset(*rig.present_joints())
    three = rig.roll is not None
    rig.enable(None)
    start = last = clock()
    tolerance = config.control.tolerance
    reached = False
    goal = controller.goal
    while True:
        now = clock()
        goal = controller.step(target, now - last)
        last = now
        rig.write_goal(goal)
        joints = rig.read_joints()
        settled = goal.settled
        error = joints_error(target, joints)
        if wait and error is not None and error <= tolerance and settled:
            reached = True
            break
        if not wait and settled:
            break
        if now - start >= timeout:
            break
        sleep(period)
    return GotoResult(
        joints[0],
        joints[1],
        joints_error(target, joints),
        _residual_roll(target, goal, three),
        reached,
        goal.clamped,
        clock() - start,
        goal.pan,
        goal.tilt,
        settled,
        goal.locked,
        joints[2] if three else None,
        three,
    )
