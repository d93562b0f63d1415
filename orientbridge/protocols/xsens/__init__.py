"""Xsens MTi: the Xbus protocol and its MTData2 measurement frames. `wire` is the format both
ways, `parser` reads a stream, `batch` decodes a whole log at once, `sim` is the simulated
MTi."""

from orientbridge.protocols.xsens.parser import XsensParser, build_sample
from orientbridge.protocols.xsens.setup import XsensSetup
from orientbridge.protocols.xsens.sim import SimulatedXsens, encode_sample
from orientbridge.protocols.xsens.wire import (
    ACCELERATION,
    BARO_PRESSURE,
    CLIP_FLAGS,
    DELTA_Q,
    DELTA_V,
    EULER_ANGLES,
    FLOAT_KEYS,
    FRAME_BITS,
    FRAMES,
    FREE_ACCELERATION,
    MAGNETIC_FIELD,
    MASTER_BID,
    MAX_EXT_LEN,
    MESSAGE_NAMES,
    MTDATA2,
    PACKET_COUNTER,
    PREAMBLE,
    QUATERNION,
    RATE_OF_TURN,
    ROTATION_MATRIX,
    SAMPLE_TIME_COARSE,
    SAMPLE_TIME_FINE,
    STATUS_BYTE,
    STATUS_WORD,
    TEMPERATURE,
    UINT_KEYS,
    Layout,
    checksum,
    compile_layout,
    extract_fields,
    floats,
    item,
    xbus_frame,
)

__all__ = [
    "ACCELERATION",
    "BARO_PRESSURE",
    "CLIP_FLAGS",
    "DELTA_Q",
    "DELTA_V",
    "EULER_ANGLES",
    "FLOAT_KEYS",
    "FRAMES",
    "FRAME_BITS",
    "FREE_ACCELERATION",
    "MAGNETIC_FIELD",
    "MASTER_BID",
    "MAX_EXT_LEN",
    "MESSAGE_NAMES",
    "MTDATA2",
    "PACKET_COUNTER",
    "PREAMBLE",
    "PROTOCOLS",
    "QUATERNION",
    "RATE_OF_TURN",
    "ROTATION_MATRIX",
    "SAMPLE_TIME_COARSE",
    "SAMPLE_TIME_FINE",
    "STATUS_BYTE",
    "STATUS_WORD",
    "TEMPERATURE",
    "UINT_KEYS",
    "Layout",
    "SimulatedXsens",
    "XsensParser",
    "XsensSetup",
    "build_sample",
    "checksum",
    "compile_layout",
    "encode_sample",
    "extract_fields",
    "floats",
    "item",
    "xbus_frame",
]

# the simulated device imusim:// hosts, and its factory output as the plain-function hook
XsensParser.simulator = SimulatedXsens
XsensParser.setup_class = XsensSetup
XsensParser.encode_sample = staticmethod(encode_sample)

PROTOCOLS = [XsensParser]
