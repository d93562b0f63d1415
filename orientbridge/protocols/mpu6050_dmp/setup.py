"""Setting orientbridge's MPU6050 teapot sketch up: its one-line ``rate`` command
(`orientbridge.protocols.sketches`), which sets the DMP's FIFO rate to the nearest
200 Hz / (1 + X). The reply line comes between the binary frames. Nothing is stored (a reset
loads X = 1, 100 Hz, again), and the frame carries only the quaternion and its counter. The
I2Cdev library's own demo reads no commands: it does not answer, and the set-up says so.
"""

from __future__ import annotations

from orientbridge.protocols.sketches import SketchRateSetup

__all__ = ["Mpu6050DmpSetup"]


class Mpu6050DmpSetup(SketchRateSetup):
    """``rate`` on the teapot reference sketch (the DMP's rates: 200, 100, 66.7, 50, 40 ...)."""

    protocol = "mpu6050-dmp"
    outputs = ("quaternion",)
    sketches = "firmware_protocols/mpu6050-dmp/firmware"
