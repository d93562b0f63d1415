"""A reply is never taken for another request's: dynamixel-sdk's trap, and the bus's guard.

The trap (issue 17): dynamixel-sdk accepts any status packet of the right ID as the reply to the
request waiting, whatever its LEN. A Present Position reply that comes late, while the host
waits for the 1-byte Hardware Error Status, reads as its low byte: 0x3C = overheating, motor
encoder, electrical shock and overload, a fault no servo had.
"""

import pytest
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, PacketHandler

from orientbridge.dynamixel import packets as pk
from orientbridge.dynamixel.errors import HW_OVERLOAD, CommunicationError, HardwareError
from orientbridge.dynamixel.packets import Instruction as I
from orientbridge.dynamixel.replies import ReplyGuard, expected_replies

#: Present Position 0x073C (1852): its low byte reads as four hardware-error bits
POSITION = 0x073C
HW_STATUS = 70


def reply_before(sim, when, frame):
    """Let ``frame`` reach the host ahead of the replies to the first instruction that
    ``when(packet)`` accepts, as a late reply to an earlier request would."""
    dispatch = sim._dispatch
    sent = []

    def dispatch_with_a_late_reply(packet, t):
        if not sent and when(packet):
            sent.append(t)
            sim.send(frame, t)
        dispatch(packet, t)

    sim._dispatch = dispatch_with_a_late_reply
    return sent


def reads_item(address):
    def when(packet):
        p = packet.params
        return packet.instruction in (I.READ, I.SYNC_READ) and (p[0] | p[1] << 8) == address

    return when


def late_position_reply(dxl_id=1, error=0):
    return pk.encode_status(dxl_id, error, POSITION.to_bytes(4, "little"))


def test_the_sdk_takes_a_late_position_reply_for_hardware_error_status(open_sim):
    """The mechanism, on the SDK alone (no guard): the late reply's low byte is the fault."""
    bus, sim = open_sim("ids=1&clock=virtual")
    sent = reply_before(sim, reads_item(HW_STATUS), late_position_reply())
    value, result, error = PacketHandler(2.0).read1ByteTxRx(bus.port_handler, 1, HW_STATUS)
    assert sent and result == COMM_SUCCESS and error == 0
    assert value == 0x3C == 0x04 | 0x08 | 0x10 | 0x20  # heat, encoder, shock, overload
    assert sim.servo(1).get("hardware_error_status") == 0  # the servo has no fault at all


#: From a traced quit (follow at 3 % of each fault, the guard and the confirmation taken out):
#: ID 1's Present Position reply 0x0A1D came late, while the SDK's Sync Read of Hardware Error
#: Status waited for ID 1's 1-byte reply; its low byte is the four faults follow reported.
TRACED_POSITION = 0x0A1D


def test_the_sdk_sync_read_turns_a_late_position_into_the_traced_quits_four_faults(open_sim):
    """The traced quit on the SDK's own Sync Read path (syncReadTx + readRx, as the bus reads
    item 70 of every servo at once): a late LEN 8 packet of ID 1 answers readRx(1, 1)."""
    bus, sim = open_sim("ids=1,2&clock=virtual")
    frame = pk.encode_status(1, 0, TRACED_POSITION.to_bytes(4, "little"))
    sent = reply_before(sim, reads_item(HW_STATUS), frame)
    sdk, port = PacketHandler(2.0), bus.port_handler
    assert sdk.syncReadTx(port, HW_STATUS, 1, [1, 2], 2, False) == COMM_SUCCESS
    data, result, error = sdk.readRx(port, 1, 1)
    assert sent and result == COMM_SUCCESS and error == 0  # no alert bit: no servo in fault
    fault = HardwareError(1, data[0])
    assert fault.faults == ["input voltage", "overheating", "motor encoder", "electrical shock"]
    assert [sim.servo(i).get("hardware_error_status") for i in (1, 2)] == [0, 0]
    data, result, _ = sdk.readRx(port, 2, 1)  # passes over ID 1's true reply (0) to ID 2's
    assert result == COMM_SUCCESS and data == [0]
    # the bus, on the same line: the packet is refused for its LEN, the true status read
    for i in (1, 2):
        bus.add_servo(i)
    sent = reply_before(sim, reads_item(HW_STATUS), frame)
    faults = bus.read_hardware_errors([1, 2])
    assert sent and set(faults) == {1, 2} and not any(faults.values())
    assert bus.stats.wrong_length == 1 and bus.stats.unconfirmed_hardware_errors == 0


