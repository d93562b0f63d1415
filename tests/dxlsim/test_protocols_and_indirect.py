"""X series in Protocol 1.0 (and switching by Protocol Type), mixed-protocol buses, indirect
addressing, factory values, Clear Multi-Turn, and what malformed packets get."""

import pytest

from orientbridge.dxlsim import ManualClock, SimBus, SimOptions, SimServo
from orientbridge.dynamixel import packets as pk
from orientbridge.dynamixel.models import get_model
from orientbridge.dynamixel.packets import Instruction as I
from orientbridge.dynamixel.packets import P1Error
from orientbridge.dynamixel.packets import StatusError as E
from tests.dxlsim.helpers import transact

XM, AX = get_model("XM430-W350"), get_model("AX-12A")
TORQUE, GOAL, PRESENT, PROTOCOL_TYPE = 64, 116, 132, 13


def bus_of(*servos) -> SimBus:
    return SimBus(servos, clock=ManualClock(auto_advance=True), match_baud=False)


def ask(bus, protocol, dxl_id, instruction, params=b""):
    """One raw transaction in ``protocol``: the decoded status, or None if none came back."""
    reply = transact(bus, pk.encode_instruction(dxl_id, instruction, params, protocol))
    packets = pk.PacketSplitter(protocol, "status").feed(reply)
    return packets[0] if packets else None


def write(bus, protocol, dxl_id, address, value, size):
    params = pk.write_params(address, pk.le_bytes(value, size), protocol)
    return ask(bus, protocol, dxl_id, I.WRITE, params)


def read(bus, protocol, dxl_id, address, size):
    status = ask(bus, protocol, dxl_id, I.READ, pk.read_params(address, size, protocol))
    if status is None or not status.params:
        return None
    return int.from_bytes(status.params, "little", signed=size == 4)


def test_an_x_series_servo_in_protocol_1_keeps_its_x_table():
    bus = bus_of(SimServo(XM, 1, protocol=1))
    assert ask(bus, 2, 1, I.PING) is None  # deaf to 2.0
    assert ask(bus, 1, 1, I.PING).error == 0
    assert read(bus, 1, 1, 0, 2) == 1020  # what the SDK's P1 ping reads for the model
    assert read(bus, 1, 1, PROTOCOL_TYPE, 1) == 1
    assert write(bus, 1, 1, TORQUE, 1, 1).error == 0
    assert write(bus, 1, 1, GOAL, 3000, 4).error == 0
    bus.advance(2.0)
    assert read(bus, 1, 1, PRESENT, 4) == 3000
    assert write(bus, 1, 1, GOAL, 5000, 4).error == P1Error.RANGE  # a Data Range error in 1.0
    # 1.0 has no Data Length error: a 2-byte write to the 4-byte goal replaces its low bytes
    assert write(bus, 1, 1, GOAL, 1000, 2).error == 0
    assert bus.servo(1).goal_raw == 1000
    assert write(bus, 1, 1, 9, 0, 1).error == P1Error.RANGE  # EEPROM with torque on: refused


def test_writing_protocol_type_switches_after_the_status_of_that_write():
    bus = bus_of(SimServo(XM, 1))
    status = write(bus, 2, 1, PROTOCOL_TYPE, 1, 1)
    assert status is not None and status.protocol == 2 and status.error == 0
    assert ask(bus, 2, 1, I.PING) is None
    assert ask(bus, 1, 1, I.PING).error == 0
    assert write(bus, 1, 1, PROTOCOL_TYPE, 2, 1).error == 0
    assert ask(bus, 1, 1, I.PING) is None
    assert ask(bus, 2, 1, I.PING).params == pk.u16(1020) + bytes((52,))
    assert write(bus, 2, 1, PROTOCOL_TYPE, 1, 1).error == 0
    assert ask(bus, 1, 1, I.FACTORY_RESET).error == 0  # factory values: Protocol Type 2
    bus.advance(0.2)
    bus.baudrate = 57600  # ...and Baud Rate 1 = 57600
    assert ask(bus, 2, 1, I.PING).error == 0


