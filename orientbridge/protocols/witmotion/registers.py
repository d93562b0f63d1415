"""The WitMotion configuration registers and the host's commands, both ways (what `setup`
sends and the simulated unit takes): ``FF AA REG DATAL DATAH`` writes (no checksum, never
answered), the ``FF AA 27 REG 00`` read answered by a ``55 5F`` packet with four registers, and
the codes of the rate and baud registers. Sources: ``firmware_protocols/witmotion/SPEC.md``,
"Set-up".
"""

from __future__ import annotations

import struct

__all__ = [
    "BAUD_CODES",
    "RATE_CODES",
    "RSW_BITS",
    "read_reply",
    "read_request",
    "split_writes",
    "unlock",
    "write",
]

PREFIX = b"\xff\xaa"
SAVE = 0x00  # value 0: save to flash; 0x00FF: restart; 0x0001: factory settings
RSW = 0x02  # which packets the unit sends (bit n: packet 0x50 + n)
RRATE = 0x03  # output rate code
BAUD = 0x04  # baud code
READADDR = 0x27  # read four registers from the one given
VERSION = 0x2E
KEY = 0x69  # write 0xB588 to unlock the registers for 10 s
UNLOCK_VALUE = 0xB588
REPLY = 0x5F  # the packet type of a register read's reply

#: RSW bit of each output (temperature rides in the accel and gyro packets)
RSW_BITS = {"time": 0, "accel": 1, "gyro": 2, "euler": 3, "mag": 4, "quaternion": 9, "temp": 1}
#: output rate (Hz) -> RRATE code (HWT905-TTL datasheet p.19; 0x01 is 0.2 Hz there but 0.1 Hz
#: elsewhere, 0x0A = 125 Hz only on the WT931: both left out)
RATE_CODES = {
    0.5: 0x02,
    1: 0x03,
    2: 0x04,
    5: 0x05,
    10: 0x06,
    20: 0x07,
    50: 0x08,
    100: 0x09,
    200: 0x0B,
}
RATE_OF_CODE = {code: hz for hz, code in RATE_CODES.items()}
NO_OUTPUT = 0x0D  # RRATE: stop the stream (0x0C: one output on request)
#: baud rate -> BAUD code (HWT905-TTL datasheet p.19; WitMotion SDK REG.h)
BAUD_CODES = {
    4800: 1,
    9600: 2,
    19200: 3,
    38400: 4,
    57600: 5,
    115200: 6,
    230400: 7,
    460800: 8,
    921600: 9,
}
BAUD_OF_CODE = {code: baud for baud, code in BAUD_CODES.items()}


def write(register: int, value: int) -> bytes:
    """The 5-byte write of ``value`` (u16, little-endian) to ``register``."""
    return PREFIX + bytes((register,)) + struct.pack("<H", value & 0xFFFF)


def read_request(register: int) -> bytes:
    """The read of four registers from ``register``."""
    return write(READADDR, register)


def unlock() -> bytes:
    return write(KEY, UNLOCK_VALUE)


def read_reply(buf: bytes | bytearray) -> tuple[int, int, int, int] | None:
    """The four registers of the first ``55 5F`` reply with a good sum in ``buf``, or None (the
    reply does not say which register it starts at: the one last asked for)."""
    pos = 0
    while True:
        start = buf.find(b"\x55\x5f", pos)
        if start < 0 or start + 11 > len(buf):
            return None
        if sum(buf[start : start + 10]) & 0xFF == buf[start + 10]:
            return struct.unpack_from("<4H", buf, start + 2)
        pos = start + 1


def split_writes(buf: bytes | bytearray) -> tuple[list[tuple[int, int]], int]:
    """The (register, value) writes in ``buf`` and how many bytes they used (an unfinished
    write at the end stays)."""
    out = []
    pos = 0
    while True:
        start = buf.find(PREFIX, pos)
        if start < 0:
            return out, max(pos, len(buf) - 1 if buf.endswith(b"\xff") else len(buf))
        if start + 5 > len(buf):
            return out, start
        out.append((buf[start + 2], struct.unpack_from("<H", buf, start + 3)[0]))
        pos = start + 5