@pytest.mark.parametrize("group", [False, True])
def test_the_bus_refuses_the_late_reply_and_reads_the_true_status(open_sim, group):
    bus, sim = open_sim("ids=1,2&clock=virtual")
    for i in (1, 2):
        bus.add_servo(i)
    sent = reply_before(sim, reads_item(HW_STATUS), late_position_reply())
    if group:
        faults = bus.read_hardware_errors([1, 2])
        assert set(faults) == {1, 2} and not any(faults.values())
    else:
        assert bus.read_item(1, "hardware_error_status") == 0
    assert sent
    assert bus.stats.wrong_length == 1  # refused: LEN 8 answers no 1-byte read
    assert bus.stats.unconfirmed_hardware_errors == 0  # it never got that far


def test_a_fault_needs_the_alert_bit_and_a_second_read_that_agrees(open_sim):
    bus, sim = open_sim("ids=1,2&clock=virtual")
    for i in (1, 2):
        bus.add_servo(i)
    # A reply of the right shape (1 data byte) but without the alert bit of a servo in fault
    sent = reply_before(sim, reads_item(HW_STATUS), pk.encode_status(1, 0, bytes((0x3C,))))
    faults = bus.read_hardware_errors([1, 2])
    assert sent and not any(faults.values())
    assert bus.stats.unconfirmed_hardware_errors == 1
    # A real fault: the servo sets the alert bit in every reply, and it is still there.
    sim.servo(2).set("shutdown", 0)  # latched without shutting the servo down
    sim.servo(2).inject_hardware_error(HW_OVERLOAD)
    faults = bus.read_hardware_errors([1, 2])
    assert not faults[1] and faults[2].overload and faults[2].alert
    assert bus.stats.unconfirmed_hardware_errors == 1


def test_a_group_reply_that_comes_before_its_turn_is_kept_for_it(open_sim):
    """The SDK's readRx(1) throws away ID 2's reply while it waits for ID 1's (dropped); the
    guard keeps it, so only ID 1 needs a second read."""
    bus, sim = open_sim("ids=1,2&clock=virtual")
    for i in (1, 2):
        bus.add_servo(i)
    apply = sim.faults.apply
    dropped = []

    def drop_first_reply_of_id_1(frame):
        if not dropped and frame[4] == 1:
            dropped.append(frame)
            return None, 0.0
        return apply(frame)

    sim.faults.apply = drop_first_reply_of_id_1
    before = sim.stats.instructions
    positions = bus.read_present_positions([1, 2])
    assert dropped and set(positions) == {1, 2}
    assert sim.stats.instructions - before == 2  # the sync read, then ID 1 alone
    assert bus.stats.held_replies == 1 and bus.stats.read_misses == 0
    assert bus.stats.timeouts == 1 and bus.stats.unaccounted == 0


def test_counters_add_up_and_no_value_is_another_items_under_heavy_faults(open_sim):
    """1-byte items (Hardware Error Status 0, Bus Watchdog 5) read between 4-byte positions,
    with 10 % of replies dropped, corrupted and 20 ms late (past the timeout and the drain
    after it): every value read is the item's own. (Without the guard, a Bus Watchdog read
    soon returns a Hardware Error Status reply's 0.)"""
    bus, sim = open_sim("ids=1,2&drop=0.1&corrupt=0.1&late=0.1&late_ms=20&seed=11&clock=virtual")
    # how late a reply can come is measured on the simulated wire's clock (the virtual clock
    # runs slower than real time while the host is busy, so late replies come later in it)
    bus.guard.clock = sim.clock.now
    for i in (1, 2):
        for _ in range(5):
            try:
                bus.add_servo(i)
                break
            except CommunicationError:  # setup may itself meet a fault: try again
                continue
    for i in (1, 2):
        sim.servo(i).set("bus_watchdog", 5)  # armed, torque off: it never trips
        sim.servo(i).set("present_position", POSITION)
    seen = {"hardware_error_status": set(), "bus_watchdog": set()}
    for _ in range(60):
        bus.read_present_positions([1, 2])
        for role, values in seen.items():
            values.update(bus.read_items({1: role, 2: role}).values())
        assert not any(bus.read_hardware_errors([1, 2]).values())
    stats = bus.stats
    assert seen == {"hardware_error_status": {0}, "bus_watchdog": {5}}
    assert sim.faults.counters.late > 5 and sim.faults.counters.dropped > 5
    assert stats.unaccounted == 0 and stats.timeouts > 0 and stats.crc_errors > 0


