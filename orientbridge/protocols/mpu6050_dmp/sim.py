"""The simulated MPU6050 running the I2Cdev MPU6050_DMP6 sketch (OUTPUT_TEAPOT): the frames it
prints for a sample.

`SimulatedMpu6050Dmp` is the device ``imusim://mpu6050-dmp`` hosts; `encode_sample` is its frame
as a function and `frame` builds any one from raw Q14 components.
"""

from __future__ import annotations

import struct
from typing import ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.conversions import clamp_i16
from orientbridge.protocols.mpu6050_dmp.parser import HEADER, TAIL
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.protocols.sketches import REPLY_DELAY, CommandLines, answer_command

__all__ = ["SimulatedMpu6050Dmp", "encode_sample", "frame"]

_QUAT = struct.Struct(">4h")


class SimulatedMpu6050Dmp(SimulatedDevice):
    """The sketch streaming one teapot frame per sample (as orientbridge's own firmware does at
    once; the I2Cdev demo first waits for a key press). ``sketch=orientbridge`` (default): the
    reference sketch, which also takes the ``rate HZ`` / ``rate`` lines and answers ``# rate=R``
    with the DMP's rate 200 / (1 + X) (`orientbridge.protocols.sketches`); ``sketch=i2cdev``: the
    library's demo, which reads no commands."""

    name = "mpu6050-dmp"
    url_options: ClassVar[dict[str, str]] = {
        "sketch": "orientbridge (default: takes the rate command) or i2cdev (reads no commands)"
    }

    def configure(self, options: dict[str, str]) -> None:
        self.sketch = options.pop("sketch", "orientbridge")
        if self.sketch not in ("orientbridge", "i2cdev"):
            raise ValueError(f"sketch={self.sketch}: use sketch=orientbridge or sketch=i2cdev")
        self._commands = CommandLines()

    def encode(self, sample: Sample) -> bytes:
        return encode_sample(sample)

    def receive(self, data: bytes, now: float) -> None:
        if self.sketch != "orientbridge":
            return
        for line in self._commands.feed(data):
            reply, new = answer_command(line, "teapot", self.stream_rates().get("data", 0))
            self.send(reply, now + REPLY_DELAY)
            if new is not None:  # the FIFO is reset: the next packet one new period on
                self.set_stream("data", new, now + REPLY_DELAY)


def frame(count: int, q14: tuple[int, int, int, int]) -> bytes:
    """One teapot frame from raw Q14 components (w, x, y, z) and the packet count."""
    return HEADER + _QUAT.pack(*q14) + bytes((0, count & 0xFF)) + TAIL


def encode_sample(sample: Sample) -> bytes:
    """The teapot frame the sketch would print for ``sample`` (count = seq mod 256)."""
    return frame(sample.seq or 0, tuple(clamp_i16(v * 16384.0) for v in sample.q))
