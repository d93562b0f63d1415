"""The gimbal side of the view: the page's target drives the gimbal through the follow loop.

Two modes. ``page`` (the default): the target (w, x, y, z, gimbal base frame, no IMU mount)
comes from the page's ArcBall drags and is fed to the gimbal's own `FollowLoop` as a resting
target every cycle (the drag's whole orientation: a pan-tilt-roll reaches it, a pan-tilt points
along it). ``imu``: the loop gets the IMU's newest sample instead and follows it
exactly as `orientbridge follow` does (mount, frames, stall hold). Either way the view obeys the
limits, rate limits, lock/flip policy, watchdog and fault handling of `follow`. Before the first
target the gimbal holds where it is. Torque goes off when the drive stops.
"""

from __future__ import annotations

import contextlib
import math
import threading

from orientbridge.gimbal.follow import FollowLoop
from orientbridge.gimbal.kinematics import joints_from_quat, quat_from_joints
from orientbridge.protocols import Sample
from orientbridge.view.state import LiveState

__all__ = ["GimbalDrive"]


MODES = ("page", "imu")


class _TargetSource:
    """A `FollowLoop` reader: the page's current target (``page`` mode), or the IMU's newest
    sample when one arrived since the last read (``imu`` mode, via ``imu.latest_sample``)."""

    def __init__(self, imu=None):
        self._lock = threading.Lock()
        self._changed = threading.Event()
        self.imu = imu
        self.mode = "page"
        self.target: tuple[float, float, float, float] | None = None
        self._imu_count = -1

    def set(self, q) -> None:
        with self._lock:
            self.target = tuple(q)
            self.mode = "page"
        self._changed.set()

    def set_mode(self, mode: str, hold=None) -> None:
        """Switch to ``mode``; back in ``page`` mode the target becomes ``hold`` (if given)."""
        with self._lock:
            self.mode = mode
            if mode == "page" and hold is not None:
                self.target = tuple(hold)
            self._imu_count = -1
        self._changed.set()

    def stall_text(self, timeout: float, samples: int) -> str | None:
        """Page mode waits for a drag: no stall. In IMU mode, what the IMU's reader advises."""
        if self.mode != "imu":
            return None
        from orientbridge.gimbal.follow import stall_text

        return stall_text(getattr(self.imu, "reader", None), timeout, samples)

    def read(self, timeout: float) -> list[Sample]:
        self._changed.wait(timeout)
        self._changed.clear()
        with self._lock:
            if self.mode == "imu":
                count, sample = self.imu.samples, self.imu.latest_sample
                if sample is None or count == self._imu_count:
                    return []  # no new sample: the loop's stall policy applies
                self._imu_count = count
                return [sample]
            q = self.target
        return [] if q is None else [Sample(protocol="view", q=q, t_ns=0)]


class _PageLoop(FollowLoop):
    def target_from_sample(self, sample):
        if sample.protocol == "view":
            return sample.q  # the page's target is in the base frame: no IMU mount
        return super().target_from_sample(sample)

    def observe(self, samples, now: float) -> bool:
        page = [s for s in samples if s.protocol == "view"]
        if not page:
            return super().observe(samples, now)
        # a drag's target is where to go, not a measurement in motion: nothing to predict
        try:
            self.tracker.hold_at(page[-1].q, now)
        except (TypeError, ValueError, ZeroDivisionError):
            return False
        return True


def _deg(value):
    return None if value is None else math.degrees(value)


def _joint_values(prefix: str, joints) -> dict:
    """``{prefix_pan_deg: ..., prefix_tilt_deg: ..., prefix_roll_deg: ...}`` (roll on three
    axes only)."""
    names = ("pan", "tilt", "roll")
    return {f"{prefix}_{n}_deg": _deg(v) for n, v in zip(names, joints, strict=False)}


