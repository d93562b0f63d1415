"""Dynamixel model data: control-table addresses, position range and units per servo model.

Protocol 2.0 models are loaded from the control-table files that the dynamixel-sdk wheel ships
(``dynamixel_easy_sdk/control_table/*.model``, tab-separated: ``[type info]`` gives the raw value
at 0 rad and the position range, ``[control table]`` gives ``address  size  name`` rows).
Protocol 1.0 models (AX-12A, MX-28 with the 1.0 firmware) are not in the SDK's data (its
``mx_28.model`` is the MX-28(2.0) table), so they are written here from the ROBOTIS e-Manual.
What we add to the SDK's data is collected in ``ADDITIONS`` so the docs can list it. Factory
values are the simulator's (`orientbridge.dxlsim.factory`, every item of every model).

Items are named by snake_case *roles* (``goal_position``, ``min_position_limit``...), the same
for both protocols, so bus code never spells an SDK item name. Angles are radians of the
servo's own shaft: ``raw = centre + angle * resolution / (2 pi)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from types import MappingProxyType

SDK_TABLE_PACKAGE = "dynamixel_easy_sdk"
SDK_TABLE_DIR = "control_table"


@dataclass(frozen=True)
class ControlItem:
    """One control-table item: ``address`` and ``size`` in bytes; ``signed`` two's complement."""

    address: int
    size: int
    signed: bool = False

    def decode(self, raw: int) -> int:
        """Interpret an unsigned ``raw`` value read from the wire (two's complement if signed)."""
        raw &= (1 << (8 * self.size)) - 1
        if self.signed and raw >= 1 << (8 * self.size - 1):
            raw -= 1 << (8 * self.size)
        return raw

    def encode(self, value: int) -> bytes:
        """Little-endian bytes for ``value`` (negative values as two's complement)."""
        lo = -(1 << (8 * self.size - 1)) if self.signed else 0
        hi = (1 << (8 * self.size - (1 if self.signed else 0))) - 1
        if not lo <= value <= hi:
            raise ValueError(
                f"value {value} does not fit the {self.size}-byte item at {self.address}"
            )
        return int(value).to_bytes(self.size, "little", signed=self.signed)


@dataclass(frozen=True)
class ServoModel:
    """What orientbridge needs to know about one servo model.

    ``resolution``: raw position counts per full revolution (4096 on X and MX; 1228.8 on the
    AX-12A, whose 1024 counts cover 300 degrees). ``centre``: the raw value at 0 rad.
    ``min_raw``/``max_raw``: the position range in single-turn position (joint) mode.
    ``velocity_unit_rpm``: one unit of Profile Velocity (P2) or Moving Speed (P1), in rev/min.
    ``acceleration_unit_rpm2``: one unit of Profile Acceleration in rev/min^2 (P2 only, else 0).
    ``baud_rates``: Baud Rate item value -> bits per second. ``items``: role -> ControlItem.
    ``source``: where the control table came from.
    """

    name: str
    number: int
    protocol: float
    resolution: float
    centre: int
    min_raw: int
    max_raw: int
    velocity_unit_rpm: float
    acceleration_unit_rpm2: float
    baud_rates: Mapping[int, int]
    items: Mapping[str, ControlItem]
    source: str = ""

    def item(self, role: str) -> ControlItem:
        """The control item for ``role``; KeyError with the roles this model has otherwise."""
        try:
            return self.items[role]
        except KeyError:
            raise KeyError(
                f"{self.name} has no {role!r} item; it has: {', '.join(sorted(self.items))}"
            ) from None

    def has(self, role: str) -> bool:
        return role in self.items

    def angle_to_raw(self, angle_rad: float) -> int:
        """Raw goal position for a shaft angle in radians (rounded to the nearest count)."""
        return round(self.centre + angle_rad * self.resolution / (2.0 * math.pi))

    def raw_to_angle(self, raw: int) -> float:
        """Shaft angle in radians for a (signed) raw position."""
        return (raw - self.centre) * 2.0 * math.pi / self.resolution

    @property
    def min_angle(self) -> float:
        """Smallest reachable angle in position mode, radians."""
        return self.raw_to_angle(self.min_raw)

    @property
    def max_angle(self) -> float:
        """Largest reachable angle in position mode, radians."""
        return self.raw_to_angle(self.max_raw)

    def baud_value(self, baudrate: int) -> int:
        """The Baud Rate item value for ``baudrate`` bits/s; ValueError lists the valid ones."""
        for value, rate in self.baud_rates.items():
            if rate == baudrate:
                return value
        raise ValueError(
            f"{self.name} cannot run at {baudrate} baud; choose one of "
            f"{', '.join(str(r) for r in sorted(set(self.baud_rates.values())))}"
        )

    def velocity_to_raw(self, rad_per_s: float) -> int:
        """Profile Velocity (P2) / Moving Speed (P1) units for a speed in rad/s (>= 1 if > 0)."""
        if rad_per_s <= 0:
            return 0
        rpm = rad_per_s * 60.0 / (2.0 * math.pi)
        return max(1, round(rpm / self.velocity_unit_rpm))

    def acceleration_to_raw(self, rad_per_s2: float) -> int:
        """Profile Acceleration units for an acceleration in rad/s^2 (>= 1 if > 0; P2 only)."""
        if rad_per_s2 <= 0:
            return 0
        if not self.acceleration_unit_rpm2:
            raise ValueError(f"{self.name} has no profile acceleration")
        rpm2 = rad_per_s2 * 3600.0 / (2.0 * math.pi)
        return max(1, round(rpm2 / self.acceleration_unit_rpm2))


