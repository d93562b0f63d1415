"""MIP command packets both ways: what a host sends (descriptor sets 0x01 base and 0x0C 3DM) and
how a reply is read (the ACK/NACK field 0xF1 and the data fields after it), from the DCP manuals
(3DM-GX5-45 DCP §2.1-2.2, the 3DM-CV7 online manual's command pages, mip_sdk's
``commands_base.h`` / ``commands_3dm.h``; sources in ``firmware_protocols/mip/SPEC.md``).

Used by the set-up conversation (`setup`) and the simulated unit (`sim`), so both sides speak
the same descriptors; the packet layout is `parser.encode_packet` / `split_packets`.
"""

from __future__ import annotations

from dataclasses import dataclass

from orientbridge.protocols.mip.parser import SYNC, encode_packet, fletcher16

__all__ = [
    "ACK_CODES",
    "BASE_SET",
    "COMMAND_SET",
    "Packet",
    "command",
    "split_packets",
]

BASE_SET = 0x01  # base commands: ping, idle, device info, resume, reset
COMMAND_SET = 0x0C  # 3DM commands: message format, base rate, streams, settings, baud
FIELD_ACK = 0xF1

# (set, descriptor) of the commands used
PING = (BASE_SET, 0x01)
SET_IDLE = (BASE_SET, 0x02)
DEVICE_INFO = (BASE_SET, 0x03)
DEVICE_DESCRIPTORS = (BASE_SET, 0x04)
RESUME = (BASE_SET, 0x06)
RESET = (BASE_SET, 0x7E)
MESSAGE_FORMAT = (COMMAND_SET, 0x0F)
BASE_RATE = (COMMAND_SET, 0x0E)
DATASTREAM = (COMMAND_SET, 0x11)
DEVICE_SETTINGS = (COMMAND_SET, 0x30)
UART_BAUD = (COMMAND_SET, 0x40)
#: Datastream Control's legacy stream ids, which Generation 5 units (3DM-GX5, CV5) take instead
#: of the descriptor set (mip_sdk commands_3dm.h: LEGACY_IMU_STREAM 1, LEGACY_GNSS_STREAM 2,
#: LEGACY_FILTER_STREAM 3; 0 = all streams)
LEGACY_STREAM = {0x80: 1, 0x81: 2, 0x82: 3}
#: function selectors of the settings commands
APPLY, READ, SAVE, LOAD, DEFAULT = 1, 2, 3, 4, 5
#: reply data field descriptor of each command that answers with data
REPLY_FIELD = {
    DEVICE_INFO: 0x81,
    DEVICE_DESCRIPTORS: 0x82,
    MESSAGE_FORMAT: 0x8F,
    BASE_RATE: 0x8E,
    UART_BAUD: 0x87,
}
#: ACK/NACK error codes (3DM-CV7 manual, MIP common types)
ACK_CODES = {
    0: "OK",
    1: "unknown command",
    2: "invalid checksum",
    3: "invalid parameter",
    4: "command failed",
    5: "command timeout",
    6: "unknown descriptor set",
}


def command(which: tuple[int, int], data: bytes = b"") -> bytes:
    """The packet of command ``which`` = (set, descriptor) with its field ``data``."""
    desc_set, desc = which
    return encode_packet(desc_set, [(desc, data)])


@dataclass(frozen=True)
class Packet:
    """A MIP packet: its descriptor set and fields as (descriptor, data) in order."""

    desc_set: int
    fields: tuple[tuple[int, bytes], ...]

    def field(self, desc: int) -> bytes | None:
        for d, data in self.fields:
            if d == desc:
                return data
        return None

    def ack(self, desc: int) -> int | None:
        """The error code of the ACK/NACK field echoing command ``desc`` (None: none here)."""
        for d, data in self.fields:
            if d == FIELD_ACK and len(data) == 2 and data[0] == desc:
                return data[1]
        return None


def split_packets(buf: bytes | bytearray) -> list[Packet]:
    """The whole packets in ``buf`` whose Fletcher checksum holds (garbage and torn ones are
    passed over)."""
    out: list[Packet] = []
    i = 0
    n = len(buf)
    while True:
        start = buf.find(SYNC, i)
        if start < 0 or start + 4 > n:
            return out
        end = start + 6 + buf[start + 3]
        if end > n:
            return out
        if fletcher16(buf[start : end - 2]) != buf[end - 2] << 8 | buf[end - 1]:
            i = start + 1
            continue
        fields, j = [], start + 4
        while j < end - 2:
            length = buf[j]
            if length < 2 or j + length > end - 2:
                break
            fields.append((buf[j + 1], bytes(buf[j + 2 : j + length])))
            j += length
        out.append(Packet(buf[start + 2], tuple(fields)))
        i = end
