"""The simulated VectorNav VN-100/200/300: the outputs it sends for a sample and how it answers
the host, from the VN-100 and VN-200 user manuals.

`SimulatedVectorNav` is the device ``imusim://vectornav`` hosts: it streams its asynchronous
ASCII output (register 6, ADOR: ``$VNQMR`` by default, or ``$VNYPR``, ``$VNQTN``, ``$VNYMR``, off)
at register 7's rate (ADOF: the URL's ``rate``) and, between those lines, answers ``$VNRRG``
(read register: identity, output settings, the attitude and sensor measurement registers),
``$VNWRG`` (write register: echoed), ``$VNASY`` (pause / resume the output), ``$VNWNV``
(save, ~500 ms), ``$VNRFS`` and ``$VNRST``, and ``$VNERR,<code>`` for what it cannot do (bad
checksum 03, unknown command 04, too few / many parameters 05 / 06, bad value 07, unknown
register 08, read-only register 09, input line too long 02). `encode_sample` (``$VNQMR`` /
``$VNQTN`` for a sample) and `encode_binary` (a binary output frame) are its outputs as
functions.
"""

from __future__ import annotations

import math
import struct
from typing import ClassVar

import numpy as np

from orientbridge.protocols.base import Sample
from orientbridge.protocols.checksums import xor8
from orientbridge.protocols.conversions import GAUSS_PER_UT, G
from orientbridge.protocols.frames import to_device_frame
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.protocols.vectornav.parser import crc16_xmodem, encode_ascii

__all__ = [
    "ASYNC_OUTPUTS",
    "OUTPUT_RATES",
    "SimulatedVectorNav",
    "encode_binary",
    "encode_register",
    "encode_sample",
    "sensor_register",
]

#: ADOR values the simulated unit streams -> the sentence (VNLIB AsciiAsync; VN-100 §5.2.7).
ASYNC_OUTPUTS = {0: None, 1: "VNYPR", 2: "VNQTN", 8: "VNQMR", 14: "VNYMR"}
#: ADOF values (Hz) a VN-100 accepts (register 7).
OUTPUT_RATES = (1, 2, 4, 5, 10, 20, 25, 40, 50, 100, 200)
#: Serial baud rates of register 5 (VN-200 UM004 Table 22).
BAUDS = (9600, 19200, 38400, 57600, 115200, 128000, 230400, 460800, 921600)
#: The registers the simulated unit reads back: id -> the sentence of its output form.
_MEASUREMENTS = {8: "VNYPR", 9: "VNQTN", 15: "VNQMR", 27: "VNYMR"}
#: The VN-100's other measurement registers (their ADOR twins VNMAG 10, VNACC 11, VNGYR 12,
#: VNMAR 13, VNIMU 19, VNYBA 16): magnetic (17), acceleration (18), angular rate (19), all three
#: (20), IMU (54: mag, accel, gyro, temperature, pressure) and yaw, pitch, roll with the true
#: body acceleration (gravity removed) and rates (239), the register ids vectornav-vn200 reads.
SENSOR_REGISTERS = (17, 18, 19, 20, 54, 239)
#: Model, hardware revision (register 2), firmware and serial number it reports (a real VN-100T
#: answered this model string; the others are the simulated unit's own).
MODEL, HARDWARE_REVISION, FIRMWARE, SERIAL_NUMBER = "VN-100T-CR", "1", "2.1.0.0", "0100000001"
#: What register 54 says when the sample has no temperature (degC) and the pressure (kPa).
TEMPERATURE_C, PRESSURE_KPA = 25.0, 101.325
#: Input buffer of the unit: a longer line is refused with error 2 (VN-200 UM004 §4.5).
MAX_INPUT = 256
#: Seconds a ``$VNWNV`` takes; commands meanwhile are answered after it (VN-100 UM001 §5.1.3).
SAVE_S = 0.5
#: Seconds from a command's end to its answer (not documented; one millisecond, as the other
#: simulated devices take).
REPLY_S = 0.001