# --- Protocol 2.0: roles -> the item names the SDK's .model files use ---------------------------

#: role -> (accepted SDK item names, signed). The first name found in the file wins.
P2_ROLES: dict[str, tuple[tuple[str, ...], bool]] = {
    "model_number": (("Model Number",), False),
    "firmware_version": (("Firmware Version",), False),
    "id": (("ID",), False),
    "baud_rate": (("Baud Rate",), False),
    "return_delay": (("Return Delay Time",), False),
    "drive_mode": (("Drive Mode",), False),
    "operating_mode": (("Operating Mode",), False),
    # 1 = Protocol 1.0, 2 = 2.0 (X330: 2 or the RC protocols 20-22, no 1.0)
    "protocol_type": (("Protocol Type",), False),
    "homing_offset": (("Homing Offset",), True),
    "temperature_limit": (("Temperature Limit",), False),
    "max_voltage_limit": (("Max Voltage Limit",), False),
    "min_voltage_limit": (("Min Voltage Limit",), False),
    "current_limit": (("Current Limit",), False),
    "velocity_limit": (("Velocity Limit",), False),
    "max_position_limit": (("Max Position Limit",), False),
    "min_position_limit": (("Min Position Limit",), False),
    "shutdown": (("Shutdown",), False),
    "torque_enable": (("Torque Enable",), False),
    "led": (("LED",), False),
    "status_return_level": (("Status Return Level",), False),
    "registered_instruction": (("Registered Instruction",), False),
    "hardware_error_status": (("Hardware Error Status",), False),
    # mx_28/64/106.model spell it "BUS Watchdog"
    "bus_watchdog": (("Bus Watchdog", "BUS Watchdog"), True),
    "goal_pwm": (("Goal PWM",), True),
    "goal_current": (("Goal Current",), True),
    "goal_velocity": (("Goal Velocity",), True),
    "profile_acceleration": (("Profile Acceleration",), False),
    "profile_velocity": (("Profile Velocity",), False),
    "goal_position": (("Goal Position",), True),
    "realtime_tick": (("Realtime Tick",), False),
    "moving": (("Moving",), False),
    "moving_status": (("Moving Status",), False),
    "present_pwm": (("Present PWM",), True),
    "present_current": (("Present Current",), True),
    "present_load": (("Present Load",), True),
    "present_velocity": (("Present Velocity",), True),
    "present_position": (("Present Position",), True),
    "present_input_voltage": (("Present Input Voltage",), False),
    "present_temperature": (("Present Temperature",), False),
}

