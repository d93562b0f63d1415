"""The gimbal file: a TOML description of a Dynamixel pan-tilt or pan-tilt-roll (read with tomllib).

People type degrees, so the file holds degrees (keys ending in ``_deg``, ``_deg_s``,
``_deg_s2``); the loaded `GimbalConfig` holds radians. Every key has a default, so an empty
file (or no file) describes the default rig: pan = servo ID 1, tilt = servo ID 2, Protocol 2.0
at 1 Mbps, direction +1, no centre offset. A ``[roll]`` table (even an empty one) makes the rig a
three-axis pan-tilt-roll: roll = servo ID 3 unless it says otherwise, about the camera's +X
(see `orientbridge.gimbal.kinematics`). An X-series servo sees
raw = 2048 + angle * 4096 / (2 pi) (other models use their own centre and resolution; the bus
converts). Joint angle -> servo shaft angle is ``direction * joint + centre_offset``.

See ``examples/gimbal.toml`` for every key with its default and meaning.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

__all__ = ["AxisConfig", "ConfigError", "ControlConfig", "GimbalConfig", "load_config"]

_PROTOCOLS = (1.0, 2.0)


class ConfigError(ValueError):
    """A gimbal file that cannot be used; the message names the key and what to write instead."""


@dataclass(frozen=True)
class AxisConfig:
    """One joint (pan, tilt or roll) and its servo. Angles in radians, rates in rad/s."""

    name: str
    id: int
    model: str | None = None
    direction: int = 1
    centre_offset: float = 0.0
    min_angle: float = -math.pi
    max_angle: float = math.pi
    max_speed: float = math.radians(180.0)
    max_accel: float = math.radians(720.0)
    #: the acceleration of the servo's own profile (rad/s^2) once the rig has set it up: the
    #: controller then sends each goal where that profile, braking, lands on the joint's planned
    #: motion (see `orientbridge.gimbal.controller`). None: not known (goals are the plan
    #: itself); inf: the servo has no profile acceleration (it changes speed at once)
    servo_accel: float | None = None

    def to_servo(self, joint: float) -> float:
        """Servo shaft angle (radians, 0 at the model's centre) for this joint angle."""
        return self.direction * joint + self.centre_offset

    def from_servo(self, servo: float) -> float:
        """Joint angle (radians) for this servo shaft angle."""
        return (servo - self.centre_offset) * self.direction

    def servo_limits(self) -> tuple[float, float]:
        """(min, max) servo shaft angles (radians) that the joint limits map to."""
        a, b = self.to_servo(self.min_angle), self.to_servo(self.max_angle)
        return (a, b) if a <= b else (b, a)


@dataclass(frozen=True)
class ControlConfig:
    """Controller and loop settings. Angles in radians, times in seconds."""

    lock_margin: float = math.radians(5.0)
    flip_hysteresis: float = math.radians(10.0)
    allow_flip: bool = True
    smoothing: float = 0.05
    stall_timeout: float = 0.5
    watchdog: float = 0.1
    tolerance: float = math.radians(1.0)
    min_rate_hz: float = 50.0
    error_check_s: float = 0.25
    #: follow: predict the target to the moment each goal takes effect (IMU rate, see
    #: `orientbridge.gimbal.predict`), and send its joint rates to the controller
    predict: bool = True
    #: follow: time from an IMU measurement to its frame's arrival (wire time + device filter)
    imu_latency: float = 0.0
    #: follow: extra look-ahead for the servos' own response (their position loop's lag)
    lead: float = 0.0
    #: follow: a servo that answers no read for this long ends the loop (a missed read or
    #: write before that only skips its cycle's use)
    servo_timeout: float = 0.5


#: the roll joint's defaults: servo ID 3, a full turn of travel
DEFAULT_ROLL = AxisConfig("roll", 3)


@dataclass(frozen=True)
class GimbalConfig:
    """A whole rig: bus settings, the axes (``roll`` None on a pan-tilt), the IMU mount and
    control settings.

    ``mount`` (w, x, y, z) rotates the IMU's frame into the gimbal base frame. In follow mode
    that is the IMU's reference (world) frame, and the target is ``mount * q_imu``; in
    stabilize mode the IMU is fixed to the base and it is the IMU's body frame, so the base's
    orientation in the world is ``q_imu * mount^-1`` (see `orientbridge.gimbal.stabilize`).
    """

    port: str | None = None
    baudrate: int = 1_000_000
    protocol: float = 2.0
    pan: AxisConfig = field(default_factory=lambda: AxisConfig("pan", 1))
    tilt: AxisConfig = field(
        default_factory=lambda: AxisConfig("tilt", 2, min_angle=-math.pi / 2, max_angle=math.pi / 2)
    )
    mount: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    control: ControlConfig = field(default_factory=ControlConfig)
    source: str = "<defaults>"
    roll: AxisConfig | None = None

    @property
    def axes(self) -> tuple[AxisConfig, ...]:
        """(pan, tilt) or (pan, tilt, roll)."""
        return (self.pan, self.tilt) if self.roll is None else (self.pan, self.tilt, self.roll)

    @property
    def ids(self) -> tuple[int, ...]:
        """The servo IDs, in the order of `axes`."""
        return tuple(axis.id for axis in self.axes)

    def with_port(self, port: str | None) -> GimbalConfig:
        """A copy with ``port`` set (a command-line --servo-port wins over the file)."""
        return self if port is None else replace(self, port=port)


# --------------------------------------------------------------------------- parsing

_AXIS_KEYS = {
    "id": "servo ID, 0..252",
    "model": 'model name, e.g. "XM430-W350" (detected by ping when absent)',
    "direction": "+1 or -1",
    "centre_offset_deg": "servo angle at joint zero, degrees",
    "min_deg": "lower joint limit, degrees",
    "max_deg": "upper joint limit, degrees",
    "max_speed_deg_s": "fastest joint speed, degrees/s",
    "max_accel_deg_s2": "largest joint acceleration, degrees/s^2",
}
_BUS_KEYS = {"port": "pyserial URL or device", "baudrate": "bits/s", "protocol": "1.0 or 2.0"}
_MOUNT_KEYS = {
    "quat": "[w, x, y, z] from the IMU reference frame to the gimbal base",
    "euler_seq": 'Euler sequence such as "ZYX" (with euler_deg)',
    "euler_deg": "three angles in degrees (with euler_seq)",
}
_CONTROL_KEYS = {
    "lock_margin_deg": "hold pan when |tilt| is this close to 90 degrees",
    "flip_hysteresis_deg": "how much shorter the other solution must be before switching",
    "allow_flip": "true/false: may tilt go over the top (beyond 90 deg) when limits allow",
    "smoothing_s": "follow: noise filter time constant (no lag on steady motion), s (0 = none)",
    "stall_timeout_s": "hold after this long without IMU samples, seconds",
    "watchdog_ms": "Dynamixel bus watchdog, milliseconds (20 ms steps, 0 = off)",
    "tolerance_deg": "goto --wait: pointing error accepted as arrived, degrees",
    "min_rate_hz": "follow: lowest command rate while waiting for samples, Hz",
    "error_check_s": "follow: read hardware error status this often, seconds",
    "predict": "true/false: follow predicts the target to when each goal takes effect",
    "imu_latency_ms": "follow: IMU measurement to frame arrival (wire time + filter), ms",
    "lead_ms": "follow: extra look-ahead for the servos' own response, ms",
    "servo_timeout_s": "follow: end when a servo has answered no read for this long, seconds",
}
_SECTIONS = {
    "bus": _BUS_KEYS,
    "pan": _AXIS_KEYS,
    "tilt": _AXIS_KEYS,
    "roll": _AXIS_KEYS,
    "mount": _MOUNT_KEYS,
}
_SECTIONS["control"] = _CONTROL_KEYS


def _number(where: str, value, *, positive=False, nonnegative=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where} must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise ConfigError(f"{where} must be >= 0, got {value!r}")
    return float(value)


def _check_keys(where: str, table: dict, allowed: dict[str, str]) -> None:
    for key in table:
        if key not in allowed:
            known = ", ".join(f"{k} ({v})" for k, v in allowed.items())
            raise ConfigError(f"unknown key {where}.{key}; known keys are: {known}")


def _known_model(name: str, model: str) -> str:
    """The model name if orientbridge knows it (its control table); ConfigError otherwise."""
    from orientbridge.dynamixel.models import get_model

    try:
        return get_model(model).name
    except KeyError as exc:
        raise ConfigError(
            f"{name}.model: {exc.args[0]}; fix the name or leave model out to detect it by ping"
        ) from None


def _axis(name: str, table: dict, default: AxisConfig) -> AxisConfig:
    _check_keys(name, table, _AXIS_KEYS)
    values = {}
    if "id" in table:
        dxl_id = table["id"]
        if isinstance(dxl_id, bool) or not isinstance(dxl_id, int) or not 0 <= dxl_id <= 252:
            raise ConfigError(f"{name}.id must be an integer servo ID 0..252, got {dxl_id!r}")
        values["id"] = dxl_id
    if "model" in table:
        if not isinstance(table["model"], str) or not table["model"]:
            raise ConfigError(f'{name}.model must be a model name such as "XM430-W350"')
        values["model"] = _known_model(name, table["model"])
    if "direction" in table:
        if table["direction"] not in (1, -1) or isinstance(table["direction"], bool):
            raise ConfigError(f"{name}.direction must be 1 or -1, got {table['direction']!r}")
        values["direction"] = int(table["direction"])
    if "centre_offset_deg" in table:
        off = _number(f"{name}.centre_offset_deg", table["centre_offset_deg"])
        values["centre_offset"] = math.radians(off)
    for key, attr in (("min_deg", "min_angle"), ("max_deg", "max_angle")):
        if key in table:
            values[attr] = math.radians(_number(f"{name}.{key}", table[key]))
    if "max_speed_deg_s" in table:
        speed = _number(f"{name}.max_speed_deg_s", table["max_speed_deg_s"], positive=True)
        values["max_speed"] = math.radians(speed)
    if "max_accel_deg_s2" in table:
        accel = _number(f"{name}.max_accel_deg_s2", table["max_accel_deg_s2"], positive=True)
        values["max_accel"] = math.radians(accel)
    axis = replace(default, **values)
    lo, hi = math.degrees(axis.min_angle), math.degrees(axis.max_angle)
    if not lo < hi:
        raise ConfigError(f"{name}.min_deg ({lo:g}) must be below {name}.max_deg ({hi:g})")
    span = 180.0 if name == "tilt" else 360.0
    if lo < -span - 1e-9 or hi > span + 1e-9:
        raise ConfigError(
            f"{name} limits [{lo:g}, {hi:g}] deg reach beyond +-{span:g} deg; "
            f"a {name} joint limit must lie within [-{span:g}, {span:g}]"
        )
    return axis


def _mount(table: dict) -> tuple[float, float, float, float]:
    _check_keys("mount", table, _MOUNT_KEYS)
    if "quat" in table and ("euler_seq" in table or "euler_deg" in table):
        raise ConfigError(
            "mount: give either quat = [w, x, y, z] or euler_seq + euler_deg, not both"
        )
    if "quat" in table:
        q = table["quat"]
        if not isinstance(q, list) or len(q) != 4:
            raise ConfigError(f"mount.quat must be a list [w, x, y, z], got {q!r}")
        q = [_number("mount.quat entry", c) for c in q]
        n = math.sqrt(sum(c * c for c in q))
        if n < 1e-9:
            raise ConfigError("mount.quat is zero; write [1, 0, 0, 0] for no mount rotation")
        return tuple(c / n for c in q)
    if "euler_seq" in table or "euler_deg" in table:
        seq, angles = table.get("euler_seq"), table.get("euler_deg")
        if not isinstance(seq, str) or not isinstance(angles, list) or len(angles) != 3:
            raise ConfigError(
                'mount needs both euler_seq (e.g. "ZYX") and euler_deg (three angles in degrees)'
            )
        angles = [_number("mount.euler_deg entry", a) for a in angles]
        from orientbridge.rotation import euler_to_quat

        try:
            q = euler_to_quat(seq, angles, degrees=True)
        except ValueError as exc:
            raise ConfigError(f"mount.euler_seq: {exc}") from None
        return tuple(float(c) for c in q)
    return (1.0, 0.0, 0.0, 0.0)


def _control(table: dict) -> ControlConfig:
    _check_keys("control", table, _CONTROL_KEYS)
    c = ControlConfig()
    values = {}
    if "lock_margin_deg" in table:
        m = _number("control.lock_margin_deg", table["lock_margin_deg"], nonnegative=True)
        if m >= 45.0:
            raise ConfigError(f"control.lock_margin_deg must be below 45 degrees, got {m:g}")
        values["lock_margin"] = math.radians(m)
    if "flip_hysteresis_deg" in table:
        h = _number("control.flip_hysteresis_deg", table["flip_hysteresis_deg"], nonnegative=True)
        values["flip_hysteresis"] = math.radians(h)
    if "allow_flip" in table:
        if not isinstance(table["allow_flip"], bool):
            raise ConfigError("control.allow_flip must be true or false")
        values["allow_flip"] = table["allow_flip"]
    if "smoothing_s" in table:
        values["smoothing"] = _number("control.smoothing_s", table["smoothing_s"], nonnegative=True)
    if "stall_timeout_s" in table:
        values["stall_timeout"] = _number(
            "control.stall_timeout_s", table["stall_timeout_s"], positive=True
        )
    if "watchdog_ms" in table:
        ms = _number("control.watchdog_ms", table["watchdog_ms"], nonnegative=True)
        if ms > 127 * 20:
            raise ConfigError(f"control.watchdog_ms is at most 2540 (127 x 20 ms), got {ms:g}")
        values["watchdog"] = ms / 1000.0
    if "tolerance_deg" in table:
        tol = _number("control.tolerance_deg", table["tolerance_deg"], positive=True)
        values["tolerance"] = math.radians(tol)
    if "min_rate_hz" in table:
        values["min_rate_hz"] = _number("control.min_rate_hz", table["min_rate_hz"], positive=True)
    if "error_check_s" in table:
        values["error_check_s"] = _number(
            "control.error_check_s", table["error_check_s"], positive=True
        )
    if "servo_timeout_s" in table:
        values["servo_timeout"] = _number(
            "control.servo_timeout_s", table["servo_timeout_s"], positive=True
        )
    if "predict" in table:
        if not isinstance(table["predict"], bool):
            raise ConfigError("control.predict must be true or false")
        values["predict"] = table["predict"]
    for key, attr in (("imu_latency_ms", "imu_latency"), ("lead_ms", "lead")):
        if key in table:
            ms = _number(f"control.{key}", table[key], nonnegative=True)
            if ms > 100:
                raise ConfigError(
                    f"control.{key} must be at most 100 ms (a prediction reaches no further), "
                    f"got {ms:g}"
                )
            values[attr] = ms / 1000.0
    return replace(c, **values)


def parse_config(data: dict, source: str = "<string>") -> GimbalConfig:
    """Build a validated `GimbalConfig` from a parsed TOML document."""
    try:
        return _parse(data, source)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _parse(data: dict, source: str) -> GimbalConfig:
    for section, value in data.items():
        if section not in _SECTIONS:
            raise ConfigError(
                f"unknown section [{section}]; sections are [{'], ['.join(_SECTIONS)}]"
            )
        if not isinstance(value, dict):
            raise ConfigError(f"{section} must be a table: write [{section}] on its own line")
    default = GimbalConfig()
    bus = data.get("bus", {})
    _check_keys("bus", bus, _BUS_KEYS)
    port = bus.get("port")
    if port is not None and (not isinstance(port, str) or not port):
        raise ConfigError(f'bus.port must be a string such as "/dev/ttyUSB0", got {port!r}')
    baudrate = bus.get("baudrate", default.baudrate)
    if isinstance(baudrate, bool) or not isinstance(baudrate, int) or baudrate <= 0:
        raise ConfigError(
            f"bus.baudrate must be a positive integer such as 1000000, got {baudrate!r}"
        )
    protocol = bus.get("protocol", default.protocol)
    if isinstance(protocol, bool) or protocol not in _PROTOCOLS:
        raise ConfigError(f"bus.protocol must be 1.0 or 2.0, got {protocol!r}")
    pan = _axis("pan", data.get("pan", {}), default.pan)
    tilt = _axis("tilt", data.get("tilt", {}), default.tilt)
    roll = _axis("roll", data["roll"], DEFAULT_ROLL) if "roll" in data else None
    axes = [pan, tilt] + ([] if roll is None else [roll])
    for i, a in enumerate(axes):
        for b in axes[i + 1 :]:
            if a.id == b.id:
                implied = "" if b.name != "roll" or "id" in data["roll"] else " (the default)"
                raise ConfigError(
                    f"{a.name}.id and {b.name}.id{implied} are both {a.id}; give each servo "
                    f"its own ID, e.g. [{b.name}] id = {_free_id(axes)}"
                )
    return GimbalConfig(
        port=port,
        baudrate=baudrate,
        protocol=float(protocol),
        pan=pan,
        tilt=tilt,
        mount=_mount(data.get("mount", {})),
        control=_control(data.get("control", {})),
        source=source,
        roll=roll,
    )


def _free_id(axes) -> int:
    """The lowest servo ID that none of ``axes`` uses (for the refusal's example)."""
    used = {a.id for a in axes}
    return next(i for i in range(1, 253) if i not in used)


def load_config(path: str | Path | None) -> GimbalConfig:
    """Read and validate a gimbal file; ``None`` gives the defaults."""
    if path is None:
        return GimbalConfig()
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(
            f"gimbal file {path} not found; pass an existing TOML file "
            "(see examples/gimbal.toml) or leave out --config for the defaults"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    return parse_config(data, str(path))
