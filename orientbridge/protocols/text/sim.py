"""The simulated text-line firmware: the checksummed line orientbridge's reference firmware
(``firmware_protocols/text/firmware``) prints for a sample, and its ``rate`` command.

`SimulatedTextFirmware` is the device ``imusim://text`` hosts; `encode_sample` is its line as a
function and `encode_line` writes any line of numbers.
"""

from __future__ import annotations

from typing import ClassVar

from orientbridge.protocols.base import Sample
from orientbridge.protocols.checksums import xor8
from orientbridge.protocols.simulated import SimulatedDevice
from orientbridge.protocols.sketches import REPLY_DELAY, CommandLines, answer_command

__all__ = ["SimulatedTextFirmware", "encode_line", "encode_sample"]


class SimulatedTextFirmware(SimulatedDevice):
    """Our reference firmware printing ``$t,w,x,y,z*HH`` once per sample, and answering its
    ``rate HZ`` / ``rate`` commands with a ``# rate=R`` line (``sketch``: which reference sketch
    it is, for the rates it can do; ``none``: other firmware, which answers nothing)."""

    name = "text"
    url_options: ClassVar[dict[str, str]] = {
        "sketch": "bno055 (default), bno08x: the reference sketch's rates; none: no commands"
    }

    def configure(self, options: dict[str, str]) -> None:
        self.sketch = options.pop("sketch", "bno055")
        if self.sketch not in ("bno055", "bno08x", "none"):
            raise ValueError(f"sketch={self.sketch}: use sketch=bno055, bno08x or none")
        self._commands = CommandLines()

    def encode(self, sample: Sample) -> bytes:
        return encode_sample(sample)

    def receive(self, data: bytes, now: float) -> None:
        if self.sketch == "none":
            return
        for line in self._commands.feed(data):
            reply, new = answer_command(line, self.sketch, self.stream_rates().get("data", 0))
            self.send(reply, now + REPLY_DELAY)
            if new is not None:
                self.set_stream("data", new, now + REPLY_DELAY)


def encode_line(values: list[float], checksum: bool = True, digits: int = 6) -> bytes:
    """``$v1,v2,...*HH\\r\\n`` (or ``v1,v2,...\\r\\n`` without checksum)."""
    payload = ",".join(f"{v:.{digits}f}" for v in values).encode("ascii")
    if not checksum:
        return payload + b"\r\n"
    return b"$" + payload + b"*%02X\r\n" % xor8(payload)


def encode_sample(sample: Sample) -> bytes:
    """The checksummed line our reference firmware prints: ``$t,w,x,y,z*HH`` (t in seconds),
    or ``$w,x,y,z*HH`` when the sample has no device time."""
    if sample.device_t is None:
        return encode_line(list(sample.q))
    return encode_line([sample.device_t, *sample.q])