#: X-series Baud Rate item (e-Manual, item 8). 7 = 4.5 Mbps does not exist on the X330 models.
X_BAUD_RATES = {
    0: 9600,
    1: 57600,
    2: 115200,
    3: 1_000_000,
    4: 2_000_000,
    5: 3_000_000,
    6: 4_000_000,
    7: 4_500_000,
}
X330_BAUD_RATES = {k: v for k, v in X_BAUD_RATES.items() if k != 7}

#: X-series units (e-Manual): Profile Velocity 0.229 rev/min,
#: Profile Acceleration 214.577 rev/min^2.
X_VELOCITY_UNIT_RPM = 0.229
X_ACCELERATION_UNIT_RPM2 = 214.577

#: Model names the project has checked against the e-Manual (others load but are unverified).
VERIFIED_MODELS = ("XM430-W350", "XL430-W250", "XL330-M288", "AX-12A", "MX-28")


def _sdk_dir():
    return files(SDK_TABLE_PACKAGE) / SDK_TABLE_DIR


def _sections(text: str) -> dict[str, list[list[str]]]:
    """Split a .model file into ``{section: [row fields...]}``, dropping each header row."""
    sections: dict[str, list[list[str]]] = {}
    current: list[list[str]] | None = None
    header_pending = False
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("[") and stripped.endswith("]"):
            current = sections.setdefault(stripped[1:-1].strip().lower(), [])
            header_pending = True
            continue
        if current is None:
            continue
        if header_pending:  # column titles
            header_pending = False
            continue
        current.append([part.strip() for part in line.split("\t")])
    return sections


def _display_name(file_name: str) -> str:
    """``xm430_w350.model`` -> ``XM430-W350``; ``mx_28.model`` -> ``MX-28(2.0)``."""
    stem = file_name.removesuffix(".model")
    name = stem.upper().replace("_", "-")
    if stem.startswith("mx_"):
        name += "(2.0)"
    return name


def _supported_sdk_file(file_name: str) -> bool:
    """X-series and MX(2.0) tables: 4096 counts/rev, the X control table layout.

    Other files (XL-320, P/Y/H/M-series, grippers) have different position ranges; their
    ``[type info]`` is not trusted here (xl320.model claims 0..4095, the XL-320 has 0..1023).
    """
    stem = file_name.removesuffix(".model")
    if stem.startswith("xl320"):
        return False
    return stem.startswith(("x", "2x", "mx_"))


@cache
def sdk_model_files() -> Mapping[int, str]:
    """Model number -> file name, from the SDK's ``dynamixel.model`` index."""
    index: dict[int, str] = {}
    text = (_sdk_dir() / "dynamixel.model").read_text(encoding="utf-8")
    for row_number, line in enumerate(text.splitlines()):
        parts = line.strip().split("\t")
        if row_number == 0 or len(parts) < 2:
            continue
        index[int(parts[0])] = parts[1].strip()
    return MappingProxyType(index)


def load_sdk_model(number: int, file_name: str) -> ServoModel:
    """Build a ServoModel from one of the SDK's Protocol 2.0 ``.model`` files."""
    text = (_sdk_dir() / file_name).read_text(encoding="utf-8")
    sections = _sections(text)
    type_info = {row[0]: float(row[1]) for row in sections.get("type info", []) if len(row) >= 2}
    table = {
        row[2]: (int(row[0]), int(row[1]))
        for row in reversed(sections.get("control table", []))  # first row wins on duplicates
        if len(row) >= 3
    }
    items: dict[str, ControlItem] = {}
    for role, (names, signed) in P2_ROLES.items():
        for sdk_name in names:
            if sdk_name in table:
                address, size = table[sdk_name]
                items[role] = ControlItem(address, size, signed)
                break
    centre = int(type_info["value_of_zero_radian_position"])
    max_raw = int(type_info["value_of_max_radian_position"])
    min_raw = int(type_info["value_of_min_radian_position"])
    span_rad = type_info["max_radian"] - type_info["min_radian"]
    # The files map the full range 0..4095 onto -pi..pi; the e-Manual's 0.088 deg/pulse is
    # 360/4096, i.e. max - min + 1 counts per revolution.
    resolution = (max_raw - min_raw + 1) * 2.0 * math.pi / span_rad
    if abs(resolution - round(resolution)) < 1e-3:
        resolution = float(round(resolution))
    name = _display_name(file_name)
    return ServoModel(
        name=name,
        number=number,
        protocol=2.0,
        resolution=resolution,
        centre=centre,
        min_raw=min_raw,
        max_raw=max_raw,
        velocity_unit_rpm=X_VELOCITY_UNIT_RPM,
        acceleration_unit_rpm2=X_ACCELERATION_UNIT_RPM2,
        baud_rates=MappingProxyType(
            X330_BAUD_RATES if name.startswith(("XL330", "XC330")) else X_BAUD_RATES
        ),
        items=MappingProxyType(items),
        source=f"dynamixel-sdk {SDK_TABLE_PACKAGE}/{SDK_TABLE_DIR}/{file_name}",
    )


