"""The whole control table of each simulated model at power-up: every item's address, size,
access and factory value, as the ROBOTIS e-Manual control tables give them.

`orientbridge.dynamixel.models` knows the items the bus drives, by role; a simulated servo needs
the rest too (gains, PWM Limit, Moving Threshold, Secondary ID, Backup Ready...), so that a host
reading its table, or writing a read-only item, sees what a servo of that model shows. The tables
are built per family, from the family's layout and the few values in which its models differ:

- X430 with a current sensor (XM430, XH430, XD430): the e-Manual's ``xm430-w350`` layout.
- X430 without one (XL430, XC430, 2XL430, 2XC430): no Current Limit (38) or Goal Current (102);
  126 is Present Load.
- X540 (XM540, XH540, XD540): X430 plus External Port Mode 1-3 (56-58) and Data 1-3 (152-156).
- XW (XW540, XW430): X430 with no LED (65).
- X330 (XL330, XC330): PWM Slope (62); 20 indirect items, Data 1 at 208; the table ends at 227.
- MX(2.0): Acceleration Limit (40); no Startup Configuration (60) or Backup Ready (147); the
  MX-28(2.0) has no current sensor.
- AX-12A and MX-28 (Protocol 1.0 firmware): their own tables.

Startup Configuration (60) and Backup Ready (147) come with Control Table Backup (X430/X540
firmware 45+, X330 46+); the simulated servos report firmware 52, so they have them.
Sources, per model: ``firmware_protocols/dynamixel/control_tables/`` (the transcriptions the
tests check these tables against).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from orientbridge.dynamixel.models import ServoModel


@dataclass(frozen=True)
class Item:
    """One control-table item: ``factory`` is its power-up value (None: the servo sets it)."""

    address: int
    size: int
    name: str
    writable: bool
    factory: int | None


R, RW = False, True
#: Set from the model (number) or the servo (firmware); placeholders in the layouts.
MODEL = FIRMWARE = None

#: Indirect Address n holds Indirect Data n's address at the factory.
INDIRECT = "indirect"

_X_EEPROM = (
    (0, 2, "Model Number", R, MODEL),
    (2, 4, "Model Information", R, None),
    (6, 1, "Firmware Version", R, FIRMWARE),
    (7, 1, "ID", RW, 1),
    (8, 1, "Baud Rate", RW, 1),
    (9, 1, "Return Delay Time", RW, 250),
    (10, 1, "Drive Mode", RW, 0),
    (11, 1, "Operating Mode", RW, 3),
    (12, 1, "Secondary(Shadow) ID", RW, 255),
    (13, 1, "Protocol Type", RW, 2),
    (20, 4, "Homing Offset", RW, 0),
    (24, 4, "Moving Threshold", RW, 10),
    (31, 1, "Temperature Limit", RW, 80),
    (32, 2, "Max Voltage Limit", RW, 160),
    (34, 2, "Min Voltage Limit", RW, 95),
    (36, 2, "PWM Limit", RW, 885),
    (38, 2, "Current Limit", RW, None),
    (44, 4, "Velocity Limit", RW, None),
    (48, 4, "Max Position Limit", RW, 4095),
    (52, 4, "Min Position Limit", RW, 0),
    (60, 1, "Startup Configuration", RW, 0),
    (63, 1, "Shutdown", RW, 52),
)
_X_RAM = (
    (64, 1, "Torque Enable", RW, 0),
    (65, 1, "LED", RW, 0),
    (68, 1, "Status Return Level", RW, 2),
    (69, 1, "Registered Instruction", R, 0),
    (70, 1, "Hardware Error Status", R, 0),
    (76, 2, "Velocity I Gain", RW, 1920),
    (78, 2, "Velocity P Gain", RW, 100),
    (80, 2, "Position D Gain", RW, 0),
    (82, 2, "Position I Gain", RW, 0),
    (84, 2, "Position P Gain", RW, 800),
    (88, 2, "Feedforward 2nd Gain", RW, 0),
    (90, 2, "Feedforward 1st Gain", RW, 0),
    (98, 1, "Bus Watchdog", RW, 0),
    (100, 2, "Goal PWM", RW, None),
    (102, 2, "Goal Current", RW, None),
    (104, 4, "Goal Velocity", RW, None),
    (108, 4, "Profile Acceleration", RW, 0),
    (112, 4, "Profile Velocity", RW, 0),
    (116, 4, "Goal Position", RW, None),
    (120, 2, "Realtime Tick", R, None),
    (122, 1, "Moving", R, 0),
    (123, 1, "Moving Status", R, 0),
    (124, 2, "Present PWM", R, None),
    (126, 2, "Present Current", R, None),
    (128, 4, "Present Velocity", R, None),
    (132, 4, "Present Position", R, None),
    (136, 4, "Velocity Trajectory", R, None),
    (140, 4, "Position Trajectory", R, None),
    (144, 2, "Present Input Voltage", R, None),
    (146, 1, "Present Temperature", R, None),
    (147, 1, "Backup Ready", R, None),
)
#: (first Indirect Address, first Indirect Data, entries) per block.
X_INDIRECT = ((168, 224, 28), (578, 634, 28))
X330_INDIRECT = ((168, 208, 20),)

_P1_EEPROM = (
    (0, 2, "Model Number", R, MODEL),
    (2, 1, "Firmware Version", R, FIRMWARE),
    (3, 1, "ID", RW, 1),
    (4, 1, "Baud Rate", RW, 1),
    (5, 1, "Return Delay Time", RW, 250),
    (6, 2, "CW Angle Limit", RW, 0),
    (8, 2, "CCW Angle Limit", RW, 1023),
    (11, 1, "Temperature Limit", RW, 70),
    (12, 1, "Min Voltage Limit", RW, 60),
    (13, 1, "Max Voltage Limit", RW, 140),
    (14, 2, "Max Torque", RW, 1023),
    (16, 1, "Status Return Level", RW, 2),
    (17, 1, "Alarm LED", RW, 36),
    (18, 1, "Shutdown", RW, 36),
)
_P1_RAM = (
    (24, 1, "Torque Enable", RW, 0),
    (25, 1, "LED", RW, 0),
    (30, 2, "Goal Position", RW, None),
    (32, 2, "Moving Speed", RW, 0),
    (34, 2, "Torque Limit", RW, 1023),  # the e-Manual: the value of Max Torque
    (36, 2, "Present Position", R, None),
    (38, 2, "Present Speed", R, None),
    (40, 2, "Present Load", R, None),
    (42, 1, "Present Voltage", R, None),
    (43, 1, "Present Temperature", R, None),
    (44, 1, "Registered", R, 0),
    (46, 1, "Moving", R, 0),
    (47, 1, "Lock", RW, 0),
    (48, 2, "Punch", RW, 32),
)
_AX_12A = (
    (26, 1, "CW Compliance Margin", RW, 1),
    (27, 1, "CCW Compliance Margin", RW, 1),
    (28, 1, "CW Compliance Slope", RW, 32),
    (29, 1, "CCW Compliance Slope", RW, 32),
)
_MX_28 = (
    (20, 2, "Multi Turn Offset", RW, 0),
    (22, 1, "Resolution Divider", RW, 1),
    (26, 1, "D Gain", RW, 0),
    (27, 1, "I Gain", RW, 0),
    (28, 1, "P Gain", RW, 32),
    (50, 2, "Realtime Tick", R, 0),
    (73, 1, "Goal Acceleration", RW, 0),
)

#: What each family changes in the X layout: items dropped, items added, values.
_NO_CURRENT = {"drop": (38, 102, 126), "add": ((126, 2, "Present Load", R, None),)}
_FAMILIES = {
    "x430": {},
    "x430-load": _NO_CURRENT,
    "x540": {
        "add": tuple((56 + k, 1, f"External Port Mode {k + 1}", RW, 3) for k in range(3))
        + tuple((152 + 2 * k, 2, f"External Port Data {k + 1}", RW, None) for k in range(3)),
    },
    "xw": {"drop": (65,)},
    "x330": {
        "add": ((62, 1, "PWM Slope", RW, 140),),
        "values": {"Temperature Limit": 70, "Max Voltage Limit": 70, "Min Voltage Limit": 35},
    },
    "mx2": {"drop": (60, 147), "add": ((40, 4, "Acceleration Limit", RW, 32767),)},
    "mx2-load": {
        "drop": (60, 147, *_NO_CURRENT["drop"]),
        "add": ((40, 4, "Acceleration Limit", RW, 32767), *_NO_CURRENT["add"]),
    },
}

#: Per model: family and the values in which it differs from it (e-Manual control tables).
#: Keys: CL Current Limit, VL Velocity Limit, VI/VP velocity gains, PD/PI/PP position gains,
#: plus full item names.
_MODELS: dict[str, tuple[str, dict[str, int]]] = {
    "XM430-W350": ("x430", {"CL": 1193, "VL": 200}),
    "XM430-W210": ("x430", {"CL": 1193, "VL": 330}),
    "XH430-W350": ("x430", {"CL": 648, "VL": 130, "PP": 900}),
    "XH430-W210": ("x430", {"CL": 648, "VL": 210, "PP": 900}),
    "XD430-T350": ("x430", {"CL": 648, "VL": 130, "PP": 900}),
    "XD430-T210": ("x430", {"CL": 648, "VL": 210, "PP": 900}),
    "XH430-V350": ("x430", {"CL": 689, "VL": 135, "24V": 1}),
    "XH430-V210": ("x430", {"CL": 689, "VL": 230, "24V": 1}),
    "XL430-W250": ("x430-load", {"VL": 265, "VI": 1000, "PD": 4000, "PP": 640, "XL": 1}),
    "2XL430-W250": ("x430-load", {"VL": 250, "VI": 1800, "PD": 2000, "PP": 640, "XL": 1}),
    "XC430-W150": ("x430-load", {"VL": 460, "PP": 460, "XC": 1, "Moving Threshold": 20}),
    "XC430-W240": ("x430-load", {"VL": 306, "PP": 700, "XC": 1}),
    "2XC430-W250": ("x430-load", {"VL": 275, "PP": 700, "XC": 1}),
    "XM540-W270": ("x540", {"CL": 2047, "VL": 128}),
    "XM540-W150": ("x540", {"CL": 2047, "VL": 230}),
    "XH540-W270": ("x540", {"CL": 2047, "VL": 167}),
    "XH540-W150": ("x540", {"CL": 2047, "VL": 300}),
    "XH540-V270": ("x540", {"CL": 2047, "VL": 128, "24V": 1}),
    "XH540-V150": ("x540", {"CL": 2047, "VL": 230, "24V": 1}),
    "XD540-T270": ("x540", {"CL": 2047, "VL": 167}),
    "XD540-T150": ("x540", {"CL": 2047, "VL": 300}),
    "XW540-T260": ("xw", {"CL": 2047, "VL": 167}),
    "XW540-T140": ("xw", {"CL": 2047, "VL": 304}),
    "XW540-H260": ("xw", {"CL": 1188, "VL": 145, "24V": 1}),
    "XW430-T333": ("xw", {"CL": 2047, "VL": 139, "PP": 900}),
    "XL330-M077": (
        "x330",
        {"CL": 1750, "VL": 1620, "VI": 400, "VP": 40, "PI": 400, "PP": 400, "Shutdown": 53},
    ),
    "XL330-M288": (
        "x330",
        {"CL": 1750, "VL": 445, "VI": 1600, "VP": 180, "PP": 400, "Shutdown": 53},
    ),
    "XC330-T181": ("x330", {"CL": 910, "VL": 510, "VI": 1200, "VP": 40, "PP": 900, "XC330T": 1}),
    "XC330-T288": ("x330", {"CL": 910, "VL": 320, "VI": 1200, "VP": 40, "PP": 900, "XC330T": 1}),
    "XC330-M181": ("x330", {"CL": 2352, "VL": 545, "VI": 1400, "PD": 500, "PP": 1200}),
    "XC330-M288": ("x330", {"CL": 2352, "VL": 350, "VI": 1600, "VP": 50, "PD": 500, "PP": 1100}),
    "MX-28(2.0)": ("mx2-load", {"VL": 380, "PP": 850}),
    "MX-64(2.0)": ("mx2", {"CL": 1941, "VL": 435, "PP": 850}),
    "MX-106(2.0)": ("mx2", {"CL": 2047, "VL": 360, "PP": 850}),
}
_SHORT = {
    "CL": "Current Limit",
    "VL": "Velocity Limit",
    "VI": "Velocity I Gain",
    "VP": "Velocity P Gain",
    "PD": "Position D Gain",
    "PI": "Position I Gain",
    "PP": "Position P Gain",
}
#: Supply classes: limits of the 24 V models, the XL430 (6.5-14 V), XC430 (6.5-16 V), XC330-T.
_SUPPLY = {
    "24V": {"Max Voltage Limit": 300, "Min Voltage Limit": 110},
    "XL": {"Temperature Limit": 72, "Max Voltage Limit": 140, "Min Voltage Limit": 60},
    "XC": {"Min Voltage Limit": 60},
    "XC330T": {"Max Voltage Limit": 140, "Min Voltage Limit": 55, "PWM Slope": 255},
}


def _expand_indirect(blocks) -> list[tuple]:
    rows = []
    for first_address, first_data, entries in blocks:
        for k in range(entries):
            rows.append((first_address + 2 * k, 2, "Indirect Address", RW, INDIRECT))
            rows.append((first_data + k, 1, "Indirect Data", RW, 0))
    return rows


def layout(model: ServoModel) -> tuple[Item, ...]:
    """Every item of a ``model`` servo's control table, by address (firmware 52 / 1.0)."""
    return _layout(model.name, model.number, model.protocol < 1.5)


