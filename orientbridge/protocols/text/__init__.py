"""Plain text quaternion lines from hobby firmware. `parser` reads them; `sim` is the simulated
reference firmware (the line it prints)."""

from orientbridge.protocols.text.parser import MAX_LINE, TextParser, parse_columns
from orientbridge.protocols.text.setup import TextSetup
from orientbridge.protocols.text.sim import SimulatedTextFirmware, encode_line, encode_sample

__all__ = [
    "MAX_LINE",
    "PROTOCOLS",
    "SimulatedTextFirmware",
    "TextParser",
    "TextSetup",
    "encode_line",
    "encode_sample",
    "parse_columns",
]

# the simulated device imusim:// hosts, and its factory output as the plain-function hook
TextParser.simulator = SimulatedTextFirmware
TextParser.setup_class = TextSetup
TextParser.encode_sample = staticmethod(encode_sample)

PROTOCOLS = [TextParser]