# --- Protocol 1.0: written here from the e-Manual (not in the SDK's data) -----------------------


def _p1_baud_rates(extra: Mapping[int, int] = MappingProxyType({})) -> Mapping[int, int]:
    """P1 Baud Rate item: bps = 2,000,000 / (value + 1) for the listed values (rounded down)."""
    rates = {v: 2_000_000 // (v + 1) for v in (1, 3, 4, 7, 9, 16, 34, 103, 207)}
    rates.update(extra)
    return MappingProxyType(rates)


#: The P1 control table shared by the AX-12A and the MX-28 (Protocol 1.0 firmware).
#: e-Manual docs/en/dxl/ax/ax-12a.md and docs/en/dxl/mx/mx-28.md. CW/CCW Angle Limit are the
#: min/max position limits; Moving Speed plays the role of Profile Velocity; Alarm Shutdown the
#: role of Shutdown. P1 has no hardware error item: faults arrive as status error bits.
P1_COMMON_ITEMS = {
    "model_number": ControlItem(0, 2),
    "firmware_version": ControlItem(2, 1),
    "id": ControlItem(3, 1),
    "baud_rate": ControlItem(4, 1),
    "return_delay": ControlItem(5, 1),
    "min_position_limit": ControlItem(6, 2),  # CW Angle Limit
    "max_position_limit": ControlItem(8, 2),  # CCW Angle Limit
    "temperature_limit": ControlItem(11, 1),
    "min_voltage_limit": ControlItem(12, 1),
    "max_voltage_limit": ControlItem(13, 1),
    "max_torque": ControlItem(14, 2),
    "status_return_level": ControlItem(16, 1),
    "alarm_led": ControlItem(17, 1),
    "shutdown": ControlItem(18, 1),  # Alarm Shutdown
    "torque_enable": ControlItem(24, 1),
    "led": ControlItem(25, 1),
    "goal_position": ControlItem(30, 2),
    "moving_speed": ControlItem(32, 2),
    "torque_limit": ControlItem(34, 2),
    "present_position": ControlItem(36, 2),
    "present_speed": ControlItem(38, 2),  # bit 10 = direction (sign-magnitude)
    "present_load": ControlItem(40, 2),  # bit 10 = direction (sign-magnitude)
    "present_input_voltage": ControlItem(42, 1),  # Present Voltage, 0.1 V
    "present_temperature": ControlItem(43, 1),
    "registered_instruction": ControlItem(44, 1),
    "moving": ControlItem(46, 1),
    "lock": ControlItem(47, 1),
    "punch": ControlItem(48, 2),
}

AX_12A = ServoModel(
    name="AX-12A",
    number=12,
    protocol=1.0,
    resolution=1024 * 360 / 300,  # 0..1023 over 0..300 degrees, 0.29 deg per count
    centre=512,
    min_raw=0,
    max_raw=1023,
    velocity_unit_rpm=0.111,
    acceleration_unit_rpm2=0.0,
    baud_rates=_p1_baud_rates(),
    items=MappingProxyType(
        {
            **P1_COMMON_ITEMS,
            "cw_compliance_margin": ControlItem(26, 1),
            "ccw_compliance_margin": ControlItem(27, 1),
            "cw_compliance_slope": ControlItem(28, 1),
            "ccw_compliance_slope": ControlItem(29, 1),
        }
    ),
    source="orientbridge addition: e-Manual docs/en/dxl/ax/ax-12a.md (the SDK has no AX-12A)",
)

MX_28 = ServoModel(
    name="MX-28",
    number=29,
    protocol=1.0,
    resolution=4096.0,
    centre=2048,
    min_raw=0,
    max_raw=4095,
    velocity_unit_rpm=0.114,
    acceleration_unit_rpm2=0.0,
    baud_rates=_p1_baud_rates({250: 2_250_000, 251: 2_500_000, 252: 3_000_000}),
    items=MappingProxyType(
        {
            **P1_COMMON_ITEMS,
            "multi_turn_offset": ControlItem(20, 2, signed=True),
            "resolution_divider": ControlItem(22, 1),
            "d_gain": ControlItem(26, 1),
            "i_gain": ControlItem(27, 1),
            "p_gain": ControlItem(28, 1),
            "realtime_tick": ControlItem(50, 2),
            "goal_acceleration": ControlItem(73, 1),
        }
    ),
    source="orientbridge addition: e-Manual docs/en/dxl/mx/mx-28.md (the SDK's mx_28.model is "
    "the MX-28(2.0) table, model 30)",
)

P1_MODELS = {m.number: m for m in (AX_12A, MX_28)}

#: What orientbridge adds to the SDK's model data, for the docs.
ADDITIONS = (
    "AX-12A (model 12, Protocol 1.0): whole control table, 1024 counts over 300 degrees, "
    "centre 512, Moving Speed 0.111 rpm/unit - the SDK has no AX-12A.",
    "MX-28 (model 29, Protocol 1.0 firmware): whole control table, 4096 counts/rev, centre "
    "2048, Moving Speed 0.114 rpm/unit - the SDK only has the MX-28(2.0) table (model 30).",
    "Protocol 2.0 models: signedness of items, the Baud Rate value table, the Profile "
    "Velocity/Acceleration units (0.229 rpm, 214.577 rpm^2) - the .model "
    "files give addresses, sizes and the position range only.",
    "Resolution 4096 counts/rev for X/MX(2.0) (the files map 0..4095 onto -pi..pi; the "
    "e-Manual gives 0.088 deg = 360/4096 per count).",
)


@cache
def models_by_number() -> Mapping[int, ServoModel]:
    """Every model orientbridge can drive: model number -> ServoModel."""
    models: dict[int, ServoModel] = {}
    for number, file_name in sdk_model_files().items():
        if _supported_sdk_file(file_name):
            models[number] = load_sdk_model(number, file_name)
    models.update(P1_MODELS)
    return MappingProxyType(models)


def _key(name: str) -> str:
    return "".join(ch for ch in name.upper() if ch.isalnum())


def get_model(model: str | int) -> ServoModel:
    """Look a model up by name (``"XM430-W350"``, case and dashes ignored) or model number.

    Raises KeyError with the known names when the model is unknown.
    """
    table = models_by_number()
    if isinstance(model, int):
        if model in table:
            return table[model]
        verified = ", ".join(
            f"{get_model(name).name} ({get_model(name).number})" for name in VERIFIED_MODELS
        )
        sdk_name = sdk_model_files().get(model)
        known = (
            f" (the SDK calls it {_display_name(sdk_name)}, not supported here)" if sdk_name else ""
        )
        raise KeyError(
            f"no control table for Dynamixel model number {model}{known}; supported: "
            f"{verified} and {len(table) - len(VERIFIED_MODELS)} other X-series/MX(2.0) models "
            "(orientbridge.dynamixel.models.model_names())"
        )
    wanted = _key(model)
    for candidate in table.values():
        if _key(candidate.name) == wanted:
            return candidate
    raise KeyError(
        f"unknown Dynamixel model {model!r}; known: "
        f"{', '.join(sorted(m.name for m in table.values()))}"
    )


def model_names() -> list[str]:
    """Names of every supported model, sorted."""
    return sorted(m.name for m in models_by_number().values())