def test_protocol_1_is_refused_where_the_servo_cannot_speak_it():
    with pytest.raises(ValueError, match=r"XL330-M288 speaks Protocol 2\.0, not 1"):
        SimOptions.from_query("model=XL330-M288&protocol=1")
    with pytest.raises(ValueError, match=r"AX-12A speaks Protocol 1\.0, not 2"):
        SimOptions.from_query("ids=1,2&model=1:AX-12A&protocol=1:2")
    with pytest.raises(ValueError, match="type protocol=1, protocol=2 or per ID"):
        SimOptions.from_query("protocol=3")
    xl = SimServo(get_model("XL330-M288"), 1)
    bus = bus_of(xl)
    assert write(bus, 2, 1, PROTOCOL_TYPE, 1, 1).error == 0  # accepted, but not a 1.0 servo
    assert ask(bus, 2, 1, I.PING).error == 0


def test_a_mixed_bus_from_the_per_id_model_and_protocol_spelling():
    options = SimOptions.from_query(
        "ids=1,2,3&model=1:AX-12A,2:XM430-W350,3:XM430-W350&protocol=3:1"
    )
    assert options.protocols == {1: 1, 2: 2, 3: 1} and options.protocol is None
    bus = options.build(1_000_000, match_baud=False)
    bus.clock = ManualClock(auto_advance=True)
    assert ask(bus, 1, 1, I.PING).error == 0 and ask(bus, 2, 1, I.PING) is None
    assert ask(bus, 2, 2, I.PING).error == 0 and ask(bus, 1, 2, I.PING) is None
    assert read(bus, 1, 3, 0, 2) == 1020
    # a 1.0 sync write reaches the 1.0 servos only; a 2.0 one the 2.0 servo
    for dxl_id in (1, 2, 3):
        protocol = 2 if dxl_id == 2 else 1
        assert write(bus, protocol, dxl_id, 24 if dxl_id == 1 else TORQUE, 1, 1).error == 0
    p1_goals = pk.sync_write_params(30, 2, {1: pk.le_bytes(600, 2)}, 1)
    p2_goals = pk.sync_write_params(GOAL, 4, {2: pk.le_bytes(2500, 4), 3: pk.le_bytes(9, 4)})
    transact(bus, pk.encode_instruction(0xFE, I.SYNC_WRITE, p1_goals, 1))
    transact(bus, pk.encode_instruction(0xFE, I.SYNC_WRITE, p2_goals, 2))
    assert (bus.servo(1).goal_raw, bus.servo(2).goal_raw, bus.servo(3).goal_raw) == (
        600,
        2500,
        2048,
    )


def test_indirect_addresses_map_reads_writes_and_sync_reads():
    bus = bus_of(SimServo(XM, 1))
    assert [read(bus, 2, 1, 168 + 2 * k, 2) for k in (0, 1, 27)] == [224, 225, 251]
    assert read(bus, 2, 1, 578, 2) == 634
    for k in range(4):  # Indirect Address 1-4 -> Goal Position, 5 -> LED
        assert write(bus, 2, 1, 168 + 2 * k, GOAL + k, 2).error == 0
    assert write(bus, 2, 1, 176, 65, 2).error == 0
    for k in range(4):  # Indirect Address 29-32 -> Present Position (the second block)
        assert write(bus, 2, 1, 578 + 2 * k, PRESENT + k, 2).error == 0
    assert write(bus, 2, 1, TORQUE, 1, 1).error == 0
    params = pk.write_params(224, pk.le_bytes(3000, 4) + b"\x01")
    assert ask(bus, 2, 1, I.WRITE, params).error == 0
    assert bus.servo(1).goal_raw == 3000 and bus.servo(1).get("led") == 1
    assert read(bus, 2, 1, 224, 4) == 3000
    bus.advance(2.0)
    reply = transact(
        bus, pk.encode_instruction(0xFE, I.SYNC_READ, pk.sync_read_params(634, 4, [1]))
    )
    assert int.from_bytes(pk.decode_packet(reply).params, "little") == 3000
    # the mapped item's rules apply: out-of-range goal, read-only present position, EEPROM
    assert ask(bus, 2, 1, I.WRITE, pk.write_params(224, pk.le_bytes(5000, 4))).error == E.DATA_RANGE
    assert ask(bus, 2, 1, I.WRITE, pk.write_params(634, pk.le_bytes(1, 4))).error == E.ACCESS
    assert write(bus, 2, 1, 168, 9, 2).error == E.DATA_RANGE  # not a RAM address
    assert write(bus, 2, 1, 168, 662, 2).error == E.DATA_RANGE  # past the table


