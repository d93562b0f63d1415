"""MAVLink v1/v2 attitude from flight controllers: ATTITUDE (30) and ATTITUDE_QUATERNION (31).

Bytes in, samples out. Frames of every other message in the ardupilotmega dialect (and its
includes: common, standard, minimal, ...) are checked by their CRC and counted, then skipped.
MAVLink attitude is the body frame FRD (x forward, y right, z down) relative to the local NED
world frame, so samples carry ``frame="NED"``, ``body="FRD"``; ``device_t`` is ``time_boot_ms``
in seconds. The wire format is described in ``firmware_protocols/mavlink/SPEC.md``.
"""

from __future__ import annotations

import binascii
import hashlib
import math
import re
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import ClassVar

from orientbridge.protocols.base import Parser, Sample
from orientbridge.protocols.conversions import zyx_to_quat
from orientbridge.protocols.mavlink.messages import MESSAGES

__all__ = ["MavlinkParser", "crc16_mcrf4xx"]

STX_V1 = 0xFE
STX_V2 = 0xFD
MSG_ATTITUDE = 30
MSG_ATTITUDE_QUATERNION = 31
_INCOMPAT_SIGNED = 0x01
_SIGNATURE_LEN = 13
_STX = re.compile(b"[\xfd\xfe]")
_HEADER_V1 = struct.Struct("<6B")
_HEADER_V2 = struct.Struct("<7BHB")  # ..., message id as 16 + 8 bits
_ATTITUDE = struct.Struct("<I6f")
_ATTITUDE_QUATERNION_BASE = struct.Struct("<I7f")  # the v2 extension repr_offset_q[4] follows

# CRC-16/MCRF4XX is the reflected form of the CCITT CRC that binascii.crc_hqx computes in C:
# feeding crc_hqx bit-reversed bytes and bit-reversing its result gives the reflected CRC.
_REV8 = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))
_crc_hqx = binascii.crc_hqx


