"""The simulated WitMotion (WT901, JY901, HWT905, ...): the 0x55 packets it sends for a sample,
written from the vendor's protocol manual, and the register commands it takes.

`SimulatedWitMotion` is the device ``imusim://witmotion`` hosts: a unit as it leaves the
factory (accel, gyro, angle and magnetometer packets at 10 Hz, no quaternion packet, 9600 baud)
until the host sets it up. `encode_sample` is that factory output as a function,
`encode_quaternion`, `encode_angles` and the others are the packets one by one, `packet` builds
any one.
"""

from __future__ import annotations

import struct
from typing import ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import clamp_i16, quat_to_zyx
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.protocols.witmotion.parser import (
    ACCEL,
    ACCEL_SCALE,
    ANGLE,
    ANGLE_SCALE,
    GYRO,
    GYRO_SCALE,
    HEADER,
    MAG,
    QUAT,
    QUAT_SCALE,
    TEMP_SCALE,
    TIME,
)
from orientbridge.protocols.witmotion.registers import (
    BAUD,
    BAUD_CODES,
    BAUD_OF_CODE,
    KEY,
    NO_OUTPUT,
    RATE_CODES,
    RATE_OF_CODE,
    READADDR,
    REPLY,
    RRATE,
    RSW,
    SAVE,
    UNLOCK_VALUE,
    VERSION,
    split_writes,
)

__all__ = [
    "SimulatedWitMotion",
    "encode_accel",
    "encode_angles",
    "encode_gyro",
    "encode_mag",
    "encode_packets",
    "encode_quaternion",
    "encode_sample",
    "encode_time",
    "packet",
]

_WORDS = struct.Struct("<hhhh")


#: Seconds from a read to its 0x5F reply (not documented; a guess), and the unlock window
REPLY_DELAY = 0.001
UNLOCK_S = 10.0
#: the vendor's factory state (WT901 datasheet v20-0702 p.21, HWT905-TTL datasheet v20-0707
#: p.18-19): RSW 0x001E = accel, gyro, angle, mag packets (no time, no quaternion), RRATE 10 Hz,
#: 9600 baud; a real HWT905-TTL sends exactly 51 52 53 54 (firmware_protocols/witmotion/captures)
FACTORY_RSW, FACTORY_RATE, FACTORY_BAUD = 0x001E, 10.0, 9600
_ORDER = (TIME, ACCEL, GYRO, ANGLE, MAG, QUAT)  # RSW bits 0-4 and 9 (packet type 0x50 + bit)


class SimulatedWitMotion(SimulatedDevice):
    """A WitMotion unit fresh from the factory: it streams the packets its RSW register enables
    (0x001E: accel, gyro, angle, mag) at its RRATE (10 Hz; the URL's ``rate`` when it gives one)
    and is heard at 9600 baud only (the URL's ``baud`` for a unit set to another), until the
    host changes that. It takes ``FF AA`` register
    writes (only within 10 s of an unlock; never answered), answers the ``FF AA 27`` register
    read with a ``55 5F`` packet, and keeps its settings in RAM until a save (``nvm_writes``
    counts those). The quaternion packet (0x59, RSW bit 9) comes once the host unlocks and
    writes RSW, e.g. ``FF AA 69 88 B5`` then ``FF AA 02 1E 02`` (``orientbridge setup
    --outputs quaternion,...``); ``FF AA 00 00 00`` stores it."""

    name = "witmotion"
    url_options: ClassVar[dict[str, str]] = {
        "baud": "the unit's baud rate (9600 from the factory; several HWT/USB models ship at "
        "115200)"
    }

    def configure(self, options: dict[str, str]) -> None:
        baud = options.pop("baud", str(FACTORY_BAUD))
        if not baud.isdigit() or int(baud) not in BAUD_CODES:
            raise ValueError(f"baud={baud}: use one of {', '.join(map(str, BAUD_CODES))}")
        if not self.rate_given:
            self.rate = FACTORY_RATE
        near = min(RATE_CODES, key=lambda hz: abs(hz - self.rate))  # the URL's rate may be off-list
        self.registers = {
            RSW: FACTORY_RSW,
            RRATE: RATE_CODES[near],
            BAUD: BAUD_CODES[int(baud)],
            0x05: 0,  # AXOFFSET
            VERSION: 0x1234,
        }
        self.flash = dict(self.registers)
        self.nvm_writes = 0
        self._unlocked_until = -1.0
        self._buf = bytearray()

    def power_on(self, now: float) -> None:
        self.set_baud(BAUD_OF_CODE[self.registers[BAUD]], now)
        self.set_stream("data", self.rate, now, self.encode, first=now)

    def encode(self, sample: Sample) -> bytes:
        return encode_packets(sample, self.registers[RSW])

    def receive(self, data: bytes, now: float) -> None:
        self._buf += data
        writes, used = split_writes(self._buf)
        del self._buf[:used]
        for register, value in writes:
            self._write(register, value, now)

    def _write(self, register: int, value: int, now: float) -> None:
        if register == READADDR:  # reads need no unlock
            words = [self.registers.get(value + i, 0) for i in range(4)]
            self.send(
                packet(REPLY, tuple(w - 0x10000 if w > 0x7FFF else w for w in words)),
                now + REPLY_DELAY,
            )
            return
        if register == KEY:
            if value == UNLOCK_VALUE:
                self._unlocked_until = now + UNLOCK_S
            return
        if now > self._unlocked_until:
            return  # locked: the write is dropped, silently as always
        if register == SAVE:
            if value == 0x0000:
                self.flash = dict(self.registers)
                self.nvm_writes += 1
            elif value == 0x00FF:  # restart: the saved settings come back
                self.registers = dict(self.flash)
                self._restart(now)
        elif register == RSW:
            self.registers[RSW] = value & 0x07FF
        elif register == RRATE and (value in RATE_OF_CODE or value == NO_OUTPUT):
            self.registers[RRATE] = value
            self.set_stream("data", RATE_OF_CODE.get(value), now, self.encode)
        elif register == BAUD and value in BAUD_OF_CODE:
            self.registers[BAUD] = value
            self.set_baud(BAUD_OF_CODE[value], now + REPLY_DELAY)

    def _restart(self, now: float) -> None:
        self.set_baud(BAUD_OF_CODE[self.registers[BAUD]], now)
        self.set_stream("data", RATE_OF_CODE.get(self.registers[RRATE]), now, self.encode)


