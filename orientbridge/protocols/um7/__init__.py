"""Redshift Labs / CH Robotics UM7: binary 'snp' register packets. `parser` reads them;
`sim` is the simulated UM7 (the packets it broadcasts)."""

from orientbridge.protocols.um7.parser import (
    DREG_EULER_PHI_THETA,
    DREG_EULER_PSI,
    DREG_EULER_TIME,
    DREG_GYRO_PROC_X,
    DREG_HEALTH,
    DREG_QUAT_AB,
    DREG_QUAT_CD,
    DREG_QUAT_TIME,
    DREG_TEMPERATURE,
    EULER_SCALE,
    PT_COMMAND_FAILED,
    PT_HAS_DATA,
    PT_HIDDEN,
    PT_IS_BATCH,
    QUAT_SCALE,
    RATE_SCALE,
    SYNC,
    UM7Parser,
    encode_packet,
)
from orientbridge.protocols.um7.setup import UM7Setup
from orientbridge.protocols.um7.sim import SimulatedUM7, encode_euler, encode_sample

__all__ = [
    "DREG_EULER_PHI_THETA",
    "DREG_EULER_PSI",
    "DREG_EULER_TIME",
    "DREG_GYRO_PROC_X",
    "DREG_HEALTH",
    "DREG_QUAT_AB",
    "DREG_QUAT_CD",
    "DREG_QUAT_TIME",
    "DREG_TEMPERATURE",
    "EULER_SCALE",
    "PROTOCOLS",
    "PT_COMMAND_FAILED",
    "PT_HAS_DATA",
    "PT_HIDDEN",
    "PT_IS_BATCH",
    "QUAT_SCALE",
    "RATE_SCALE",
    "SYNC",
    "SimulatedUM7",
    "UM7Parser",
    "UM7Setup",
    "encode_euler",
    "encode_packet",
    "encode_sample",
]

# the simulated device imusim:// hosts, and its factory output as the plain-function hook
UM7Parser.simulator = SimulatedUM7
UM7Parser.setup_class = UM7Setup
UM7Parser.encode_sample = staticmethod(encode_sample)

PROTOCOLS = [UM7Parser]