class SimulatedVectorNav(SimulatedDevice):
    """A VN-100 streaming its ADOR sentence at ADOF and answering commands between them."""

    name = "vectornav"
    url_options: ClassVar[dict[str, str]] = {
        "ador": "the asynchronous output at power-on: 8 (VNQMR, default), 1, 2, 14 or 0 (off)",
    }

    def configure(self, options: dict[str, str]) -> None:
        text = options.pop("ador", "8")
        if not text.isdigit() or int(text) not in ASYNC_OUTPUTS:
            known = ", ".join(map(str, ASYNC_OUTPUTS))
            raise ValueError(f"ador must be one of {known}, not {text!r}")
        self.registers = {5: 115200, 6: int(text), 7: self.rate}
        self.saved = dict(self.registers)  # what the non-volatile memory holds
        self.paused = False
        self.saves = 0
        self._line = bytearray()
        self._busy_until = 0.0

    def power_on(self, now: float) -> None:
        self._restart_output(now, first=now)

    def encode(self, sample: Sample) -> bytes:
        return encode_sample(sample)

    def _async(self, sample: Sample) -> bytes:
        return encode_register(ASYNC_OUTPUTS[self.registers[6]], sample)

    def _restart_output(self, now: float, first: float | None = None) -> None:
        ador = self.registers[6]
        rate = None if self.paused or not ador else self.registers[7]
        encode = self.encode if ador == 8 else self._async
        self.set_stream("async", rate, now, encode, first=first)

    # -- the host's commands ---------------------------------------------------------------

    def _reply(self, body: str, now: float) -> None:
        at = max(now + REPLY_S, self._busy_until)
        self.send(encode_ascii(body.split(",")[0], body.split(",")[1:]), at)

    def _error(self, code: int, now: float) -> None:
        self._reply(f"VNERR,{code:02d}", now)

    def receive(self, data: bytes, now: float) -> None:
        for b in data:
            if b == 0x24:  # '$' starts a command (a partial one before it is dropped)
                self._line = bytearray(b"$")
            elif b in (0x0D, 0x0A):
                if len(self._line) > 1:
                    self._command(bytes(self._line[1:]), now)
                self._line.clear()
            elif self._line:
                self._line.append(b)
                if len(self._line) > MAX_INPUT:
                    self._line.clear()
                    self._error(2, now)  # serial buffer overflow

    def _command(self, text: bytes, now: float) -> None:
        body, star, check = text.partition(b"*")
        if star and check.upper() != b"XX":
            try:
                expected = int(check, 16)
            except ValueError:
                expected = -1
            if len(check) == 2:
                ok = xor8(body) == expected
            elif len(check) == 4:
                ok = crc16_xmodem(body) == expected
            else:
                ok = False
            if not ok:
                self._error(3, now)
                return
        try:
            words = body.decode("ascii").split(",")
        except UnicodeDecodeError:
            self._error(4, now)
            return
        head, args = words[0], words[1:]
        handler = {
            "VNRRG": self._read,
            "VNWRG": self._write,
            "VNASY": self._asy,
            "VNWNV": self._save,
            "VNRFS": self._factory,
            "VNRST": self._reset,
        }.get(head)
        if handler is None:
            self._error(4, now)
            return
        handler(args, now)

    def _register_id(self, args: list[str], now: float) -> int | None:
        if not args or not args[0]:
            self._error(5, now)
            return None
        if not args[0].isdigit():
            self._error(7, now)
            return None
        reg = int(args[0])
        if reg not in (1, 2, 3, 4, 5, 6, 7, *_MEASUREMENTS, *SENSOR_REGISTERS):
            self._error(8, now)
            return None
        return reg

    def _read(self, args: list[str], now: float) -> None:
        reg = self._register_id(args, now)
        if reg is None:
            return
        if len(args) > 2:
            self._error(6, now)
            return
        rid = args[0]
        if reg in _MEASUREMENTS:
            (sample,) = self.truth(np.array([now]))
            sentence = encode_register(_MEASUREMENTS[reg], sample)
            values = sentence[1 : sentence.index(b"*")].decode().split(",")[1:]
            self._reply(",".join(["VNRRG", rid, *values]), now)
            return
        if reg in SENSOR_REGISTERS:
            (sample,) = self.truth(np.array([now]))
            self._reply(",".join(["VNRRG", rid, *sensor_register(reg, sample)]), now)
            return
        value = {1: MODEL, 2: HARDWARE_REVISION, 3: SERIAL_NUMBER, 4: FIRMWARE}.get(reg)
        if value is None:
            value = f"{self.registers[reg]:g}"
        self._reply(",".join(["VNRRG", rid, value, *args[1:]]), now)

    def _write(self, args: list[str], now: float) -> None:
        reg = self._register_id(args, now)
        if reg is None:
            return
        if reg not in (5, 6, 7):
            self._error(9, now)  # a read-only register
            return
        if len(args) < 2:
            self._error(5, now)
            return
        if len(args) > 3:
            self._error(6, now)
            return
        value = args[1]
        allowed = {5: BAUDS, 6: tuple(ASYNC_OUTPUTS), 7: OUTPUT_RATES}[reg]
        if not value.isdigit() or int(value) not in allowed:
            self._error(7, now)
            return
        self._reply(",".join(["VNWRG", *args]), now)  # the echo, at the old baud rate
        self.registers[reg] = int(value)
        if reg == 5:  # after the echo has gone out
            self.set_baud(int(value), max(now + REPLY_S, self._busy_until) + 0.001)
        else:
            self._restart_output(now)

    def _asy(self, args: list[str], now: float) -> None:
        if len(args) != 1:
            self._error(5 if not args else 6, now)
            return
        if args[0] not in ("0", "1"):
            self._error(7, now)
            return
        self.paused = args[0] == "0"
        self._reply(f"VNASY,{args[0]}", now)
        self._restart_output(now)

    def _save(self, args: list[str], now: float) -> None:
        if args:
            self._error(6, now)
            return
        self._busy_until = max(now, self._busy_until) + SAVE_S
        self.saved = dict(self.registers)
        self.saves += 1
        self._reply("VNWNV", now)

    def _factory(self, args: list[str], now: float) -> None:
        self._reply("VNRFS", now)
        self.saved = {5: 115200, 6: 14, 7: 40}  # the VN-100's factory output: VNYMR at 40 Hz
        self._reset([], now, echo=False)

    def _reset(self, args: list[str], now: float, echo: bool = True) -> None:
        if echo:
            self._reply("VNRST", now)
        self.registers = dict(self.saved)
        self.paused = False
        self.set_baud(self.registers[5], now + REPLY_S + 0.001)
        self._restart_output(now)