def test_bulk_write_and_bulk_read_through_indirect_data():
    bus = bus_of(SimServo(XM, 1), SimServo(XM, 2))
    for dxl_id in (1, 2):
        for k in range(4):  # Indirect Data 1-4 -> Goal Position, 29-32 -> Present Position
            assert write(bus, 2, dxl_id, 168 + 2 * k, GOAL + k, 2).error == 0
            assert write(bus, 2, dxl_id, 578 + 2 * k, PRESENT + k, 2).error == 0
        assert write(bus, 2, dxl_id, TORQUE, 1, 1).error == 0
    goals = [(1, 224, pk.le_bytes(1500, 4)), (2, 224, pk.le_bytes(2600, 4))]
    bulk_write = pk.encode_instruction(0xFE, I.BULK_WRITE, pk.bulk_write_params(goals))
    assert transact(bus, bulk_write) == b""  # broadcast: no status
    assert bus.servo(1).goal_raw == 1500 and bus.servo(2).goal_raw == 2600
    bus.advance(2.0)
    params = pk.bulk_read_params([(1, 634, 4), (2, 634, 4)])
    replies = pk.PacketSplitter(2, "status").feed(
        transact(bus, pk.encode_instruction(0xFE, I.BULK_READ, params))
    )
    assert [(r.dxl_id, int.from_bytes(r.params, "little")) for r in replies] == [
        (1, 1500),
        (2, 2600),
    ]


def test_x330_has_one_block_of_twenty_indirect_items_at_208():
    bus = bus_of(SimServo(get_model("XL330-M288"), 1))
    assert read(bus, 2, 1, 168, 2) == 208 and read(bus, 2, 1, 206, 2) == 227
    assert ask(bus, 2, 1, I.READ, pk.read_params(578, 2)).error == E.ACCESS  # no second block


def test_factory_values_of_the_e_manual_tables():
    ax = SimServo(AX, 1, position_raw=700)
    assert [ax.get(r) for r in ("cw_compliance_slope", "ccw_compliance_slope")] == [32, 32]
    assert [ax.get(r) for r in ("cw_compliance_margin", "ccw_compliance_margin")] == [1, 1]
    assert ax.goal_raw == 700  # Goal Position = Present Position at power-up
    xm = SimServo(XM, 1, position_raw=1000)
    assert xm.goal_raw == 1000 and xm.get("protocol_type") == 2
    bus = bus_of(xm)
    assert write(bus, 2, 1, TORQUE, 1, 1).error == 0
    bus.advance(0.5)
    assert bus.servo(1).position_raw == 1000  # torque on at power-up values: no jump


def test_clear_multi_turn_folds_present_and_goal_so_the_servo_stays():
    bus = bus_of(SimServo(XM, 1))
    assert write(bus, 2, 1, 11, 4, 1).error == 0  # extended position
    assert write(bus, 2, 1, TORQUE, 1, 1).error == 0
    assert write(bus, 2, 1, GOAL, 10_000, 4).error == 0
    assert ask(bus, 2, 1, I.CLEAR, b"\x01\x44\x58\x4c\x22").error == E.RESULT_FAIL  # moving
    bus.advance(5.0)
    assert read(bus, 2, 1, PRESENT, 4) == 10_000
    assert ask(bus, 2, 1, I.CLEAR, b"\x01\x44\x58\x4c\x22").error == 0
    assert read(bus, 2, 1, PRESENT, 4) == 10_000 % 4096
    bus.advance(1.0)
    assert read(bus, 2, 1, PRESENT, 4) == 10_000 % 4096  # holds there
    assert bus.servo(1).goal_raw == 10_000 % 4096


def test_malformed_packets_get_what_servos_give_and_are_counted():
    bus = bus_of(SimServo(XM, 1))
    frame = bytearray(pk.encode_instruction(1, I.PING))
    frame[-1] ^= 0xFF
    status = pk.decode_packet(transact(bus, bytes(frame)))
    assert status.error == E.CRC and bus.stats.crc_errors == 1
    assert ask(bus, 2, 1, 0x77).error == E.INSTRUCTION  # unknown instruction
    assert ask(bus, 2, 1, I.READ, b"\x84\x00").error == E.DATA_LENGTH  # short READ params
    assert bus.stats.refused == 3
    assert transact(bus, pk.encode_instruction(1, I.PING, b"", 1)) == b""  # 1.0 to a 2.0 servo
    assert transact(bus, b"\xff\xff\xfd\x00\x01\xff\xff") == b""  # LEN past any frame
    assert bus.splitter.stats.skipped_bytes > 0
    assert ask(bus, 2, 1, I.PING).error == 0  # still answering