class GimbalDrive:
    """Run the pan-tilt of ``config`` on the open ``bus`` in a thread; publish ``state.gimbal``."""

    def __init__(self, bus, config, state: LiveState, *, imu=None, recover: bool = False):
        from orientbridge.gimbal.rig import GimbalRig

        self.bus = bus
        self.config = config
        self.state = state
        self.rig = GimbalRig(bus, config)
        self.source = _TargetSource(imu)
        self.loop = _PageLoop(self.source, self.rig, config, recover=recover)
        self._stop = threading.Event()
        # one at a time: a target (or mode) and what the page is told of it, so two tabs
        # posting at once, or the drive thread's IMU target, cannot interleave the two
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="view-gimbal", daemon=True)
        self.error: str | None = None
        state.update(
            "gimbal",
            {
                "status": "starting",
                "port": config.port,
                "target": None,
                "mode": "page",
                "can_follow_imu": imu is not None,
            },
        )

    # ------------------------------------------------------------------ control

    def start(self) -> None:
        """Set the servos up and switch torque on (in this thread), then cycle in a thread."""
        self.loop.start()
        goal = self.loop.controller.goal
        self.state.update(
            "gimbal",
            {
                "status": "holding",
                "axes": len(self.rig.axes),
                "limits_deg": {
                    axis.name: [math.degrees(axis.min_angle), math.degrees(axis.max_angle)]
                    for axis in self.rig.axes
                },
                "present_q": [float(c) for c in quat_from_joints(goal.pan, goal.tilt, goal.roll)],
                "notes": list(self.rig.notes),
            },
        )
        self._thread.start()

    def set_target(self, q) -> dict:
        """Make unit quaternion ``q`` the target; returns what the page is told."""
        if self.error is not None:
            raise RuntimeError(self.error)
        joints = joints_from_quat(tuple(q), axes=len(self.rig.axes))
        with self._lock:
            self.source.set(q)
            self.state.update(
                "gimbal", {"target": list(q), **_joint_values("target", joints), "mode": "page"}
            )
        reply = {"target": list(q)}
        reply.update(
            {
                f"{n}_deg": math.degrees(v)
                for n, v in zip(("pan", "tilt", "roll"), joints, strict=False)
            }
        )
        return reply

    def set_mode(self, mode: str) -> dict:
        """``"imu"``: follow the IMU; ``"page"``: hold the present target until the next drag."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        if mode == "imu" and self.source.imu is None:
            raise RuntimeError("no IMU feed to follow")
        if self.error is not None:
            raise RuntimeError(self.error)
        with self._lock:
            hold = self.loop.tracker.q if mode == "page" else None
            self.source.set_mode(mode, hold)
            values = {"mode": mode}
            if hold is not None:
                joints = joints_from_quat(tuple(hold), axes=len(self.rig.axes))
                values.update(target=list(hold), **_joint_values("target", joints))
            self.state.update("gimbal", values)
        return {"mode": mode}

    def stop(self, timeout: float = 2.0) -> None:
        """Stop cycling, then torque off."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)
        try:
            if self.loop.started:
                self.loop.close()
            elif self.rig.torque_on:  # set-up failed half-way
                self.rig.release()
        except Exception as exc:  # the bus may be what failed
            self.error = f"could not switch torque off: {exc}"
        self.state.update("gimbal", {"status": "stopped, torque off", "torque": False})

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # ------------------------------------------------------------------ thread

    def _run(self) -> None:
        try:
            self.loop.run(on_cycle=self._publish, should_stop=self._stop.is_set)
        except Exception as exc:  # a servo fault without --recover, a bus that died
            self.error = f"gimbal stopped: {exc}"
            self.state.update("gimbal", {"status": self.error})
            with contextlib.suppress(Exception):  # torque off as far as the bus still allows
                self.loop.close()
            self.state.update("gimbal", {"torque": False})

    def _publish(self, status) -> None:
        with self._lock:  # the mode read here is still the mode when the target is shown
            self._publish_locked(status)

    def _publish_locked(self, status) -> None:
        goal = status.goal
        pan, tilt, roll = status.present_pan, status.present_tilt, status.present_roll
        three = len(self.rig.axes) == 3
        following_imu = self.source.mode == "imu"
        if following_imu:
            what = "IMU stalled: holding" if status.stalled else "following the IMU"
        else:
            what = "following the page's target" if self.source.target else "holding"
        values = {
            "status": what,
            "torque": self.rig.torque_on,
            **_joint_values("goal", (goal.pan, goal.tilt, goal.roll) if three else goal[:2]),
            **_joint_values("present", (pan, tilt, roll) if three else (pan, tilt)),
            "error_deg": _deg(status.error),
            "residual_roll_deg": math.degrees(status.residual_roll),
            "locked": goal.locked,
            "clamped": goal.clamped,
            "flipped": goal.flipped,
            "cycles": self.loop.report.cycles,
            "watchdog_trips": self.loop.report.watchdog_trips,
        }
        if following_imu and self.loop.tracker.q is not None:
            q = self.loop.tracker.q
            joints = joints_from_quat(tuple(q), axes=len(self.rig.axes))
            values.update(target=list(q), **_joint_values("target", joints))
        if pan is not None and tilt is not None and (roll is not None or not three):
            present = quat_from_joints(pan, tilt, roll if three else 0.0)
            values["present_q"] = [float(c) for c in present]
        if status.events:
            values["last_event"] = status.events[-1]
        self.state.update("gimbal", values)
