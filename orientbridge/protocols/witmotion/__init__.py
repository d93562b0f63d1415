"""WitMotion's standard protocol (WT901, JY901, HWT905, WT61): 11-byte 0x55 packets. `parser`
reads a stream (and decodes a whole log at once); `sim` is the simulated WitMotion."""

from orientbridge.protocols.witmotion.parser import (
    ACCEL,
    ACCEL_SCALE,
    ANGLE,
    ANGLE_SCALE,
    FRAME_LEN,
    GYRO,
    GYRO_SCALE,
    HEADER,
    MAG,
    QUAT,
    QUAT_SCALE,
    TEMP_SCALE,
    TIME,
    WitMotionParser,
)
from orientbridge.protocols.witmotion.setup import WitMotionSetup
from orientbridge.protocols.witmotion.sim import (
    SimulatedWitMotion,
    encode_angles,
    encode_sample,
    packet,
)

__all__ = [
    "ACCEL",
    "ACCEL_SCALE",
    "ANGLE",
    "ANGLE_SCALE",
    "FRAME_LEN",
    "GYRO",
    "GYRO_SCALE",
    "HEADER",
    "MAG",
    "PROTOCOLS",
    "QUAT",
    "QUAT_SCALE",
    "TEMP_SCALE",
    "TIME",
    "SimulatedWitMotion",
    "WitMotionParser",
    "WitMotionSetup",
    "encode_angles",
    "encode_sample",
    "packet",
]

# the simulated device imusim:// hosts, and its packets as the plain-function hooks
WitMotionParser.simulator = SimulatedWitMotion
WitMotionParser.setup_class = WitMotionSetup
WitMotionParser.encode_sample = staticmethod(encode_sample)
WitMotionParser.encode_angles = staticmethod(encode_angles)

PROTOCOLS = [WitMotionParser]
