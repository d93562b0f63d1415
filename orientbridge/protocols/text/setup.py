"""Setting orientbridge's reference text firmware up: its one-line ``rate`` command
(`orientbridge.protocols.sketches`). Nothing is stored (the sketches have no settings memory:
the rate is back to its compile-time value after a reset), and the line carries only the
quaternion and the time. Other firmware that prints text lines has nothing to set: it does not
answer, and the set-up says so.
"""

from __future__ import annotations

from orientbridge.protocols.sketches import SketchRateSetup

__all__ = ["TextSetup"]


class TextSetup(SketchRateSetup):
    """``rate`` on the text reference sketches (BNO055: whole milliseconds, 1 to 100 Hz;
    BNO08x: whole microseconds, 1 to 400 Hz)."""

    protocol = "text"
    sketches = "firmware_protocols/text/firmware"
