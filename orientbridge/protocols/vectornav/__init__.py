"""VectorNav VN-100/200/300: ASCII `$VN...` sentences and binary output frames. `parser`
reads both; `sim` is the simulated VectorNav (the outputs it sends)."""

from orientbridge.protocols.vectornav.parser import (
    BINARY_FIELDS,
    MAX_SENTENCE,
    VectorNavParser,
    crc16_xmodem,
    encode_ascii,
)
from orientbridge.protocols.vectornav.setup import VectorNavSetup
from orientbridge.protocols.vectornav.sim import SimulatedVectorNav, encode_binary, encode_sample

__all__ = [
    "BINARY_FIELDS",
    "MAX_SENTENCE",
    "PROTOCOLS",
    "SimulatedVectorNav",
    "VectorNavParser",
    "VectorNavSetup",
    "crc16_xmodem",
    "encode_ascii",
    "encode_binary",
    "encode_sample",
]

# the simulated device imusim:// hosts, and its factory output as the plain-function hook
VectorNavParser.simulator = SimulatedVectorNav
VectorNavParser.setup_class = VectorNavSetup
VectorNavParser.encode_sample = staticmethod(encode_sample)

PROTOCOLS = [VectorNavParser]