# --- the guard on its own, on a hand-moved clock ----------------------------------------------


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _read(dxl_id, address, length):
    return list(pk.encode_instruction(dxl_id, I.READ, pk.read_params(address, length)))


def _status(dxl_id, data=b"", error=0):
    packet = pk.encode_status(dxl_id, error, data)
    return list(packet)  # unstuffed here: no FF FF FD in these payloads


def test_expected_replies_from_the_instructions_own_bytes():
    assert expected_replies(_read(1, 132, 4), 2) == {1: 8}
    sync = pk.encode_instruction(0xFE, I.SYNC_READ, pk.sync_read_params(70, 1, [1, 2]))
    assert expected_replies(sync, 2) == {1: 5, 2: 5}
    bulk = pk.encode_instruction(0xFE, I.BULK_READ, pk.bulk_read_params([(1, 132, 4), (2, 146, 1)]))
    assert expected_replies(bulk, 2) == {1: 8, 2: 5}
    assert expected_replies(pk.encode_instruction(3, I.PING), 2) == {3: 7}
    write = pk.encode_instruction(1, I.WRITE, pk.write_params(64, b"\x01"))
    assert expected_replies(write, 2) == {1: 4}
    sync_write = pk.encode_instruction(
        0xFE, I.SYNC_WRITE, pk.sync_write_params(116, 4, {1: bytes(4)})
    )
    assert expected_replies(sync_write, 2) == {}
    p1_read = pk.encode_instruction(1, I.READ, pk.read_params(36, 2, protocol=1), protocol=1)
    assert expected_replies(p1_read, 1) == {1: 4}


def test_a_reply_that_timed_out_is_refused_later_as_stale_and_reads_are_padded_meanwhile():
    clock = Clock()
    guard = ReplyGuard(2.0, late_reply_s=0.1, clock=clock)
    guard.begin_operation()
    guard.on_instruction(_read(1, 132, 4))
    guard.missed(None, COMM_RX_TIMEOUT)  # ID 1's position reply did not come
    assert guard.outstanding == [(1, 8, 0.1)]
    assert guard.padding({1: 4}, 8) == 0  # a retry asks the same: its late reply fits

    guard.begin_operation()  # the next question to ID 1 ...
    assert guard.padding({1: 4}, 8) == 1  # ... a position read: one byte longer
    assert guard.padding({2: 4}, 8) == 0  # another servo is not concerned
    assert guard.collides({1: 8}) == 0.1  # a request that cannot be lengthened waits
    guard.on_instruction(_read(1, 132, 5))
    assert guard.judge(_status(1, bytes(4))) == "refuse"  # the late one comes: refused
    assert guard.counters.stale == 1 and guard.outstanding == []
    assert guard.judge(_status(1, bytes(5))) == "accept"

    guard.begin_operation()
    guard.on_instruction(_read(2, 132, 4))
    guard.missed(None, COMM_RX_TIMEOUT)
    clock.t = 0.2  # longer than a reply can be late: forgotten
    guard.begin_operation()
    assert guard.outstanding == [] and guard.padding({2: 4}, 8) == 0


def test_a_refusal_may_come_without_data_and_other_ids_are_refused():
    guard = ReplyGuard(2.0)
    guard.begin_operation()
    guard.on_instruction(_read(1, 700, 4))
    assert guard.judge(_status(1, error=pk.StatusError.ACCESS)) == "accept"
    assert guard.judge(_status(1)) == "refuse"  # LEN 4 with no error: a write's reply
    assert guard.judge(_status(3, bytes(4))) == "refuse"
    assert guard.counters.wrong_length == 1 and guard.counters.unexpected_id == 1


def test_after_a_reply_that_did_not_come_the_next_read_asks_for_another_length(open_sim):
    bus, sim = open_sim("ids=1&clock=virtual", retries=0)
    bus.add_servo(1)
    apply, dispatch = sim.faults.apply, sim._dispatch
    reads = []
    sim.faults.apply = lambda frame: (None, 0.0) if not reads[1:] else apply(frame)

    def note_reads(packet, t):
        if packet.instruction == I.READ:
            reads.append(packet.params[2] | packet.params[3] << 8)
        dispatch(packet, t)

    sim._dispatch = note_reads
    with pytest.raises(CommunicationError):
        bus.read_item(1, "present_position")  # its reply is lost: it may still come late
    assert bus.read_item(1, "present_position") == sim.servo(1).get("present_position")
    assert reads == [4, 5] and bus.stats.padded_reads == 1  # one byte more: LEN 9, not 8