def packet(kind: int, words: tuple[int, int, int, int]) -> bytes:
    """One 11-byte packet of type ``kind`` carrying four int16 ``words``."""
    body = bytes((HEADER, kind)) + _WORDS.pack(*words)
    return body + bytes((sum(body) & 0xFF,))


def _temp_word(sample: Sample) -> int:
    return clamp_i16(round((sample.temp_c if sample.temp_c is not None else 25.0) / TEMP_SCALE))


def encode_accel(sample: Sample) -> bytes:
    """The accel (0x51) packet: x, y, z and the temperature."""
    if sample.accel is None:
        return b""
    words = [clamp_i16(v / ACCEL_SCALE) for v in sample.accel]
    return packet(ACCEL, (*words, _temp_word(sample)))


def encode_gyro(sample: Sample) -> bytes:
    """The angular-rate (0x52) packet: x, y, z and the temperature."""
    if sample.gyro is None:
        return b""
    words = [clamp_i16(v / GYRO_SCALE) for v in sample.gyro]
    return packet(GYRO, (*words, _temp_word(sample)))


def encode_mag(sample: Sample) -> bytes:
    """The magnetometer (0x54) packet: x, y, z (raw LSB) and the temperature."""
    if sample.mag is None:
        return b""
    return packet(MAG, (*(clamp_i16(v) for v in sample.mag), _temp_word(sample)))


def encode_quaternion(sample: Sample) -> bytes:
    """The quaternion (0x59) packet: w, x, y, z."""
    w, x, y, z = sample.q
    if w < 0:  # same rotation; keeps w = +1 representable after saturation
        w, x, y, z = -w, -x, -y, -z
    return packet(QUAT, tuple(clamp_i16(v / QUAT_SCALE) for v in (w, x, y, z)))


def encode_time(sample: Sample) -> bytes:
    """The time (0x50) packet: 20YY-MM-DD (2026-01-01 here) hh:mm:ss.ms of ``device_t`` taken
    as seconds since midnight."""
    t = (sample.device_t or 0.0) % 86400.0
    ms = round(t * 1000.0) % 86_400_000
    hh, rest = divmod(ms, 3_600_000)
    mm, rest = divmod(rest, 60_000)
    ss, msec = divmod(rest, 1000)
    data = bytes((26, 1, 1, hh, mm, ss)) + struct.pack("<H", msec)
    return packet(TIME, struct.unpack("<4h", data))


def encode_packets(sample: Sample, rsw: int) -> bytes:
    """The packets the RSW value ``rsw`` enables for ``sample``, in the unit's order (by type:
    time, accel, gyro, angle, mag, then quaternion)."""
    return b"".join(_PACKETS[kind](sample) for kind in _ORDER if rsw >> (kind - TIME) & 1)


def encode_sample(sample: Sample) -> bytes:
    """Device bytes for ``sample`` as a factory-fresh unit sends them (RSW 0x001E): accel, gyro,
    angle, then mag packets (accel, gyro, mag when the sample has them)."""
    return encode_packets(sample, FACTORY_RSW)


def encode_angles(sample: Sample, version: int = 0) -> bytes:
    """An angle (0x53) packet for ``sample``'s orientation (roll, pitch, yaw, version)."""
    yaw, pitch, roll = quat_to_zyx(*sample.q)
    words = tuple(clamp_i16(v / ANGLE_SCALE) for v in (roll, pitch, yaw))
    return packet(ANGLE, (*words, version))


#: each packet's encoder, by packet type
_PACKETS = {
    TIME: encode_time,
    ACCEL: encode_accel,
    GYRO: encode_gyro,
    ANGLE: encode_angles,
    MAG: encode_mag,
    QUAT: encode_quaternion,
}