@cache
def _layout(name: str, number: int, p1: bool) -> tuple[Item, ...]:
    if p1:
        extra = _AX_12A if name == "AX-12A" else _MX_28
        rows = [*_P1_EEPROM, *_P1_RAM, *extra]
        values = {}
        if name == "MX-28":
            values = {"Baud Rate": 34, "CCW Angle Limit": 4095, "Temperature Limit": 80,
                      "Max Voltage Limit": 160, "Punch": 0}  # fmt: skip
    else:
        try:
            family, own = _MODELS[name]
        except KeyError:
            raise KeyError(f"no factory control table for {name}") from None
        change = _FAMILIES[family]
        dropped = set(change.get("drop", ()))
        rows = [r for r in (*_X_EEPROM, *_X_RAM) if r[0] not in dropped]
        rows += list(change.get("add", ()))
        rows += _expand_indirect(X330_INDIRECT if family == "x330" else X_INDIRECT)
        values = dict(change.get("values", {}))
        for key, value in own.items():
            if key in _SUPPLY:
                values.update(_SUPPLY[key])
            else:
                values[_SHORT.get(key, key)] = value
    items = []
    for address, size, item_name, writable, factory in rows:
        if factory is INDIRECT:
            factory = None  # set by the table from the blocks
        if item_name in values:
            factory = values[item_name]
        if item_name == "Model Number":
            factory = number
        items.append(Item(address, size, item_name, writable, factory))
    items.sort(key=lambda it: it.address)
    return tuple(items)


def table_size(model: ServoModel) -> int:
    """Bytes from address 0 to the end of the last item."""
    last = layout(model)[-1]
    return last.address + last.size


def indirect_blocks(model: ServoModel) -> tuple[tuple[int, int, int], ...]:
    """(first Indirect Address, first Indirect Data, entries) of each block; () on P1 models."""
    if model.protocol < 1.5:
        return ()
    return X330_INDIRECT if _MODELS[model.name][0] == "x330" else X_INDIRECT


def supply_voltage_dv(model: ServoModel) -> int:
    """The model's recommended supply in 0.1 V (what the simulated sensor reads): 5.0 V for
    models whose Max Voltage Limit is below 12 V (X330), 24 V for those whose Min Voltage Limit
    is above it, else 12.0 V."""
    by_name = {it.name: it.factory for it in layout(model)}
    if (by_name.get("Max Voltage Limit") or 999) < 120:
        return 50
    if (by_name.get("Min Voltage Limit") or 0) > 120:
        return 240
    return 120
