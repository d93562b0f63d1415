"""Every simulated model's control table against its e-Manual table, over the wire.

The expected tables are ``firmware_protocols/dynamixel/control_tables/*.tsv``, transcribed from
the ROBOTIS e-Manual pages they cite (not generated from orientbridge's code). For each model of
``orientbridge.dynamixel.models``, a factory-fresh simulated servo must:

- read back every item's initial value (items the e-Manual gives as "-" are the servo's own:
  present values, goals);
- accept its own value written back to every RW item and refuse a write to every R item (Access
  Error), refuse a write where no item is (the gaps) and answer a read past the last item with
  Access Error and no data (1.0: the Range bit);
- and ``models.py`` must place every item it drives where the e-Manual does, with its size.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from orientbridge.dxlsim import ManualClock, SimBus, SimServo
from orientbridge.dynamixel import packets as pk
from orientbridge.dynamixel.models import get_model, models_by_number
from orientbridge.dynamixel.packets import Instruction as I
from orientbridge.dynamixel.packets import P1Error
from orientbridge.dynamixel.packets import StatusError as E
from tests.dxlsim.helpers import ask

TABLES = Path(__file__).resolve().parents[2] / "firmware_protocols/dynamixel/control_tables"


def load_table(path: Path) -> tuple[str, list[tuple[int, int, str, int | None, str]]]:
    """``(model name, rows)`` of one transcription; rows ``(address, size, access, initial,
    name)``, the ``2x28`` / ``224+`` ranges expanded (initial None for "-")."""
    lines = path.read_text(encoding="utf-8").splitlines()
    model = lines[0].removeprefix("# ").split(" control table")[0].split(" (")[0]
    rows = []
    for line in lines:
        if not line or line.startswith("#"):
            continue
        address, size, access, initial, name = line.split("\t")
        size, _, count = size.partition("x")
        for k in range(int(count or 1)):
            if initial == "-":
                value = None
            elif initial.endswith("+"):
                value = int(initial[:-1]) + k
            else:
                value = int(initial)
            rows.append((int(address) + k * int(size), int(size), access, value, name))
    return model, rows


TRANSCRIPTIONS = dict(load_table(p) for p in sorted(TABLES.glob("*.tsv")))


def factory_servo(name: str) -> SimBus:
    model = get_model(name)
    clock = ManualClock(auto_advance=True)
    servo = SimServo(model, 1)  # factory ID and baud rate
    return SimBus([servo], baudrate=servo.baudrate, clock=clock, match_baud=False)


def read_bytes(bus: SimBus, address: int, size: int):
    status = ask(bus, 1, I.READ, pk.read_params(address, size, bus.protocol))
    return status.error, status.params


def write_bytes(bus: SimBus, address: int, data: bytes) -> int:
    return ask(bus, 1, I.WRITE, pk.write_params(address, data, bus.protocol)).error


def test_every_model_has_a_transcribed_table():
    names = {m.name for m in models_by_number().values()}
    assert names == set(TRANSCRIPTIONS), names ^ set(TRANSCRIPTIONS)


@pytest.mark.parametrize("name", sorted(TRANSCRIPTIONS))
def test_factory_values_match_the_emanual(name):
    bus = factory_servo(name)
    for address, size, _, initial, item in TRANSCRIPTIONS[name]:
        error, data = read_bytes(bus, address, size)
        assert error == 0 and len(data) == size, (item, error)
        if initial is not None and item != "Realtime Tick":  # ms since power-up: it runs
            assert int.from_bytes(data, "little") == initial, item


@pytest.mark.parametrize("name", sorted(TRANSCRIPTIONS))
def test_access_gaps_and_the_end_of_the_table_match_the_emanual(name):
    bus = factory_servo(name)
    rows = TRANSCRIPTIONS[name]
    p2 = bus.protocol == 2
    for address, size, access, _, item in rows:
        if address >= 256 and not p2:
            continue
        _, data = read_bytes(bus, address, size)
        error = write_bytes(bus, address, bytes(data))
        expected = 0 if access == "RW" else (E.ACCESS if p2 else P1Error.RANGE)
        assert error == expected, (item, error)
    covered = {a for address, size, *_ in rows for a in range(address, address + size)}
    end = max(covered) + 1
    for address in sorted(set(range(end)) - covered):
        error = write_bytes(bus, address, b"\x00")
        assert error == (E.DATA_RANGE if p2 else P1Error.RANGE), address
    assert read_bytes(bus, end - 1, 1)[0] == 0
    assert read_bytes(bus, end, 1) == ((E.ACCESS if p2 else P1Error.RANGE), b"")


@pytest.mark.parametrize("name", sorted(TRANSCRIPTIONS))
def test_the_items_orientbridge_drives_sit_where_the_emanual_puts_them(name):
    places = {(address, size) for address, size, *_ in TRANSCRIPTIONS[name]}
    model = get_model(name)
    for role, item in model.items.items():
        assert (item.address, item.size) in places, role
