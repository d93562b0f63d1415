"""CEVA / Hillcrest BNO08x (BNO080, BNO085, BNO086) and its two serial interfaces. `rvc` reads
the UART-RVC frames; `shtp` reads SHTP over UART or SPI, `driver` enables the reports it sends;
`sim` is the simulated chip on both UART interfaces."""

from orientbridge.protocols.bno08x.driver import Bno08xShtpDriver, set_feature_command
from orientbridge.protocols.bno08x.rvc import Bno08xRvcParser
from orientbridge.protocols.bno08x.setup import Bno08xSetup
from orientbridge.protocols.bno08x.shtp import Bno08xShtpParser
from orientbridge.protocols.bno08x.sim import (
    SimulatedBno08xRvc,
    SimulatedBno08xShtp,
    encode_rotation_vector,
    encode_rvc,
)

__all__ = [
    "PROTOCOLS",
    "Bno08xRvcParser",
    "Bno08xSetup",
    "Bno08xShtpDriver",
    "Bno08xShtpParser",
    "SimulatedBno08xRvc",
    "SimulatedBno08xShtp",
    "encode_rotation_vector",
    "encode_rvc",
    "set_feature_command",
]

Bno08xShtpParser.driver_class = Bno08xShtpDriver
# the simulated devices imusim:// hosts, and their factory output as the plain-function hooks
Bno08xRvcParser.simulator = SimulatedBno08xRvc
Bno08xRvcParser.encode_sample = staticmethod(encode_rvc)
Bno08xShtpParser.simulator = SimulatedBno08xShtp
Bno08xShtpParser.setup_class = Bno08xSetup
Bno08xShtpParser.encode_sample = staticmethod(encode_rotation_vector)

PROTOCOLS = [Bno08xRvcParser, Bno08xShtpParser]