def crc16_mcrf4xx(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """MAVLink's CRC-16/MCRF4XX (poly 0x1021 reflected, init 0xFFFF, no final XOR)."""
    rev = binascii.crc_hqx(bytes(data).translate(_REV8), _REV8[crc & 0xFF] << 8 | _REV8[crc >> 8])
    return _REV8[rev & 0xFF] << 8 | _REV8[rev >> 8]


@dataclass
class MavlinkParser(Parser):
    """Streaming MAVLink parser emitting one Sample per ATTITUDE / ATTITUDE_QUATERNION frame.

    Options: ``messages`` which of the two to emit (a flight controller often sends both at the
    same instant), ``system_id`` / ``component_id`` to keep one source only, ``crc_extra``
    ({msgid: CRC_EXTRA}) for messages of other dialects, ``signing_key`` (32 bytes) to accept only
    correctly signed v2 frames. ``other_messages`` counts skipped frames by message name.
    """

    option_help: ClassVar[dict[str, str]] = {
        "messages": "which to emit: ATTITUDE, ATTITUDE_QUATERNION or both",
        "system_id": "keep only this sender's system ID (0-255)",
        "component_id": "keep only this component ID (0-255)",
        "signing_key": "32-byte key (64 hex digits) to accept only frames signed with it",
    }

    name: ClassVar[str] = "mavlink"

    devices: ClassVar[str] = "MAVLink flight controllers (ATTITUDE, ATTITUDE_QUATERNION), .tlog"
    frame: ClassVar[str] = "NED"
    body: ClassVar[str] = "FRD"
    default_baud: ClassVar[int] = 57600
    baud_rates: ClassVar[tuple[int, ...]] = (57600, 115200, 921600, 1500000, 9600, 38400)

    messages: tuple[str, ...] = ("ATTITUDE", "ATTITUDE_QUATERNION")
    system_id: int | None = None
    component_id: int | None = None
    crc_extra: dict[int, int] | None = None
    signing_key: bytes | None = None

    other_messages: Counter = field(default_factory=Counter, init=False, repr=False)
    unverifiable_frames: int = field(default=0, init=False)
    #: frames whose CRC passed but whose signature did not match ``signing_key``
    signature_errors: int = field(default=0, init=False)
    #: frames whose CRC passed but that carry no signature while ``signing_key`` asks for one
    unsigned_frames: int = field(default=0, init=False)
    _in_sync: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        for key in ("system_id", "component_id"):
            value = getattr(self, key)
            if value is not None and not 0 <= value <= 255:
                raise ValueError(f"{key} is one byte on the wire: 0..255 or none, not {value}")
        wanted = {"ATTITUDE": MSG_ATTITUDE, "ATTITUDE_QUATERNION": MSG_ATTITUDE_QUATERNION}
        if isinstance(self.messages, str):
            self.messages = tuple(m.strip() for m in self.messages.split(",") if m.strip())
        unknown = [m for m in self.messages if m.upper() not in wanted]
        if unknown:
            raise ValueError(
                f"mavlink messages must be ATTITUDE and/or ATTITUDE_QUATERNION, not {unknown}"
            )
        self._emit = frozenset(wanted[m.upper()] for m in self.messages)
        table = {k: (v[1], v[3], v[0]) for k, v in MESSAGES.items()}
        for msgid, extra in (self.crc_extra or {}).items():
            known = table.get(int(msgid))
            table[int(msgid)] = (int(extra), 255 if known is None else known[1], "?")
        # Per message: CRC_EXTRA, full length, name, CRC_EXTRA bit-reversed (for the fast CRC).
        self._table = {k: (*v, bytes((_REV8[v[0]],))) for k, v in table.items()}
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError("a MAVLink signing key is 32 bytes (sha256 of the passphrase)")

    def _skip(self, n: int) -> None:
        if n <= 0:
            return
        self.stats.skipped_bytes += n
        if self._in_sync:
            self._in_sync = False
            self.stats.resyncs += 1

    def _scan(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        data = bytes(buf)
        rdata = data.translate(_REV8)  # bit-reversed once, for the C CRC (see crc16_mcrf4xx)
        n = len(data)
        i = 0
        stats = self.stats
        table = self._table
        search = _STX.search
        emit = self._emit
        any_source = self.system_id is None and self.component_id is None
        signing = self.signing_key is not None
        while True:
            if i >= n:
                return n
            stx = data[i]
            if stx != STX_V1 and stx != STX_V2:
                m = search(data, i)
                if m is None:
                    self._skip(n - i)
                    return n
                j = m.start()
                self._skip(j - i)
                i = j
                stx = data[i]
            if n - i < 10 and (n - i < 6 or stx == STX_V2):
                return i
            if stx == STX_V1:
                _, plen, seq, sysid, compid, msgid = _HEADER_V1.unpack_from(data, i)
                total = 8 + plen
                version = 1
                signed = False
                hdr_end = i + 6
            else:
                _, plen, incompat, _c, seq, sysid, compid, lo, hi = _HEADER_V2.unpack_from(data, i)
                if incompat & ~_INCOMPAT_SIGNED:  # a flag we do not understand: drop the frame
                    stats.unknown_frames += 1
                    self._skip(1)
                    i += 1
                    continue
                signed = incompat == _INCOMPAT_SIGNED
                total = 12 + plen + (_SIGNATURE_LEN if signed else 0)
                version = 2
                msgid = lo | hi << 16
                hdr_end = i + 10
            info = table.get(msgid)
            if info is None or plen > info[1]:
                # No CRC_EXTRA, or longer than the message's definition: it cannot be told
                # from noise (and a false start must not make us wait for 255 bytes).
                self.unverifiable_frames += 1
                self._skip(1)
                i += 1
                continue
            if n - i < total:
                return i
            _extra, max_len, msgname, rextra = info
            crc_end = hdr_end + plen
            rev = _crc_hqx(rdata[i + 1 : crc_end] + rextra, 0xFFFF)
            if rev != _REV8[data[crc_end]] << 8 | _REV8[data[crc_end + 1]]:
                stats.checksum_errors += 1
                self._skip(1)
                i += 1
                continue
            if signing and not self._signature_ok(buf, i, total, signed):
                # a whole frame (its CRC passed), only not ours to trust: dropped as one, and
                # counted apart from checksum errors, since the key is what is wrong
                if signed:
                    self.signature_errors += 1
                else:
                    self.unsigned_frames += 1
                i += total
                continue
            stats.frames += 1
            if not self._in_sync:
                self._in_sync = True
            if msgid in emit and (any_source or self._wanted_source(sysid, compid)):
                extra = {
                    "msg": msgname,
                    "mavlink": version,
                    "sysid": sysid,
                    "compid": compid,
                    "signed": signed,
                }
                sample = self._decode(msgid, data[hdr_end:crc_end], max_len, t_ns, seq, extra)
                if sample is not None:
                    out.append(sample)
            else:
                self.other_messages[msgname] += 1
            i += total

    def advice(self) -> list[str]:
        lines = []
        if self.signature_errors:
            lines.append(
                f"{self.signature_errors} frames failed their signature: check signing_key"
            )
        if self.unsigned_frames:
            lines.append(
                f"{self.unsigned_frames} frames carried no signature, which signing_key asks "
                "for: leave signing_key out for an unsigned link"
            )
        return lines

    def _wanted_source(self, sysid: int, compid: int) -> bool:
        return (self.system_id is None or sysid == self.system_id) and (
            self.component_id is None or compid == self.component_id
        )

    def _signature_ok(self, buf: bytearray, i: int, total: int, signed: bool) -> bool:
        if not signed:
            return False
        frame = bytes(buf[i : i + total])
        digest = hashlib.sha256(self.signing_key + frame[:-6]).digest()
        return digest[:6] == frame[-6:]

    def _decode(self, msgid: int, payload: bytes, max_len: int, t_ns: int, seq: int, extra):
        if len(payload) < max_len:  # v2 drops trailing zero bytes: put them back
            payload += bytes(max_len - len(payload))
        if msgid == MSG_ATTITUDE:
            boot_ms, roll, pitch, yaw, p, q_, r = _ATTITUDE.unpack_from(payload)
            if not math.isfinite(roll + pitch + yaw):
                self.stats.bad_quaternions += 1
                return None
            w, x, y, z = zyx_to_quat(yaw, pitch, roll)
            euler = (yaw, pitch, roll)
        else:
            boot_ms, w, x, y, z, p, q_, r = _ATTITUDE_QUATERNION_BASE.unpack_from(payload)
            euler = None
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not (norm > 1e-9 and norm < math.inf):  # zero, NaN or infinite
            self.stats.bad_quaternions += 1
            return None
        return Sample(
            self.name,
            (w / norm, x / norm, y / norm, z / norm),
            t_ns,
            norm,
            self.frame,
            self.body,
            boot_ms / 1000.0,
            seq,
            euler,
            "ZYX" if euler else None,
            None,
            (p, q_, r),
            None,
            None,
            None,
            extra,
        )


def _frame_v2(msgid: int, payload: bytes, seq: int, sysid: int, compid: int) -> bytes:
    """A MAVLink 2 frame (unsigned) of message ``msgid``; trailing zeros of the payload are cut."""
    extra = MESSAGES[msgid][1]
    payload = payload.rstrip(b"\0") or b"\0"  # v2 truncation keeps at least one byte
    header = bytes((len(payload), 0, 0, seq & 0xFF, sysid, compid)) + msgid.to_bytes(3, "little")
    crc = crc16_mcrf4xx(header + payload + bytes((extra,)))
    return bytes((STX_V2,)) + header + payload + crc.to_bytes(2, "little")


def _frame_v1(msgid: int, payload: bytes, seq: int, sysid: int, compid: int) -> bytes:
    """A MAVLink 1 frame of message ``msgid``."""
    extra = MESSAGES[msgid][1]
    header = bytes((len(payload), seq & 0xFF, sysid, compid, msgid))
    crc = crc16_mcrf4xx(header + payload + bytes((extra,)))
    return bytes((STX_V1,)) + header + payload + crc.to_bytes(2, "little")
