"""The control table of one simulated servo: its bytes, laid out as its model's, and the rules
a host write must pass.

`ControlTable` knows nothing of time, motion or packets: it holds ``memory`` (a bytearray in the
model's layout, `orientbridge.dynamixel.models`), reads and writes items by role, restores the
factory values, and checks a write the way the e-Manual says a servo does (Access Error for
read-only items and for EEPROM with torque on, Data Length Error for a partial item, Data Range /
Data Limit Error for values; Data Range Error for an address no item covers). The layout,
access and factory values of every item are `factory`'s. Error numbers are Protocol 2.0's
(`StatusError`); the servo maps them to Protocol 1.0 status bits when it speaks 1.0.

``x_table`` tells the two layouts apart: the X-series / MX(2.0) table (Protocol 2.0 firmware,
also when such a servo is switched to Protocol 1.0) and the AX/MX(1.0) table.
"""

from __future__ import annotations

from orientbridge.dxlsim import factory
from orientbridge.dynamixel.models import ControlItem, ServoModel
from orientbridge.dynamixel.packets import StatusError as E

#: Model-name prefixes of the X330 family (Protocol 2.0 only; its own Protocol Type values).
X330_PREFIXES = ("XL330", "XC330")

#: Default firmware versions reported by the simulator (P2: new enough for Fast Sync Read).
DEFAULT_FIRMWARE = {1: 0x28, 2: 52}

GOAL_ROLES = ("goal_position", "goal_velocity", "goal_current", "goal_pwm")
_VALID_MODES = frozenset({0, 1, 3, 4, 5, 16})
#: Goal Position range in extended / current-based position mode (+-256 rev).
EXTENDED_RANGE = 1_048_575


