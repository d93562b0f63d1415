"""One simulated Dynamixel servo: its state in time and what it does with each instruction.

The control table (`ControlTable`, ``table.py``) holds the bytes and the write rules; this module
adds what a servo does over time and with instructions, following the ROBOTIS e-Manual as
summarised in ``shared/reference/dynamixel.md``:

- A write the table accepts is stored, then acted upon: changing Operating Mode resets Profile
  Velocity/Acceleration to 0 and Goal PWM/Current to their limits; enabling torque sets Goal
  Position to Present Position (the shaft holds where it is).
- Motion (`ShaftMotion`) honours Profile Velocity/Acceleration (velocity-based, or time-based
  with Drive Mode bit 2) and the position limits; Profile Velocity 0 moves at Velocity Limit.
- Hardware errors set Hardware Error Status (70) and the alert bit (0x80) of every status;
  the bits enabled in Shutdown (63) also switch torque off; only a Reboot clears them.
  Protocol 1.0 reports errors as status bits and an overload/overheat shutdown sets Torque Limit
  to 0; rewriting Torque Limit recovers.
- The Bus Watchdog (98) runs while torque is on: when no instruction packet is heard for
  20 ms x value, motion stops, 98 reads -1 (0xFF) and goal writes get Data Range Error until 98 is
  written 0.
- Reboot resets the RAM items (torque off) and the servo is deaf for ``boot_time_s``.

- X-series servos speak the protocol their Protocol Type item (13) says; a write of it takes
  effect after its status (`settle`). Indirect Address/Data mapping is the table's.

Not modelled: Homing Offset and Drive Mode reverse in the reported position (stored only),
velocity/current/PWM control modes (they hold the shaft), load and temperature (constant
readings).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from orientbridge.dxlsim import factory
from orientbridge.dxlsim.motion import ShaftMotion
from orientbridge.dxlsim.table import DEFAULT_FIRMWARE, EXTENDED_RANGE, X330_PREFIXES, ControlTable
from orientbridge.dynamixel.models import ControlItem, ServoModel
from orientbridge.dynamixel.packets import ALERT, P1Error
from orientbridge.dynamixel.packets import StatusError as E

#: Hardware Error Status (70) bits, Protocol 2.0.
HW_INPUT_VOLTAGE = 0x01
HW_OVERHEATING = 0x04
HW_ENCODER = 0x08
HW_ELECTRICAL_SHOCK = 0x10
HW_OVERLOAD = 0x20

#: No-load speed at 12 V of the Protocol 1.0 models (e-Manual specifications), rev/min: what
#: Moving Speed 0 ("maximum") means, and the cap of any Moving Speed.
P1_NO_LOAD_RPM = {"AX-12A": 59.0, "MX-28": 55.0}

#: Constant reading of the simulated temperature sensor; the voltage reads the model's
#: recommended supply (`factory.supply_voltage_dv`).
PRESENT_TEMPERATURE_C = 35


def protocols_spoken(model: ServoModel) -> tuple[int, ...]:
    """The protocols a ``model`` servo can speak: AX/MX(1.0) 1; X series with a Protocol Type
    item 1 and 2 (2 first: the factory value), except the X330 (its Protocol Type takes 2 or
    the RC protocols 20-22, e-Manual)."""
    if model.protocol < 1.5:
        return (1,)
    if not model.has("protocol_type") or model.name.startswith(X330_PREFIXES):
        return (2,)
    return (2, 1)


def protocol_refusal(model: ServoModel, protocol: int) -> str:
    spoken = " or ".join(f"{p}.0" for p in sorted(protocols_spoken(model)))
    return f"{model.name} speaks Protocol {spoken}, not {protocol}"


class SimServo:
    """A simulated servo of ``model`` with ID ``dxl_id`` (P1 or P2 after the model).

    Times ``t`` are seconds on the bus clock. The bus calls `advance` before each packet, then
    `heard` (watchdog), then the instruction methods. Tests read state through the properties
    (``position_raw``, ``position_rad``, ``torque_enabled``, ...) and `get`/`set` by role.
    """

    def __init__(
        self,
        model: ServoModel,
        dxl_id: int = 1,
        *,
        firmware: int | None = None,
        baud_value: int | None = None,
        position_raw: float | None = None,
        boot_time_s: float = 0.1,
        on_overload: Callable[[SimServo], None] | None = None,
        protocol: int | None = None,
    ):
        self.model = model
        x_table = model.protocol >= 1.5
        self._firmware = DEFAULT_FIRMWARE[2 if x_table else 1] if firmware is None else firmware
        self.boot_time_s = boot_time_s
        self.table = table = ControlTable(model, self._firmware)
        self.memory = table.memory
        self.eeprom_end = table.eeprom_end
        self.get, self.set, self.get_or = table.get, table.set, table.get_or
        table.reset(keep_id=False, keep_baud=False)
        self.x_table = x_table
        if protocol is not None and protocol not in self.protocols_spoken:
            raise ValueError(self.protocol_refusal(protocol))
        if protocol is not None and model.has("protocol_type"):
            self.set("protocol_type", protocol)
        #: The protocol this servo speaks now (X series: its Protocol Type item, 1 or 2).
        self.protocol = self._protocol_from_table()
        self._pending_protocol: int | None = None
        self.set("id", dxl_id)
        if baud_value is not None:
            self.set("baud_rate", baud_value)
        start = model.centre if position_raw is None else position_raw
        self.motion = ShaftMotion(float(start))
        self.set("goal_position", round(start))  # at power-up Goal Position = Present Position
        self.t = 0.0
        self.booting_until = -math.inf
        self.last_heard = 0.0
        self.watchdog_tripped = False
        self.p1_error = 0
        self.registered: tuple[int, bytes] | None = None
        self.overload_at: float | None = None
        self.overload_armed = False
        self.backup: bytes | None = None
        self.on_overload = on_overload
        #: Sensor readings reported in Present Input Voltage (0.1 V) and Present Temperature.
        self.input_voltage_dv = factory.supply_voltage_dv(model)
        self.temperature_c = PRESENT_TEMPERATURE_C
        self.refresh()

    # --- control table access (`ControlTable`) --------------------------------------------

    def item(self, role: str) -> ControlItem:
        return self.model.item(role)

    # --- protocol -------------------------------------------------------------------------

    @property
    def protocols_spoken(self) -> tuple[int, ...]:
        return protocols_spoken(self.model)

    def protocol_refusal(self, protocol: int) -> str:
        return protocol_refusal(self.model, protocol)

    def _protocol_from_table(self) -> int:
        if not self.x_table:
            return 1
        value = self.get_or("protocol_type", 2)
        return 1 if value == 1 and 1 in self.protocols_spoken else 2

    def settle(self) -> None:
        """Apply a Protocol Type written by the packet just handled: the status of that write
        went out in the old protocol; from the next packet on the servo speaks the new one."""
        if self._pending_protocol is not None:
            self.protocol, self._pending_protocol = self._pending_protocol, None

    # --- state for tests and the bus ------------------------------------------------------

    @property
    def dxl_id(self) -> int:
        return self.get("id")

    @property
    def position_raw(self) -> float:
        """Shaft position in raw counts (float; the table holds it rounded)."""
        return self.motion.position

    @property
    def position_rad(self) -> float:
        """Shaft angle in radians, 0 at the model's centre count."""
        return self.model.raw_to_angle(self.motion.position)

    @property
    def goal_raw(self) -> int:
        return self.get("goal_position")

    @property
    def torque_enabled(self) -> bool:
        return bool(self.get("torque_enable"))

    @property
    def hardware_error(self) -> int:
        """X table: Hardware Error Status bits; AX/MX(1.0): the latched status error bits."""
        if self.x_table:
            return self.get("hardware_error_status")
        return self.p1_error

    @property
    def baudrate(self) -> int:
        """Bits per second this servo listens at (its Baud Rate item)."""
        return self.model.baud_rates.get(self.get("baud_rate"), 0)

    def place(self, position_raw: float) -> None:
        """Put the shaft at ``position_raw`` at rest (a horn turned by hand; test setup)."""
        self.motion.position = float(position_raw)
        self.motion.stop()
        self.refresh()

    @property
    def firmware(self) -> int:
        """Firmware version (item 6 on P2, 2 on P1); settable, survives resets."""
        return self.get("firmware_version")

    @firmware.setter
    def firmware(self, version: int) -> None:
        self._firmware = self.table.firmware = version
        self.set("firmware_version", version)

    @property
    def supports_bulk_read(self) -> bool:
        """Bulk Read: every X-table servo (in either protocol); of the 1.0 firmwares only the MX
        series (the AX-12A does not know it)."""
        return self.x_table or self.model.name.startswith("MX")

    @property
    def supports_fast_read(self) -> bool:
        """Fast Sync/Bulk Read: X430/X540 firmware 45+, X330 46+ (not 2XL/2XC), never on P1."""
        name = self.model.name
        if self.protocol != 2 or name.startswith(("2X",)):
            return False
        return self.firmware >= (46 if name.startswith(("XL330", "XC330")) else 45)

    def booting(self, t: float) -> bool:
        return t < self.booting_until

    def status_error(self, error: int = 0) -> int:
        """The status ERR byte for an instruction result ``error`` (P2 number / P1 bits).

        An X-table servo speaking 1.0 reports its Hardware Error Status as the 1.0 bits that
        exist (overload, overheating, input voltage)."""
        if self.protocol == 2:
            return (error & 0x7F) | (ALERT if self.get("hardware_error_status") else 0)
        latched = self.p1_error
        if self.x_table:
            latched = _p1_bits(self.get("hardware_error_status"))
        return (error | latched) & 0x7F

    def replies_to(self, kind: str) -> bool:
        """Whether Status Return Level lets this servo reply to ``kind`` (ping/read/other)."""
        level = self.get("status_return_level")
        return kind == "ping" or level >= 2 or (kind == "read" and level >= 1)

    # --- time -----------------------------------------------------------------------------

    def heard(self, t: float) -> None:
        """An instruction packet was heard on the bus at ``t`` (resets the bus watchdog)."""
        self.last_heard = t

    def advance(self, t: float) -> None:
        """Run motion, the watchdog and scheduled faults up to time ``t``."""
        if t <= self.t:
            return
        if self.overload_at is not None and self.overload_at <= t:
            self._run_to(self.overload_at)
            self.overload_at = None
            self.inject_hardware_error(HW_OVERLOAD)
        watchdog = self.get("bus_watchdog") if self.model.has("bus_watchdog") else 0
        if watchdog > 0 and not self.watchdog_tripped and self.torque_enabled:
            deadline = self.last_heard + 0.020 * watchdog
            if deadline < t:
                self._run_to(max(deadline, self.t))
                self._trip_watchdog()
        self._run_to(t)

    def _run_to(self, t: float) -> None:
        if t > self.t:
            self.motion.run(t - self.t)
            self.t = t

    def _trip_watchdog(self) -> None:
        self.watchdog_tripped = True
        self.motion.stop()
        self.set("bus_watchdog", -1)
        self.set("goal_position", round(self.motion.position))

    def refresh(self) -> None:
        """Write the present-value items (position, velocity, moving, tick, sensors) from the
        shaft state; reads do it themselves."""
        m, model = self.motion, self.model
        self.set("present_position", round(m.position))
        counts_per_unit = model.resolution * model.velocity_unit_rpm / 60.0
        speed_units = round(m.velocity / counts_per_unit) if counts_per_unit else 0
        moving = not m.at_rest
        if self.x_table:
            self.set("present_velocity", speed_units)
            self.set("moving", 1 if moving else 0)
            # In-Position only once there is a goal to be at: 0 at power-up, torque off
            in_position = (
                self.torque_enabled and abs(self.get("goal_position") - round(m.position)) <= 1
            )
            self.set("moving_status", (1 if in_position else 0) | (2 if moving else 0))
            self.set("realtime_tick", int(self.t * 1000) % 32768)
        else:
            magnitude = min(abs(speed_units), 1023)
            self.set("present_speed", magnitude | (0x400 if speed_units < 0 else 0))
            self.set("moving", 1 if moving else 0)
            if self.model.has("realtime_tick"):
                self.set("realtime_tick", int(self.t * 1000) % 32768)
        self.set("present_input_voltage", self.input_voltage_dv)
        self.set("present_temperature", self.temperature_c)

    # --- faults ---------------------------------------------------------------------------

    def inject_hardware_error(self, bits: int = HW_OVERLOAD) -> None:
        """Latch a hardware error now (P2 Hardware Error Status bits; P1 the matching status
        bits). Errors enabled in Shutdown switch torque off."""
        if self.x_table:
            self.set("hardware_error_status", self.get("hardware_error_status") | bits)
            if bits & self.get("shutdown"):
                self._torque_off()
        else:
            p1_bits = _p1_bits(bits)
            self.p1_error |= p1_bits
            if p1_bits & self.get("shutdown"):
                self._torque_off()
                self.set("torque_limit", 0)
        if bits & HW_OVERLOAD and self.on_overload:
            self.on_overload(self)

    def _torque_off(self) -> None:
        self.set("torque_enable", 0)
        self.motion.stop()
        self.refresh()

    def _shutdown_latched(self) -> bool:
        if self.x_table:
            return bool(self.get("hardware_error_status") & self.get("shutdown"))
        return bool(self.p1_error & self.get("shutdown"))

    # --- instructions ---------------------------------------------------------------------

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        """Read ``length`` bytes at ``address`` (through the indirect mapping): ``(error
        number, data)``; past the table Access Error (1.0: the Range bit) and no data."""
        if length < 0 or address < 0 or address + length > len(self.memory):
            return (E.ACCESS if self.protocol == 2 else P1Error.RANGE), b""
        self.refresh()
        return 0, self.table.read(address, length)

    def write(self, address: int, data: bytes, t: float) -> int:
        """Write ``data`` at ``address`` with the servo's checks; returns the error (0 = done)."""
        error = self._check_write(address, data)
        if error:
            return error if self.protocol == 2 else _p1_error(error)
        self._commit(address, bytes(data), t)
        return 0

    def _check_write(self, address: int, data: bytes) -> int:
        for physical, chunk in self.table.resolve(address, data):
            error = self.table.check_write(
                physical,
                chunk,
                torque=self.torque_enabled,
                watchdog_tripped=self.watchdog_tripped,
                partial=self.protocol == 1,
            )
            if error:
                return error
        return 0

    def _commit(self, address: int, data: bytes, t: float) -> None:
        for physical, chunk in self.table.resolve(address, data):
            self._commit_direct(physical, chunk, t)

    def _commit_direct(self, address: int, data: bytes, t: float) -> None:
        before = {
            role: self.get(role)
            for role in ("torque_enable", "operating_mode", "goal_position", "torque_limit")
            if self.model.has(role)
        }
        self.memory[address : address + len(data)] = data
        end = address + len(data)
        touched = {role for role, _ in self.table.covered_items(address, end)}
        if "torque_enable" in touched:
            self._on_torque_write(before["torque_enable"])
        if "operating_mode" in touched and self.get("operating_mode") != before["operating_mode"]:
            self.set("profile_velocity", 0)
            self.set("profile_acceleration", 0)
            self.table.goals_to_limits()
        if "bus_watchdog" in touched and self.get("bus_watchdog") == 0:
            self.watchdog_tripped = False
        if "protocol_type" in touched:
            self._pending_protocol = self._protocol_from_table()
        if "torque_limit" in touched and not self.x_table and self.get("torque_limit") > 0:
            self.p1_error &= ~(P1Error.OVERLOAD | P1Error.OVERHEATING)
        if touched & {"goal_position", "profile_velocity", "profile_acceleration", "moving_speed"}:
            self._plan()
        if "goal_position" in touched:
            self._maybe_arm_overload(t)

    def _on_torque_write(self, was: int) -> None:
        now = self.get("torque_enable")
        if now and self._shutdown_latched():
            self.set("torque_enable", 0)  # only a reboot (P2) / Torque Limit (P1) brings it back
            return
        if now and not was:
            self.set("goal_position", round(self.motion.position))
            self._plan()
        elif not now:
            self.motion.stop()

    def _maybe_arm_overload(self, t: float) -> None:
        if self.overload_armed and self.torque_enabled and self.overload_at is None:
            self.overload_armed = False
            self.overload_at = t + self._overload_delay

    _overload_delay = 0.0

    def arm_overload(self, after_s: float = 0.0) -> None:
        """Trip an overload ``after_s`` seconds after the next goal write with torque on."""
        self.overload_armed = True
        self._overload_delay = after_s

    def _plan(self) -> None:
        """Set the shaft's goal and profile limits from the control table."""
        m, model = self.motion, self.model
        if not self.torque_enabled or self.watchdog_tripped:
            m.goal = None
            return
        goal = self.get("goal_position")
        m.goal = float(goal)
        counts_per_rev = model.resolution
        if not self.x_table:
            # Moving Speed 0 = as fast as the motor goes; no setting goes faster than that
            top_rpm = P1_NO_LOAD_RPM.get(model.name, 1023 * model.velocity_unit_rpm)
            rpm = self.get("moving_speed") * model.velocity_unit_rpm
            m.v_max = min(rpm or top_rpm, top_rpm) * counts_per_rev / 60.0
            accel = self.get_or("goal_acceleration", 0)
            m.accel = accel * 8.583 / 360.0 * counts_per_rev if accel else math.inf
            m.low, m.high = self.get("min_position_limit"), self.get("max_position_limit")
            if m.low == m.high == 0:  # wheel mode: no position control
                m.goal = None
            return
        pv, pa = self.get("profile_velocity"), self.get("profile_acceleration")
        vel_limit = self.get_or("velocity_limit", 0)
        unit_v = model.velocity_unit_rpm * counts_per_rev / 60.0
        unit_a = model.acceleration_unit_rpm2 * counts_per_rev / 3600.0
        if self.get("drive_mode") & 0x04 and pv > 0:  # time-based profile: pv, pa in ms
            distance = abs(goal - m.position)
            t_total, t_acc = pv / 1000.0, min(pa, pv / 2) / 1000.0
            v_peak = distance / (t_total - t_acc) if t_total > t_acc else math.inf
            m.v_max = v_peak if v_peak > 0 else math.inf
            m.accel = v_peak / t_acc if t_acc > 0 and v_peak > 0 else math.inf
        else:
            v_units = pv if pv > 0 else vel_limit
            m.v_max = v_units * unit_v if v_units > 0 else math.inf
            m.accel = pa * unit_a if pa > 0 else math.inf
        mode = self.get("operating_mode")
        if mode == 3:
            m.low, m.high = self.get("min_position_limit"), self.get("max_position_limit")
        elif mode in (4, 5):
            m.low, m.high = -EXTENDED_RANGE, EXTENDED_RANGE
        else:  # velocity / current / PWM control are not modelled: hold position
            m.goal = m.position

    def reg_write(self, address: int, data: bytes) -> int:
        error = self._check_write(address, data)
        if error:
            return error if self.protocol == 2 else _p1_error(error)
        self.registered = (address, bytes(data))
        self.set("registered_instruction", 1)
        return 0

    def action(self, t: float) -> int:
        if self.registered is None:
            return E.INSTRUCTION if self.protocol == 2 else P1Error.INSTRUCTION
        address, data = self.registered
        self.registered = None
        self.set("registered_instruction", 0)
        return self.write(address, data, t)

    def reboot(self, t: float) -> None:
        """Reset the RAM items and the error state; deaf until ``t + boot_time_s``."""
        self.motion.stop()
        self.table.reset(keep_id=True, keep_baud=True, ram_only=True)
        self.watchdog_tripped = False
        self.p1_error = 0
        self.registered = None
        self.overload_at = None
        self.booting_until = t + self.boot_time_s
        self.set("goal_position", round(self.motion.position))
        self.refresh()

    def factory_reset(self, option: int, t: float) -> None:
        """Option 0xFF all, 0x01 all but ID, 0x02 all but ID and baud (P1: all); then reboot."""
        self.table.reset(keep_id=option in (0x01, 0x02), keep_baud=option == 0x02)
        self._pending_protocol = self._protocol_from_table()  # Protocol Type is EEPROM: 2
        self.reboot(t)

    def clear_multi_turn(self) -> int:
        """Fold Present Position into one turn (0..4095); Result Fail while moving. The goal
        moves by the same whole turns, so a servo holding its goal keeps holding (it does not
        drive the turns back)."""
        if not self.motion.at_rest:
            return E.RESULT_FAIL
        present = round(self.motion.position)
        shift = present - present % 4096
        self.motion.position = float(present - shift)
        self.set("goal_position", self.get("goal_position") - shift)
        self._plan()
        self.refresh()
        return 0

    def control_table_backup(self, option: int) -> int:
        if self.torque_enabled:
            return E.RESULT_FAIL
        if option == 0x01:
            self.backup = bytes(self.memory[: self.eeprom_end])
            return 0
        if option == 0x02 and self.backup is not None:
            self.memory[: self.eeprom_end] = self.backup
            return 0
        return E.RESULT_FAIL


def _p1_bits(hardware_error_status: int) -> int:
    """The Protocol 1.0 status bits for Hardware Error Status bits (those that have one)."""
    bits = P1Error.OVERLOAD if hardware_error_status & HW_OVERLOAD else 0
    bits |= P1Error.OVERHEATING if hardware_error_status & HW_OVERHEATING else 0
    bits |= P1Error.INPUT_VOLTAGE if hardware_error_status & HW_INPUT_VOLTAGE else 0
    return bits


def _p1_error(p2_error: int) -> int:
    """Map a P2 error number to the Protocol 1.0 status bit."""
    if p2_error == E.DATA_LIMIT:
        return P1Error.ANGLE_LIMIT
    if p2_error == E.INSTRUCTION:
        return P1Error.INSTRUCTION
    return P1Error.RANGE
