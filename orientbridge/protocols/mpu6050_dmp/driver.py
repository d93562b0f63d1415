"""The host side of the I2Cdev MPU6050_DMP6 sketch: `Mpu6050DmpStarter` sends the key press it
waits for before it streams (the parser's ``driver_class``)."""

from __future__ import annotations

import time
from typing import ClassVar

from orientbridge.protocols.mpu6050_dmp.parser import Mpu6050DmpParser

__all__ = ["Mpu6050DmpStarter"]


class Mpu6050DmpStarter:
    """Sends the key press the I2Cdev MPU6050_DMP6 sketch waits for before it streams.

    The library's demo prints a prompt and waits for any character (the Processing teapot sends
    ``r``); a board that resets when the port opens (DTR) is in its boot loader for a second or
    two, so until a frame has been decoded ``r`` is sent again every ``interval_s`` seconds, at
    most ``tries`` times. Harmless to sketches that stream at once (orientbridge's own
    firmware): they ignore what they receive. Never raises `DeviceNotResponding`: a silent
    board is what the "no frame decoded" hint of the stream is for.
    """

    option_help: ClassVar[dict[str, str]] = {
        "interval_s": "seconds between the key presses that start the sketch",
        "tries": "how many key presses at most",
    }

    KEY = b"r"

    def __init__(
        self,
        port,
        parser: Mpu6050DmpParser,
        *,
        interval_s: float = 1.0,
        tries: int = 10,
        clock=time.monotonic_ns,
    ) -> None:
        if not interval_s > 0:
            raise ValueError(f"interval_s must be above 0, not {interval_s}")
        self.port = port
        self.parser = parser
        self.interval_ns = round(interval_s * 1e9)
        self.tries = tries
        self.sent = 0
        self._clock = clock
        self._last_ns = 0

    def start(self) -> None:
        self.sent = 0
        self._press(self._clock())

    def poll(self, now_ns: int) -> None:
        if self.parser.stats.frames or self.sent >= self.tries:
            return
        if now_ns - self._last_ns >= self.interval_ns:
            self._press(now_ns)

    def _press(self, now_ns: int) -> None:
        self.port.write(self.KEY)
        self.sent += 1
        self._last_ns = now_ns