class ControlTable:
    """The control table of a ``model`` servo reporting firmware ``firmware``.

    `get`/`set` by role (``set`` stores with no checks); `check_write` says whether a host write
    of ``data`` at ``address`` is accepted, as the error number it would get (0: accepted).
    """

    def __init__(self, model: ServoModel, firmware: int):
        self.model = model
        self.x_table = model.protocol >= 1.5
        self.firmware = firmware
        #: Every item of the model's table (`factory.Item`), by address.
        self.layout = factory.layout(model)
        size = factory.table_size(model)
        self.memory = bytearray(size)
        self.eeprom_end = model.item("torque_enable").address
        #: Per byte: 1 where a read-only item is, 2 where a writable one is, 0 in the gaps.
        self._access = bytearray(size)
        for it in self.layout:
            self._access[it.address : it.address + it.size] = (
                bytes((2 if it.writable else 1,)) * it.size
            )
        self._by_name = {it.name: it for it in self.layout}
        #: Indirect Data byte address -> address of the Indirect Address item that maps it.
        self.indirect: dict[int, int] = {}
        for first_address, first_data, entries in factory.indirect_blocks(model):
            for k in range(entries):
                self.indirect[first_data + k] = first_address + 2 * k
        self._indirect_low = min(self.indirect, default=size)
        self._address_items = {a: d for d, a in self.indirect.items()}
        self._layout_cache: dict[str, tuple[int, int, bool]] = {}
        self._cover_cache: dict[tuple[int, int], list[tuple[str, ControlItem]]] = {}

    def item(self, role: str) -> ControlItem:
        return self.model.item(role)

    def has(self, role: str) -> bool:
        return self.model.has(role)

    def get(self, role: str) -> int:
        """Value of the item ``role`` (signed where the item is)."""
        address, size, signed = self._layout(role)
        return int.from_bytes(self.memory[address : address + size], "little", signed=signed)

    def set(self, role: str, value: int) -> None:
        """Store ``value`` in the item ``role`` with no checks (tests, internal state)."""
        address, size, _ = self._layout(role)
        mask = (1 << (8 * size)) - 1
        self.memory[address : address + size] = (int(value) & mask).to_bytes(size, "little")

    def get_or(self, role: str, default: int) -> int:
        return self.get(role) if self.model.has(role) else default

    def _layout(self, role: str) -> tuple[int, int, bool]:
        try:
            return self._layout_cache[role]
        except KeyError:
            it = self.model.item(role)  # KeyError naming the model's roles if absent
            self._layout_cache[role] = entry = (it.address, it.size, it.signed)
            return entry

    # --- the indirect mapping --------------------------------------------------------------

    def target(self, data_address: int) -> int:
        """The byte an Indirect Data byte stands for (its Indirect Address item's value)."""
        item = self.indirect[data_address]
        return self.memory[item] | self.memory[item + 1] << 8

    def read(self, address: int, length: int) -> bytes:
        """``length`` bytes at ``address``, Indirect Data bytes read from their targets."""
        end = address + length
        if end <= self._indirect_low:
            return bytes(self.memory[address:end])
        memory, indirect = self.memory, self.indirect
        return bytes(
            memory[self.target(a)] if a in indirect else memory[a] for a in range(address, end)
        )

    def resolve(self, address: int, data: bytes) -> list[tuple[int, bytes]]:
        """A host write as the direct writes it makes: Indirect Data bytes go to their
        targets; consecutive bytes are joined, so a 4-byte Goal Position mapped to four
        indirect bytes is one 4-byte write of Goal Position."""
        end = address + len(data)
        if end <= self._indirect_low or not data:
            return [(address, bytes(data))]
        out: list[tuple[int, bytearray]] = []
        for offset, byte in enumerate(data):
            a = address + offset
            physical = self.target(a) if a in self.indirect else a
            if out and out[-1][0] + len(out[-1][1]) == physical:
                out[-1][1].append(byte)
            else:
                out.append((physical, bytearray((byte,))))
        return [(a, bytes(chunk)) for a, chunk in out]

    def covered_items(self, address: int, end: int) -> list[tuple[str, ControlItem]]:
        """The items that bytes ``address`` .. ``end - 1`` touch, wholly or in part."""
        key = (address, end)
        items = self._cover_cache.get(key)
        if items is None:
            items = [
                (role, it)
                for role, it in self.model.items.items()
                if it.address < end and address < it.address + it.size
            ]
            self._cover_cache[key] = items
        return items

    # --- factory values -------------------------------------------------------------------

    def reset(self, keep_id: bool, keep_baud: bool, ram_only: bool = False) -> None:
        """Back to the factory values (keeping ID / Baud Rate if asked; only the RAM items
        with ``ram_only``, as a reboot does)."""
        keep = {}
        if keep_id or ram_only:
            keep["id"] = self.memory[self.model.item("id").address]
        if keep_baud or ram_only:
            keep["baud_rate"] = self.memory[self.model.item("baud_rate").address]
        eeprom = bytes(self.memory[: self.eeprom_end])
        self.memory[:] = bytes(len(self.memory))
        for it in self.layout:
            if it.factory is not None:
                self.memory[it.address : it.address + it.size] = it.factory.to_bytes(
                    it.size, "little"
                )
        self.set("firmware_version", self.firmware)
        if ram_only:
            self.memory[: self.eeprom_end] = eeprom
        for role, value in keep.items():
            self.set(role, value)
        self.goals_to_limits()
        for data_address, item in self.indirect.items():  # Indirect Address n: Data n
            self.memory[item : item + 2] = data_address.to_bytes(2, "little")

    def goals_to_limits(self) -> None:
        """Goal PWM and Goal Current to their limits (after a reset or a mode change)."""
        for goal, limit in (("Goal PWM", "PWM Limit"), ("Goal Current", "Current Limit")):
            g, lim = self._by_name.get(goal), self._by_name.get(limit)
            if g is not None and lim is not None:
                self.memory[g.address : g.address + g.size] = self.memory[
                    lim.address : lim.address + lim.size
                ]

    # --- host writes ----------------------------------------------------------------------

    def check_write(
        self,
        address: int,
        data: bytes,
        *,
        torque: bool,
        watchdog_tripped: bool,
        partial: bool = False,
    ) -> int:
        """The error number a direct write of ``data`` at ``address`` gets (0: accepted).

        A write covering part of an item is a Data Length Error, unless ``partial`` (Protocol
        1.0, which has no such error): then the bytes written replace those of the item and
        the item's value so composed is checked."""
        end = address + len(data)
        if not data or address < 0 or end > len(self.memory):
            return E.ACCESS
        access = self._access[address:end]
        if 0 in access:  # no item there: what X servos answer (docs/servo-simulator.md)
            return E.DATA_RANGE
        if 1 in access:
            return E.ACCESS
        for role, it in self.covered_items(address, end):
            whole = address <= it.address and it.address + it.size <= end
            if not whole and not partial:
                return E.DATA_LENGTH
            if self.x_table and torque and it.address < self.eeprom_end:
                return E.ACCESS
            value = bytearray(self.memory[it.address : it.address + it.size])
            for a in range(max(address, it.address), min(end, it.address + it.size)):
                value[a - it.address] = data[a - address]
            error = self.check_value(
                role, it.decode(int.from_bytes(value, "little")), watchdog_tripped
            )
            if error:
                return error
        for a in range(address, end):  # Indirect Address items: RAM addresses only
            if a in self._address_items or a - 1 in self._address_items:
                first = a if a in self._address_items else a - 1
                low = data[first - address] if first >= address else self.memory[first]
                high = data[first + 1 - address] if first + 1 < end else self.memory[first + 1]
                if not self.eeprom_end <= (low | high << 8) < len(self.memory):
                    return E.DATA_RANGE
        return 0

    def check_value(self, role: str, value: int, watchdog_tripped: bool) -> int:
        """The error number for writing ``value`` to the item ``role`` (0: in range)."""
        x_table = self.x_table
        if role == "torque_enable" and value not in (0, 1):
            return E.DATA_RANGE
        if role == "id" and not 0 <= value <= (252 if x_table else 253):
            return E.DATA_RANGE
        if role == "baud_rate" and value not in self.model.baud_rates:
            return E.DATA_RANGE
        if role == "operating_mode" and value not in _VALID_MODES:
            return E.DATA_RANGE
        if role == "status_return_level" and not 0 <= value <= 2:
            return E.DATA_RANGE
        if role == "return_delay" and not 0 <= value <= 254:
            return E.DATA_RANGE
        if role in ("profile_velocity", "profile_acceleration") and not 0 <= value <= 32767:
            return E.DATA_RANGE
        if role == "bus_watchdog" and (not 0 <= value <= 127 or (watchdog_tripped and value != 0)):
            return E.DATA_RANGE
        if role in ("min_position_limit", "max_position_limit") and not (
            self.model.min_raw <= value <= self.model.max_raw
        ):
            return E.DATA_RANGE
        if x_table and role in GOAL_ROLES and watchdog_tripped:
            return E.DATA_RANGE
        if role == "goal_position":
            mode = self.get("operating_mode") if x_table else 3
            if mode == 3 or not x_table:
                low, high = self.get("min_position_limit"), self.get("max_position_limit")
                if not (self.model.min_raw <= value <= self.model.max_raw):
                    return E.DATA_RANGE
                if not low <= value <= high:
                    return E.DATA_LIMIT
            elif not -EXTENDED_RANGE <= value <= EXTENDED_RANGE:
                return E.DATA_RANGE
        if not x_table and role in ("moving_speed", "torque_limit", "max_torque") and value > 1023:
            return E.DATA_RANGE
        return 0
