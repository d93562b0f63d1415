"""Whatever bytes arrive, the simulated bus neither raises nor stops answering."""

from hypothesis import example, given, settings
from hypothesis import strategies as st

from orientbridge.dynamixel import packets as pk
from orientbridge.dynamixel.packets import Instruction as I
from tests.dxlsim.helpers import ask, make_bus, transact

INSTRUCTIONS = [int(i) for i in I] + [0x00, 0x7F, 0xFF]
#: The longest frame Protocol 2.0 can express (header, ID, a 16-bit length and what it counts).
#: The splitter's default bound is the SDK's 1024-byte buffer, a client's limit: a Fast Sync
#: Read of 1024 bytes is answered by one longer (well-formed) frame, each slot padded to length.
LONGEST_FRAME = len(pk.HEADER_P2) + 1 + 2 + 0xFFFF


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=200))
def test_garbage_is_skipped_and_the_next_packet_answered(garbage):
    bus = make_bus((1,))
    transact(bus, garbage)
    bus.splitter.reset()  # a real servo drops a partial packet after a 1.5 ms gap
    assert ask(bus, 1, I.PING) is not None


@settings(max_examples=150, deadline=None)
@given(
    protocol=st.sampled_from([1, 2]),
    dxl_id=st.sampled_from([1, 2, 0xFE]),
    instruction=st.sampled_from(INSTRUCTIONS),
    params=st.binary(max_size=24),
)
@example(protocol=2, dxl_id=0xFE, instruction=int(I.FAST_SYNC_READ), params=b"\x00\x00\x00\x04\x01")
def test_any_valid_frame_with_any_params_is_handled(protocol, dxl_id, instruction, params):
    bus = make_bus((1, 2), model="XM430-W350" if protocol == 2 else "MX-28", baudrate=1_000_000)
    reply = transact(bus, pk.encode_instruction(dxl_id, instruction, params, protocol))
    splitter = pk.PacketSplitter(protocol, "status", max_frame=LONGEST_FRAME)
    splitter.feed(reply)
    assert splitter.stats.crc_errors == 0 and splitter.stats.skipped_bytes == 0
    bus.advance(0.5)  # reboots and factory resets are over
    for servo in bus.servo_list:  # put back what a random write may have changed
        servo.set("status_return_level", 2)
        servo.set("id", bus.servo_list.index(servo) + 1)
        servo.set("baud_rate", servo.model.baud_value(1_000_000))
    assert ask(bus, 1, I.PING) is not None
