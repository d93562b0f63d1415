"""Setting a BNO055 up: nothing of the output is the chip's to keep. The BNO055 never streams:
its driver polls the fusion registers (Bosch BNO055 datasheet §4.7 UART, §3.3 modes), so the
output rate is the host's polling period and the content the registers it reads. ``--setup
rate=..,outputs=..`` on the streaming commands therefore becomes the driver's ``rate_hz`` and
``fields``; the chip fuses at 100 Hz (datasheet Table 3-14, NDOF), so a faster rate would read
each fused sample twice and is set to 100 Hz. The chip keeps no settings across a power cycle
(``--save`` is refused) and its UART runs at 115200 baud only. ``orientbridge setup --query``
reads what the chip says of itself: chip id, software revision, mode, units, calibration.
"""

from __future__ import annotations

from typing import Any

from orientbridge.protocols.bno055.parser import (
    CHIP_ID,
    REG_CALIB_STAT,
    REG_CHIP_ID,
    REG_OPR_MODE,
    REG_UNIT_SEL,
    STATUS,
    read_request,
)
from orientbridge.protocols.setups import (
    BadRequest,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    SetupReport,
    SetupRequest,
)

__all__ = ["FUSION_RATE_HZ", "Bno055Setup"]

#: The NDOF fusion output rate (datasheet Table 3-14): polling faster repeats samples.
FUSION_RATE_HZ = 100.0
_MODE_NAMES = {0x00: "CONFIG", 0x08: "IMU", 0x09: "COMPASS", 0x0A: "M4G", 0x0B: "NDOF_FMC_OFF",
               0x0C: "NDOF"}  # fmt: skip


class Bno055Setup(DeviceSetup):
    """The BNO055's set-up: its driver's options (see the module docstring)."""

    protocol = "bno055"
    outputs = ("quaternion", "euler", "accel", "gyro", "mag", "temp")
    can_save = False
    save_note = "the BNO055 keeps no settings across a power cycle"
    streams = False
    timeout = 0.1
    retries = 3
    rates_text = "up to 100 Hz, the chip's fusion rate (the host polls)"

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return min(float(hz), FUSION_RATE_HZ)

    @classmethod
    def driver_options(cls, request: SetupRequest) -> dict[str, Any] | None:
        options: dict[str, Any] = {}
        if request.rate is not None:
            options["rate_hz"] = cls.nearest_rate(request.rate)
        if request.outputs is not None:  # the quaternion is always read
            options["fields"] = tuple(o for o in request.outputs if o != "quaternion")
        return options

    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        raise BadRequest(
            "bno055 is polled: its rate and content are the host's, chosen per streaming "
            "command: type --setup rate=50 (or --option rate_hz=50) on stream, record, follow "
            "or view; orientbridge setup --query reads the chip"
        )

    def read(self, reg: int, length: int, what: str) -> bytes:
        def reply(buf: bytearray):
            if len(buf) >= 2 and buf[0] == 0xEE:
                name = STATUS.get(buf[1], f"status {buf[1]:#04x}")
                raise DeviceRefused(f"bno055 answered {name} to a read of {what}")
            if len(buf) >= 2 + length and buf[0] == 0xBB and buf[1] == length:
                return bytes(buf[2 : 2 + length])
            return None

        return self.request(read_request(reg, length), reply, f"a read of {what}")

    def query(self) -> DeviceConfig:
        ids = self.read(REG_CHIP_ID, 7, "the chip ids")
        mode = self.read(REG_OPR_MODE, 1, "OPR_MODE")[0] & 0x0F
        units = self.read(REG_UNIT_SEL, 1, "UNIT_SEL")[0]
        calib = self.read(REG_CALIB_STAT, 1, "CALIB_STAT")[0]
        sw = ids[5] << 8 | ids[4]
        return DeviceConfig(
            baud=115200,
            model="BNO055" if ids[0] == CHIP_ID else f"chip id {ids[0]:#04x}",
            # in Bosch's notation: SW_REV_ID 0x0311, bootloader 0x15 (the datasheet's table
            # prints 0x0308 as "0.3.0.8": the revision's hex digits, not decimal bytes)
            firmware=f"0x{sw:04X} (bootloader 0x{ids[6]:02X})",
            details={
                "mode": _MODE_NAMES.get(mode, f"{mode:#04x}"),
                "orientation format": "Android" if units & 0x80 else "Windows",
                "calibration (sys, gyro, accel, mag)": " ".join(
                    str((calib >> shift) & 3) for shift in (6, 4, 2, 0)
                ),
            },
        )
