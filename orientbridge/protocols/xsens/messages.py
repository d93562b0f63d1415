"""The Xbus messages of an Xsens MTi's configuration, both ways (what `setup` sends and the
simulated MTi answers): message ids, error and baud codes, output-configuration lists, and a
scanner of the frames in a byte buffer. Sources: ``firmware_protocols/xsens/SPEC.md``,
"Set-up".

Every message the host sends is acknowledged by the message id + 1 (with data or without); a
failure is answered by Error (0x42) with a code byte instead.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = [
    "BAUD_CODES",
    "ERROR_CODES",
    "Frame",
    "decode_output_configuration",
    "encode_output_configuration",
    "option_flags",
    "split_frames",
]

# message ids (requests; the ack is the id + 1)
REQ_DID = 0x00  # -> DeviceID 0x01, u32
GO_TO_MEASUREMENT = 0x10
REQ_FW_REV = 0x12  # -> FirmwareRev 0x13: major, minor, revision (then build, svn on newer units)
SET_BAUDRATE = 0x18  # data: 1 code byte (none: ReqBaudrate -> 0x19 with the code)
REQ_PRODUCT_CODE = 0x1C  # -> ProductCode 0x1D, ASCII
GO_TO_CONFIG = 0x30
WAKE_UP = 0x3E  # sent by the device at power-up
RESET = 0x40
ERROR = 0x42
SET_OPTION_FLAGS = 0x48  # data: set-flags u32, clear-flags u32
SET_OUTPUT_CONFIGURATION = 0xC0  # data: N x (DataID u16, frequency u16); none: the request

#: option flag: Set* messages do not store their setting in non-volatile memory
DISABLE_AUTO_STORE = 0x00000001
#: frequency of an item with no rate of its own (time, status): with every packet
EVERY_PACKET = 0xFFFF

#: Error (0x42) codes and their meaning (Xsens SDK xsresultvalue.h; mtdef.py of ethzasl)
ERROR_CODES = {
    3: "period invalid",
    4: "message invalid or not implemented",
    30: "timer overflow",
    32: "baud rate invalid",
    33: "invalid parameter",
    40: "device error",
    41: "data overflow (the output does not fit the baud rate)",
    42: "buffer overflow",
    49: "invalid filter profile",
    50: "non-volatile settings invalid",
}

#: SetBaudrate codes (Xsens SDK xsbaudcode.h; 0x0E, 3.5 or 3.6864 Mbaud, left out: the
#: documents disagree)
BAUD_CODES = {
    4800: 0x0B,
    9600: 0x09,
    14400: 0x08,
    19200: 0x07,
    28800: 0x06,
    38400: 0x05,
    57600: 0x04,
    76800: 0x03,
    115200: 0x02,
    230400: 0x01,
    460800: 0x00,
    921600: 0x0A,
    2000000: 0x0C,
    4000000: 0x0D,
}
BAUD_OF_CODE = {code: baud for baud, code in BAUD_CODES.items()} | {0x80: 921600}

_ITEM = struct.Struct(">HH")


@dataclass(frozen=True)
class Frame:
    """One checksummed Xbus frame found in a buffer: its message id, data, and end offset."""

    mid: int
    data: bytes
    end: int


def split_frames(buf: bytes | bytearray, bid: int = 0xFF) -> list[Frame]:
    """The frames of bus id ``bid`` with a valid checksum in ``buf``, in order (anything else,
    a cut frame at the end included, is stepped over)."""
    out = []
    pos = 0
    n = len(buf)
    while True:
        start = buf.find(bytes((0xFA, bid)), pos)
        if start < 0 or start + 4 > n:
            return out
        length = buf[start + 3]
        head = 4
        if length == 0xFF:
            if start + 6 > n:
                return out
            length = buf[start + 4] << 8 | buf[start + 5]
            head = 6
        end = start + head + length + 1
        if end > n:
            return out
        if sum(buf[start + 1 : end]) & 0xFF:
            pos = start + 1
            continue
        out.append(Frame(buf[start + 2], bytes(buf[start + head : end - 1]), end))
        pos = end


def encode_output_configuration(items: list[tuple[int, int]]) -> bytes:
    """SetOutputConfiguration data: (DataID, frequency Hz or `EVERY_PACKET`) pairs."""
    return b"".join(_ITEM.pack(data_id, freq) for data_id, freq in items)


def decode_output_configuration(data: bytes) -> list[tuple[int, int]] | None:
    """The (DataID, frequency) pairs of an OutputConfiguration list (None if malformed)."""
    if len(data) % 4:
        return None
    return [_ITEM.unpack_from(data, i) for i in range(0, len(data), 4)]


def option_flags(set_flags: int = 0, clear_flags: int = 0) -> bytes:
    """SetOptionFlags data: the flags to set, then the flags to clear (u32 each)."""
    return struct.pack(">II", set_flags, clear_flags)
