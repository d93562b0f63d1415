"""Moved to `orientbridge.protocols.bno08x` (`rvc`, `sim`); this path keeps working for existing
imports."""

from orientbridge.protocols.bno08x.rvc import (
    ACCEL_SCALE,
    ANGLE_SCALE,
    FRAME_LEN,
    HEADER,
    Bno08xRvcParser,
)
from orientbridge.protocols.bno08x.sim import frame

__all__ = [
    "ACCEL_SCALE",
    "ANGLE_SCALE",
    "FRAME_LEN",
    "HEADER",
    "PROTOCOLS",
    "Bno08xRvcParser",
    "frame",
]

PROTOCOLS = [Bno08xRvcParser]