def encode_register(sentence: str, sample: Sample) -> bytes:
    """The ``$VNYPR`` / ``$VNQTN`` / ``$VNQMR`` / ``$VNYMR`` sentence of ``sample``: yaw, pitch,
    roll in degrees (3-2-1 of the NED/FRD attitude), the quaternion scalar last, mag in gauss,
    accel m/s^2, gyro rad/s, formatted as the manual's examples."""
    if sentence in ("VNQMR", "VNQTN"):
        out = encode_sample(sample)
        if sentence == "VNQTN" and out.startswith(b"$VNQMR"):
            sample = to_device_frame(sample, "NED", "FRD")
            w, x, y, z = sample.q
            return encode_ascii("VNQTN", [f"{c:+.6f}" for c in (x, y, z, w)])
        return out
    sample = to_device_frame(sample, "NED", "FRD")
    w, x, y, z = sample.q
    yaw = math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))))
    roll = math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    ypr = [f"{a:+08.3f}" for a in (yaw, pitch, roll)]
    if sentence == "VNYPR":
        return encode_ascii("VNYPR", ypr)
    mag = [f"{c * GAUSS_PER_UT:+.4f}" for c in _vec(sample.mag)]
    accel = [f"{c:+07.3f}" for c in _vec(sample.accel)]
    gyro = [f"{c:+.6f}" for c in _vec(sample.gyro)]
    return encode_ascii("VNYMR", ypr + mag + accel + gyro)


