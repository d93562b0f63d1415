"""A simulated Bosch BNO055 on its UART: a register map that answers requests like the chip.

`SimulatedBno055` holds register pages 0 and 1 with the datasheet's reset values, obeys OPR_MODE
(configuration registers of both pages are written in CONFIG mode only, but for OPR_MODE and the
interrupt registers INT_MSK / INT_EN: a write in a fusion mode is acknowledged ``EE 01`` and
ignored, as the chip ignores it; fusion registers read zero in
CONFIG mode and until the mode switch has settled), resets on SYS_TRIGGER RST_SYS (defaults back,
CONFIG mode, silent for the 650 ms power-on time), fills the data registers from an orientation
function of time (quaternion Q14 w first; Euler per the datasheet's Table 3-13: heading 0..360
increasing clockwise, roll +-90 about y, pitch +-180 about x with the sign of UNIT_SEL's
Android/Windows bit; gravity as the accelerometer, the motion's rate and field as gyroscope and
magnetometer when its host gives them, temperature, calibration) and can inject
faults: an ``EE 07`` bus overrun every N requests, a silent chip, a power-on delay.
`SimulatedBno055Port` puts it behind a pyserial-like object (``write``, ``read``,
``in_waiting``) that records the two-way traffic, for the driver's tests; `SimulatedBno055Device`
is the chip as ``imusim://bno055`` hosts it. Written from the datasheet; it shares no code with
the parser. See ``firmware_protocols/bno055/SPEC.md`` for the sources of each choice.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable

import numpy as np

from orientbridge.protocols.simulated import SimulatedDevice

__all__ = [
    "SimulatedBno055",
    "SimulatedBno055Device",
    "SimulatedBno055Port",
    "spin",
    "table_3_13_euler",
]

Quat = tuple[float, float, float, float]
_CONFIG = 0x00
_FUSION = {0x08, 0x09, 0x0A, 0x0B, 0x0C}
_SETTLE_FROM_CONFIG_S = 0.007
_SETTLE_TO_CONFIG_S = 0.019
#: Registers writable in any mode (the rest only in CONFIG mode).
_ALWAYS_WRITABLE = {0x07, 0x3D, 0x3E, 0x3F}
#: Power-on (and reset) time: the chip answers nothing before it (datasheet: 650 ms typical).
POWER_ON_S = 0.65
#: Page 0 reset values: chip, accel, mag, gyro ids, software revision 0x0311 (what real chips
#: report), bootloader 0x15, UNIT_SEL 0x80 (Table 4-2's value: Android orientation),
#: AXIS_MAP_CONFIG 0x24 (x, y, z as printed), AXIS_MAP_SIGN 0.
PAGE0_RESET = {
    0x00: 0xA0, 0x01: 0xFB, 0x02: 0x32, 0x03: 0x0F, 0x04: 0x11, 0x05: 0x03, 0x06: 0x15,
    0x3B: 0x80, 0x41: 0x24, 0x42: 0x00,
}  # fmt: skip
#: Page 1 reset values: ACC_Config 0x0D (4 g, 62.5 Hz, normal), MAG_Config 0x6D (20 Hz,
#: regular, forced), GYR_Config_0 0x38 (2000 dps, 32 Hz), GYR_Config_1 0 (normal),
#: ACC_NM_THRES 0x0A, ACC_NM_SET 0x0B, GYR_HR_Y/Z_SET 0x01, GYR_DUR_X/Y/Z 0x19,
#: GYR_AM_THRES 0x04; the registers the datasheet pages we read do not print stay 0.
PAGE1_RESET = {
    0x08: 0x0D, 0x09: 0x6D, 0x0A: 0x38, 0x0B: 0x00, 0x15: 0x0A, 0x16: 0x0B,
    0x19: 0x19, 0x1A: 0x01, 0x1B: 0x19, 0x1C: 0x01, 0x1D: 0x19, 0x1E: 0x04,
}  # fmt: skip
#: Page 1 registers that hold configuration (writable in CONFIG mode); 0x50-0x5F is the
#: read-only unique id.
_PAGE1_WRITABLE = set(range(0x08, 0x20))
#: Page 1 registers writable in any mode: INT_MSK (0x0F) and INT_EN (0x10), "the interrupt
#: registers", the datasheet's exception to CONFIG-only writes (§3.3.1).
_PAGE1_ALWAYS_WRITABLE = {0x0F, 0x10}
#: The magnetic field the chip reads when its host gives no motion's (uT, chip axes).
_FIXED_FIELD_UT = (20.0, -5.0, -40.0)


def spin(rate_rad_s: float = 0.5, axis: tuple[float, float, float] = (0.0, 0.0, 1.0)):
    """An orientation function: a constant rotation about ``axis`` at ``rate_rad_s``."""
    n = math.sqrt(sum(c * c for c in axis))
    ax, ay, az = (c / n for c in axis)

    def at(t: float) -> Quat:
        half = 0.5 * rate_rad_s * t
        s = math.sin(half)
        return (math.cos(half), ax * s, ay * s, az * s)

    return at


def _rotate_inverse(q: Quat, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """The world vector ``v`` expressed in the body frame of orientation ``q`` (R^T v)."""
    w, x, y, z = q
    r = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
    return tuple(sum(r[i][j] * v[i] for i in range(3)) for j in range(3))


def _i16(v: float) -> int:
    return max(-32768, min(32767, round(v)))


class SimulatedBno055:
    """The chip's register protocol. ``handle(request, now_s)`` returns the reply bytes (or b"").

    ``orientation(t)`` gives the true (w, x, y, z) at ``t`` seconds; ``sensors(t)``, if given,
    the gyroscope's rate (rad/s) and the magnetic field (uT) in chip axes then (else ``rates``
    and a fixed field). Faults: ``overrun_every`` (every Nth request is answered ``EE 07``),
    ``silent`` (answers nothing), ``power_on_s`` (no answer before that time since ``boot_s``).
    """

    def __init__(
        self,
        orientation: Callable[[float], Quat] | None = None,
        *,
        overrun_every: int = 0,
        power_on_s: float = 0.0,
        boot_s: float = 0.0,
        temperature_c: int = 24,
        sensors: Callable[[float], tuple[tuple, tuple]] | None = None,
    ) -> None:
        self.orientation = orientation or spin()
        self.sensors = sensors
        self.overrun_every = overrun_every
        self.power_on_s = power_on_s
        self.boot_s = boot_s
        self.silent = False
        self.temperature_c = temperature_c
        self.requests = 0
        self.resets = 0
        self.ignored_writes = 0
        self.rates = (0.0, 0.0, 0.0)
        self._load_defaults(boot_s)

    def _load_defaults(self, now_s: float) -> None:
        self.regs = bytearray(0x80)
        for reg, value in PAGE0_RESET.items():
            self.regs[reg] = value
        self.regs[0x34] = self.temperature_c & 0xFF
        self.page1 = bytearray(0x80)
        for reg, value in PAGE1_RESET.items():
            self.page1[reg] = value
        self.page1[0x50:0x60] = bytes(range(0x50, 0x60))  # UNIQUE_ID: any 16 fixed bytes
        self.page = 0
        self.mode_since = now_s

    @property
    def mode(self) -> int:
        return self.regs[0x3D] & 0x0F

    def handle(self, request: bytes, now_s: float) -> bytes:
        if self.silent or now_s - self.boot_s < self.power_on_s:
            return b""
        self.requests += 1
        if self.overrun_every and self.requests % self.overrun_every == 0:
            return b"\xee\x07"
        if len(request) < 4 or request[0] != 0xAA or request[1] not in (0, 1):
            return b"\xee\x06"  # WRONG_START_BYTE
        _, kind, reg, length = request[:4]
        if length == 0:
            return b"\xee\x09"
        if length > 128:
            return b"\xee\x08"
        if reg + length > 0x80:
            return b"\xee\x04"
        if kind == 1:
            self._refresh(now_s)
            return bytes((0xBB, length)) + self._read(reg, length)
        data = request[4 : 4 + length]
        if len(data) != length:
            return b"\xee\x0a"  # RECEIVE_CHARACTER_TIMEOUT: the host stopped mid-write
        return self._write(reg, data, now_s)

    def _read(self, reg: int, length: int) -> bytes:
        out = bytearray((self.page1 if self.page == 1 else self.regs)[reg : reg + length])
        if 0x07 in range(reg, reg + length):
            out[0x07 - reg] = self.page
        return bytes(out)

    def _write(self, reg: int, data: bytes, now_s: float) -> bytes:
        for offset, value in enumerate(data):
            addr = reg + offset
            if addr == 0x07:
                self.page = value & 0x01
                continue
            if self.page == 1:
                if addr not in _PAGE1_WRITABLE:
                    return b"\xee\x05"  # REGMAP_WRITE_DISABLED: the unique id is read-only
                if self.mode != _CONFIG and addr not in _PAGE1_ALWAYS_WRITABLE:
                    self.ignored_writes += 1  # the chip keeps its configuration in fusion modes
                    continue
                self.page1[addr] = value
                continue
            if addr < 0x3B and addr != 0x07:
                return b"\xee\x05"  # REGMAP_WRITE_DISABLED: read-only data registers
            if self.mode != _CONFIG and addr not in _ALWAYS_WRITABLE:
                self.ignored_writes += 1  # configuration needs CONFIG mode: ignored, as the chip
                continue
            if addr == 0x3F and value & 0x20:  # SYS_TRIGGER RST_SYS: the power-on reset
                self.resets += 1
                self._load_defaults(now_s)
                self.boot_s, self.power_on_s = now_s, POWER_ON_S
                return b"\xee\x01"
            if addr == 0x3D and (value & 0x0F) != self.mode:
                self.mode_since = now_s
            self.regs[addr] = value
        return b"\xee\x01"

    def _refresh(self, now_s: float) -> None:
        """Update the data registers for a read at ``now_s``."""
        regs = self.regs
        settle = _SETTLE_FROM_CONFIG_S if self.mode != _CONFIG else _SETTLE_TO_CONFIG_S
        if self.mode not in _FUSION or now_s - self.mode_since < settle:
            regs[0x08:0x34] = bytes(0x34 - 0x08)
            regs[0x35] = 0
            return
        q = self.orientation(now_s)
        if q[0] < 0:
            q = tuple(-c for c in q)
        units = regs[0x3B]
        gravity = _rotate_inverse(q, (0.0, 0.0, 9.80665))
        acc_lsb = 1000 / 9.80665 if units & 0x01 else 100.0
        gyr_lsb = 900.0 if units & 0x02 else 16.0 * 180 / math.pi
        eul_lsb = 900.0 if units & 0x04 else 16.0 * 180 / math.pi
        heading, roll, pitch = table_3_13_euler(q, android=bool(units & 0x80))
        rates, field = (
            (self.rates, _FIXED_FIELD_UT) if self.sensors is None else self.sensors(now_s)
        )
        struct.pack_into("<3h", regs, 0x08, *(_i16(g * acc_lsb) for g in gravity))
        struct.pack_into("<3h", regs, 0x0E, *(_i16(b * 16.0) for b in field))  # 16 LSB/uT
        struct.pack_into("<3h", regs, 0x14, *(_i16(r * gyr_lsb) for r in rates))
        struct.pack_into("<3h", regs, 0x1A, *(_i16(a * eul_lsb) for a in (heading, roll, pitch)))
        struct.pack_into("<4h", regs, 0x20, *(_i16(c * 16384) for c in q))
        struct.pack_into("<3h", regs, 0x2E, *(_i16(g * acc_lsb) for g in gravity))
        regs[0x35] = 0xFF  # fully calibrated


def take_requests(buf: bytearray) -> list[bytes]:
    """Cut the complete UART requests (``AA 00 reg len data`` / ``AA 01 reg len``) off the
    front of ``buf``; a byte that cannot start one is a request of its own (the chip answers
    it WRONG_START_BYTE). An incomplete request stays in ``buf``."""
    out = []
    while buf:
        if buf[0] != 0xAA:
            out.append(bytes(buf[:1]))
            del buf[:1]
            continue
        if len(buf) < 4:
            break
        need = 4 + (buf[3] if buf[1] == 0 else 0)
        if len(buf) < need:
            break
        out.append(bytes(buf[:need]))
        del buf[:need]
    return out


def table_3_13_euler(q: Quat, android: bool = True) -> tuple[float, float, float]:
    """(heading, roll, pitch) in radians as the chip's Euler registers hold them for the
    orientation ``q`` (w, x, y, z; chip axes to a z-up world), per the datasheet's Table 3-13:
    heading 0..2 pi, increasing clockwise (seen from above: the negated yaw about z); roll
    -pi/2..pi/2, the rotation about y; pitch -pi..pi, the rotation about x, increasing by the
    right-hand rule in the Windows format and decreasing in the Android format (UNIT_SEL bit 7).
    The angles are those of ``q = Rz(-heading) Ry(roll) Rx(pitch)`` (Windows signs)."""
    w, x, y, z = q
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    about_y = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    about_x = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    heading = (-yaw) % (2 * math.pi)
    return heading, about_y, -about_x if android else about_x


class SimulatedBno055Port:
    """A pyserial-like port wired to a `SimulatedBno055`.

    ``write`` hands complete requests to the chip and queues its replies; ``read(size)`` returns
    what is queued (never blocks); ``in_waiting`` says how much. ``clock()`` gives seconds (the
    test's fake clock, or time.monotonic). ``records`` logs ``(t_s, "tx"|"rx", bytes)``.
    """

    def __init__(
        self, chip: SimulatedBno055 | None = None, clock: Callable[[], float] | None = None
    ):
        self.chip = chip or SimulatedBno055()
        self.clock = clock or time.monotonic
        self.records: list[tuple[float, str, bytes]] = []
        self.is_open = True
        self.timeout = 0
        self.baudrate = 115200
        self._tx = bytearray()
        self._rx = bytearray()

    def write(self, data: bytes) -> int:
        now = self.clock()
        self.records.append((now, "tx", bytes(data)))
        self._tx += data
        for request in take_requests(self._tx):
            self._answer(self.chip.handle(request, now), now)
        return len(data)

    def _answer(self, reply: bytes, now: float) -> None:
        if reply:
            self.records.append((now, "rx", reply))
            self._rx += reply

    @property
    def in_waiting(self) -> int:
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def reset_input_buffer(self) -> None:
        self._rx.clear()

    def close(self) -> None:
        self.is_open = False


class SimulatedBno055Device(SimulatedDevice):
    """The chip as ``imusim://bno055`` hosts it: silent unless asked, it answers each request
    the host writes at the time it arrives, moving along the motion (its driver sets the rate)."""

    name = "bno055"

    def configure(self, options: dict[str, str]) -> None:
        self.chip = SimulatedBno055(self._orientation, sensors=self._sensors)
        self._tx = bytearray()

    def _orientation(self, t: float) -> Quat:
        (sample,) = self.truth(np.array([t]))
        return tuple(map(float, sample.q))

    def _sensors(self, t: float) -> tuple[tuple, tuple]:
        """The motion's body rate (rad/s) and the field it sees (uT), in chip axes."""
        (sample,) = self.truth(np.array([t]))
        return sample.gyro, sample.mag

    def power_on(self, now: float) -> None:
        """A polled chip streams nothing."""

    def receive(self, data: bytes, now: float) -> None:
        self._tx += data
        for request in take_requests(self._tx):
            self.send(self.chip.handle(request, now), now)
