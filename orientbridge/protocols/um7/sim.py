"""The simulated UM7: the packets it broadcasts for a sample, written from the UM7 datasheet.

`SimulatedUM7` is the device ``imusim://um7`` hosts; `encode_sample` (the quaternion broadcast,
what it streams) and `encode_euler` (the Euler broadcast) are its packets as functions.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import DEG, ypr_from_quat
from orientbridge.protocols.frames import to_device_frame
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.protocols.um7.parser import (
    BAUD_CODES,
    CREG_COM_RATES2,
    CREG_COM_RATES3,
    CREG_COM_RATES4,
    CREG_COM_RATES5,
    CREG_COM_SETTINGS,
    CREG_MISC_SETTINGS,
    DREG_ACCEL_PROC_X,
    DREG_EULER_PHI_THETA,
    DREG_EULER_TIME,
    DREG_GYRO_PROC_X,
    DREG_MAG_PROC_X,
    DREG_QUAT_AB,
    DREG_TEMPERATURE,
    EULER_SCALE,
    FLASH_COMMIT,
    GET_FW_REVISION,
    PT_COMMAND_FAILED,
    PT_IS_BATCH,
    QUAT_SCALE,
    RESET_TO_FACTORY,
    SYNC,
    Packet,
    encode_packet,
    split_packets,
)

__all__ = [
    "SimulatedUM7",
    "encode_accel",
    "encode_euler",
    "encode_gyro",
    "encode_mag",
    "encode_sample",
    "encode_temperature",
]


#: What the simulated UM7 answers GET_FW_REVISION with (4 ASCII bytes; not a real revision).
FIRMWARE = b"USIM"
#: Seconds from a host packet to the device's reply (not documented; a guess of 1 ms).
REPLY_DELAY = 0.001
#: Seconds FLASH_COMMIT takes before it is acknowledged (not documented; a guess).
FLASH_DELAY = 0.020
#: Command addresses answered with COMMAND_COMPLETE without an effect of their own here
#: (ZERO_GYROS, SET_HOME_POSITION, SET_MAG_REFERENCE, CALIBRATE_ACCELEROMETERS, RESET_EKF).
_PLAIN_COMMANDS = (0xAD, 0xAE, 0xB0, 0xB1, 0xB3)
#: Registers a packet may address: configuration 0x00-0x08 and the data registers to 0x89.
_LAST_REGISTER = 0x89


class SimulatedUM7(SimulatedDevice):
    """A UM7 that broadcasts what its CREG_COM_RATES registers say and answers the host's
    register reads, writes and commands (UM7 datasheet, "Serial communication"):

    - a write (Has Data) is answered COMMAND_COMPLETE (PT 0, the written address), a read (no
      data) with the registers, GET_FW_REVISION with 4 ASCII bytes, FLASH_COMMIT (stores the
      configuration registers, counted in ``nvm_writes``), RESET_TO_FACTORY and the calibration
      commands with COMMAND_COMPLETE; an address it does not have with COMMAND_FAILED;
      a packet with a wrong sum is ignored (the datasheet documents no reply to it);
    - broadcasts: quaternion (0x6D, batch of 3) and Euler (0x70, batch of 5) at RATES5,
      processed accel / gyro / mag (0x65 / 0x61 / 0x69, 4 registers each) at RATES3 (or all at
      RATES4), temperature (0x5F, 2 registers) at RATES2; a rate change takes effect at once;
    - a new baud code in CREG_COM_SETTINGS: the COMMAND_COMPLETE goes out at the old rate, then
      the device listens and talks at the new one.

    Power-on state (the factory defaults are not documented): 115200 baud, the quaternion
    broadcast at the URL's ``rate`` (the register holds it rounded to whole hertz, 1-255),
    nothing else; settings are lost at power-off unless committed to flash.
    """

    name = "um7"

    def configure(self, options: dict[str, str]) -> None:
        self.nvm_writes = 0
        self._buf = bytearray()
        self.registers = self.factory_registers()
        self.flash = dict(self.registers)

    def factory_registers(self) -> dict[int, int]:
        quat = max(1, min(255, round(self.rate)))
        regs = dict.fromkeys(range(CREG_COM_SETTINGS, CREG_MISC_SETTINGS + 1), 0)
        regs[CREG_COM_SETTINGS] = BAUD_CODES.index(115200) << 28
        regs[CREG_COM_RATES5] = quat << 24
        return regs

    # -- what it streams ------------------------------------------------------------------
    def rates(self) -> dict[str, int]:
        """Broadcast rates (Hz) the registers say, by output."""
        r = self.registers
        processed = r[CREG_COM_RATES4] & 0xFF
        return {
            "quaternion": r[CREG_COM_RATES5] >> 24,
            "euler": (r[CREG_COM_RATES5] >> 16) & 0xFF,
            "accel": processed or r[CREG_COM_RATES3] >> 24,
            "gyro": processed or (r[CREG_COM_RATES3] >> 16) & 0xFF,
            "mag": processed or (r[CREG_COM_RATES3] >> 8) & 0xFF,
            "temp": r[CREG_COM_RATES2] >> 24,
        }

    def power_on(self, now: float) -> None:
        self.set_baud(BAUD_CODES[self.registers[CREG_COM_SETTINGS] >> 28], now)
        self._stream_all(now, first=now, url_rate=True)

    def _stream_all(self, now: float, first: float | None = None, url_rate: bool = False) -> None:
        encoders = {
            "quaternion": encode_sample,
            "euler": encode_euler,
            "accel": encode_accel,
            "gyro": encode_gyro,
            "mag": encode_mag,
            "temp": encode_temperature,
        }
        for name, hz in self.rates().items():
            if url_rate and name == "quaternion":
                hz = self.rate  # the URL's rate, even where the register cannot hold it
            old = self.stream_rates().get(name)
            if (old or 0) != hz:
                self.set_stream(name, hz, now, encoders[name], first=first)

    def encode(self, sample: Sample) -> bytes:
        if self.rates()["quaternion"] or not self.rates()["euler"]:
            return encode_sample(sample)
        return encode_euler(sample)

    # -- what it answers ------------------------------------------------------------------
    def receive(self, data: bytes, now: float) -> None:
        self._buf += data
        packets = split_packets(self._buf)
        if packets:
            del self._buf[: packets[-1].end]
        elif len(self._buf) > 256:
            del self._buf[:-6]  # garbage: keep what may start a packet
        for packet in packets:
            self._answer(packet, now)

    def _answer(self, packet: Packet, now: float) -> None:
        at = now + REPLY_DELAY
        addr = packet.address
        batch = packet.pt & PT_IS_BATCH
        count = ((packet.pt >> 2) & 0x0F) if batch else 1
        if addr >= GET_FW_REVISION:
            self._command(addr, packet, at)
        elif addr + count - 1 > _LAST_REGISTER or (batch and count == 0):
            self.send(_reply(addr, failed=True), at)
        elif packet.data:  # a write
            old_baud = self.registers[CREG_COM_SETTINGS] >> 28
            for i in range(packet.count):
                if addr + i in self.registers:
                    self.registers[addr + i] = packet.register(addr + i)
            self.send(_reply(addr), at)
            self._stream_all(now)
            new_baud = self.registers[CREG_COM_SETTINGS] >> 28
            if new_baud != old_baud and new_baud < len(BAUD_CODES):
                self.set_baud(BAUD_CODES[new_baud], at + 1e-4)
        else:  # a read
            regs = b"".join(self._register_bytes(addr + i, now) for i in range(count))
            self.send(encode_packet(addr, regs, batch=bool(batch)), at)

    def _command(self, addr: int, packet: Packet, at: float) -> None:
        if packet.data:
            self.send(_reply(addr, failed=True), at)
        elif addr == GET_FW_REVISION:
            self.send(encode_packet(addr, FIRMWARE, batch=False), at)
        elif addr == FLASH_COMMIT:
            self.flash = dict(self.registers)
            self.nvm_writes += 1
            self.send(_reply(addr), at + FLASH_DELAY)
        elif addr == RESET_TO_FACTORY:
            old_baud = self.registers[CREG_COM_SETTINGS]
            self.registers = self.factory_registers()
            self.send(_reply(addr), at)
            self._stream_all(at)
            if self.registers[CREG_COM_SETTINGS] != old_baud:
                self.set_baud(BAUD_CODES[self.registers[CREG_COM_SETTINGS] >> 28], at + 1e-4)
        elif addr in _PLAIN_COMMANDS:
            self.send(_reply(addr), at)
        else:
            self.send(_reply(addr, failed=True), at)

    def _register_bytes(self, addr: int, now: float) -> bytes:
        if addr in self.registers:
            return self.registers[addr].to_bytes(4, "big")
        if self.truth is not None and DREG_QUAT_AB <= addr <= DREG_EULER_TIME:
            (sample,) = self.truth(np.array([now]))
            packet = encode_sample(sample) if addr < DREG_EULER_PHI_THETA else encode_euler(sample)
            first = DREG_QUAT_AB if addr < DREG_EULER_PHI_THETA else DREG_EULER_PHI_THETA
            i = 5 + 4 * (addr - first)
            return packet[i : i + 4]
        return bytes(4)


def _reply(address: int, failed: bool = False) -> bytes:
    """COMMAND_COMPLETE (or COMMAND_FAILED) for ``address``."""
    body = SYNC + bytes([PT_COMMAND_FAILED if failed else 0, address])
    return body + (sum(body) & 0xFFFF).to_bytes(2, "big")


def _i16(value: float) -> int:
    return max(-32768, min(32767, round(value)))


def encode_sample(sample: Sample) -> bytes:
    """The quaternion broadcast: a batch of 3 registers from 0x6D (AB, CD, time).

    A sample in other frames (the simulator's ENU/FLU) is first re-expressed in NED/FRD.
    """
    w, x, y, z = to_device_frame(sample, "NED", "FRD").q
    regs = struct.pack(
        ">hhhhf",
        _i16(w * QUAT_SCALE),
        _i16(x * QUAT_SCALE),
        _i16(y * QUAT_SCALE),
        _i16(z * QUAT_SCALE),
        sample.device_t or 0.0,
    )
    return encode_packet(DREG_QUAT_AB, regs)


def encode_euler(sample: Sample) -> bytes:
    """The Euler broadcast: a batch of 5 registers from 0x70 (roll/pitch, yaw, rates, time).

    Angles come from ``sample.euler`` (yaw, pitch, roll radians) or from ``sample.q`` (after
    re-expressing a sample in other frames in NED/FRD); the rates are sent as zero.
    """
    sample = to_device_frame(sample, "NED", "FRD")
    yaw, pitch, roll = sample.euler if sample.euler is not None else ypr_from_quat(*sample.q)
    k = EULER_SCALE / DEG
    regs = struct.pack(
        ">hhh2xhhh2xf",
        _i16(roll * k),
        _i16(pitch * k),
        _i16(yaw * k),
        0,
        0,
        0,
        sample.device_t or 0.0,
    )
    return encode_packet(DREG_EULER_PHI_THETA, regs)


def _vector_packet(address: int, vector, time_s: float | None) -> bytes:
    return encode_packet(address, struct.pack(">ffff", *vector, time_s or 0.0))


def encode_gyro(sample: Sample) -> bytes:
    """The processed-gyro broadcast: 0x61-0x64, float32 deg/s about x, y, z (FRD), and time."""
    gyro = to_device_frame(sample, "NED", "FRD").gyro or (0.0, 0.0, 0.0)
    return _vector_packet(DREG_GYRO_PROC_X, [g / DEG for g in gyro], sample.device_t)


def encode_accel(sample: Sample) -> bytes:
    """The processed-accel broadcast: 0x65-0x68, float32 (m/s^2 as the vendor's register
    notes say; the parser does not decode it), and time."""
    accel = to_device_frame(sample, "NED", "FRD").accel or (0.0, 0.0, 0.0)
    return _vector_packet(DREG_ACCEL_PROC_X, accel, sample.device_t)


def encode_mag(sample: Sample) -> bytes:
    """The processed-mag broadcast: 0x69-0x6C, float32 unit-norm field, and time."""
    mag = to_device_frame(sample, "NED", "FRD").mag or (0.0, 0.0, 0.0)
    norm = math.sqrt(sum(m * m for m in mag)) or 1.0
    return _vector_packet(DREG_MAG_PROC_X, [m / norm for m in mag], sample.device_t)


def encode_temperature(sample: Sample) -> bytes:
    """The temperature broadcast: 0x5F float32 degrees C, 0x60 its time."""
    temp = 25.0 if sample.temp_c is None else sample.temp_c
    return encode_packet(DREG_TEMPERATURE, struct.pack(">ff", temp, sample.device_t or 0.0))