def sensor_register(reg: int, sample: Sample) -> list[str]:
    """The values of measurement register ``reg`` (one of `SENSOR_REGISTERS`) for ``sample``, in
    NED/FRD: mag gauss, accel m/s^2, gyro rad/s as in ``$VNYMR``; temperature degC, pressure
    kPa; register 239's true body acceleration is the accelerometer's reading less gravity's."""
    sample = to_device_frame(sample, "NED", "FRD")
    mag = [f"{c * GAUSS_PER_UT:+.4f}" for c in _vec(sample.mag)]
    accel = [f"{c:+07.3f}" for c in _vec(sample.accel)]
    gyro = [f"{c:+.6f}" for c in _vec(sample.gyro)]
    if reg == 17:
        return mag
    if reg == 18:
        return accel
    if reg == 19:
        return gyro
    if reg == 20:
        return mag + accel + gyro
    if reg == 54:
        temp = sample.temp_c if sample.temp_c is not None else TEMPERATURE_C
        return mag + accel + gyro + [f"{temp:+05.1f}", f"{PRESSURE_KPA:+07.3f}"]
    w, x, y, z = sample.q  # body (FRD) to NED: at rest the accelerometer reads -g along down
    at_rest = (-2 * (x * z - w * y) * G, -2 * (y * z + w * x) * G, -(1 - 2 * (x * x + y * y)) * G)
    reading = sample.accel if sample.accel is not None else at_rest
    body = [f"{a - r:+07.3f}" for a, r in zip(reading, at_rest, strict=True)]
    ypr = encode_register("VNYPR", sample)
    angles = ypr[1 : ypr.index(b"*")].decode().split(",")[1:]
    return angles + body + gyro


def _vec(v: tuple[float, float, float] | None) -> tuple[float, float, float]:
    return (0.0, 0.0, 0.0) if v is None else v


def encode_sample(sample: Sample) -> bytes:
    """The ``$VNQMR`` sentence (``$VNQTN`` when the sample has no accel/gyro/mag) for a sample.

    A sample in other frames (the simulator's ENU/FLU) is first re-expressed in NED/FRD; the
    quaternion goes on the wire scalar last. ``sample.mag`` is taken in microtesla (the
    simulator's unit) and sent in gauss, as the device does (1 G = 100 uT).
    """
    sample = to_device_frame(sample, "NED", "FRD")
    w, x, y, z = sample.q
    quat = [f"{c:+.6f}" for c in (x, y, z, w)]
    if sample.accel is None and sample.gyro is None and sample.mag is None:
        return encode_ascii("VNQTN", quat)
    mag = [f"{c * GAUSS_PER_UT:+.4f}" for c in _vec(sample.mag)]
    accel = [f"{c:+07.3f}" for c in _vec(sample.accel)]
    gyro = [f"{c:+.6f}" for c in _vec(sample.gyro)]
    return encode_ascii("VNQMR", quat + mag + accel + gyro)


def encode_binary(sample: Sample) -> bytes:
    """A binary frame for a sample: group 1 Quaternion (+ TimeStartup, AngularRate, Accel) and
    group 3 Temp and Mag, each only when the sample has it.

    TimeStartup is ``sample.device_t`` in ns; the quaternion goes on the wire scalar last;
    ``sample.mag`` is taken in microtesla and sent in gauss. A sample in other frames is first
    re-expressed in NED/FRD.
    """
    sample = to_device_frame(sample, "NED", "FRD")
    w, x, y, z = sample.q
    common = 1 << 4
    values: list[float | int] = [x, y, z, w]
    fmt = "<"
    if sample.device_t is not None:
        common |= 1 << 0
        fmt += "Q"
        values.insert(0, round(sample.device_t * 1e9))
    fmt += "4f"
    for bit, vector in ((5, sample.gyro), (8, sample.accel)):
        if vector is not None:
            common |= 1 << bit
            fmt += "3f"
            values.extend(vector)
    imu = 0
    if sample.temp_c is not None:
        imu |= 1 << 4
        fmt += "f"
        values.append(sample.temp_c)
    if sample.mag is not None:
        imu |= 1 << 8
        fmt += "3f"
        values.extend(m * GAUSS_PER_UT for m in sample.mag)
    if imu:
        header = struct.pack("<BHH", 0x05, common, imu)
    else:
        header = struct.pack("<BH", 0x01, common)
    body = header + struct.pack(fmt, *values)
    return b"\xfa" + body + struct.pack(">H", crc16_xmodem(body))
