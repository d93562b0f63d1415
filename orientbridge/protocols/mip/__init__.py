"""MicroStrain / LORD / HBK MIP packets (3DM-GX3/GX4/GX5, CV5/CV7). `parser` reads the data
packets; `sim` is the simulated 3DM-GX5-25 (the packets it streams)."""

from orientbridge.protocols.mip.parser import (
    FILTER_SET,
    SENSOR_SET,
    STANDARD_GRAVITY,
    SYNC,
    MIPParser,
    encode_packet,
    fletcher16,
)
from orientbridge.protocols.mip.setup import MipSetup
from orientbridge.protocols.mip.sim import SimulatedMip, encode_sample

__all__ = [
    "FILTER_SET",
    "PROTOCOLS",
    "SENSOR_SET",
    "STANDARD_GRAVITY",
    "SYNC",
    "MIPParser",
    "MipSetup",
    "SimulatedMip",
    "encode_packet",
    "encode_sample",
    "fletcher16",
]

# the simulated device imusim:// hosts, and its factory output as the plain-function hook
MIPParser.simulator = SimulatedMip
MIPParser.setup_class = MipSetup
MIPParser.encode_sample = staticmethod(encode_sample)

PROTOCOLS = [MIPParser]
