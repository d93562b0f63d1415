"""orientbridge's reference sketches' ``rate`` command, both ways: the line the host sends and
the one the sketch answers, the sketches' command reader and their rate rules as the simulated
sketches answer them (mirroring ``ob_command.c`` and the ``.ino`` files, which the firmware
tests check against these), and the host's conversation, `SketchRateSetup`, which the ``text``
and ``mpu6050-dmp`` families set up with. Syntax and sources: ``firmware_protocols/text/SPEC.md``,
"Set-up".

``rate HZ`` sets the output rate to the nearest one the sketch can do and is answered
``# rate=R`` (R in Hz, 3 decimals); ``rate`` alone is answered the same with the present rate;
anything else ``# error: ...``. Replies start with ``#``, which the stream parsers skip.
"""

from __future__ import annotations

import re

from orientbridge.protocols.setups import (
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    NoAnswer,
    SetupReport,
    SetupRequest,
    format_rate,
)

__all__ = [
    "CommandLines",
    "SketchRateSetup",
    "answer_command",
    "parse_command",
    "rate_command",
    "rate_reply",
    "sketch_rate",
]

# -- the sketch's side (what the simulated sketches answer) ------------------------------------


def sketch_rate(sketch: str, hz: float) -> float:
    """The rate (Hz) reference sketch ``sketch`` ("bno055", "bno08x", "teapot") runs at after
    ``rate HZ``: what its integer period allows, within its limits (firmware_protocols/text and
    mpu6050-dmp SPEC.md, "Set-up")."""
    if sketch == "bno055":  # whole milliseconds between lines, 10 ms (the fusion rate) to 1 s
        period_ms = min(1000, max(10, int(1000.0 / hz + 0.5)))
        return 1000.0 / period_ms
    if sketch == "bno08x":  # the report interval in microseconds, 2.5 ms (400 Hz) to 1 s
        interval_us = min(1_000_000, max(2500, int(1e6 / hz + 0.5)))
        return 1e6 / interval_us
    if sketch == "teapot":  # the DMP's FIFO rate 200 Hz / (1 + X), X = 0..255
        divisor = min(255, max(0, int(200.0 / hz + 0.5) - 1))
        return 200.0 / (1 + divisor)
    raise ValueError(f"unknown sketch {sketch!r}")


#: Seconds from the end of a command line to the sketch's reply (its loop runs every ms).
REPLY_DELAY = 0.001
#: The sketches' command buffer (a line of COMMAND_MAX - 1 bytes or more is dropped whole).
COMMAND_MAX = 32


class CommandLines:
    """The reference sketches' command reader: bytes in, complete lines out (``\r`` and
    ``\n`` end a line, a line longer than `COMMAND_MAX` is dropped)."""

    def __init__(self) -> None:
        self._line = bytearray()
        self._overflow = False

    def feed(self, data: bytes) -> list[str]:
        lines = []
        for b in data:
            if b in (0x0A, 0x0D):
                if self._line and not self._overflow:
                    lines.append(self._line.decode("ascii", "replace"))
                self._line.clear()
                self._overflow = False
            elif len(self._line) < COMMAND_MAX - 1:
                self._line.append(b)
            else:
                self._overflow = True
        return lines


def parse_command(line: str) -> tuple[str, float | None]:
    """A command line as the sketches read it (ob_command.c): ``("set", hz)`` for
    ``rate HZ``, ``("query", None)`` for ``rate``, ``("unknown", None)`` otherwise. Bytes before
    the word ``rate`` are ignored (such as the lone ``r`` some hosts send to start MotionApps
    demos); HZ is a positive decimal with at most 6 digits before its point."""
    at = line.find("rate")
    if at < 0:
        return "unknown", None
    word = line[at + 4 :].strip(" \t")
    if not word:
        return "query", None
    whole, _, frac = word.partition(".")
    digits = (whole + frac).isdigit() if (whole + frac) else False
    if not digits or len(whole) > 6 or "." in frac:
        return "unknown", None
    hz = float(f"{whole or 0}.{frac[:6] or 0}")
    return ("set", hz) if hz > 0 else ("unknown", None)


def answer_command(line: str, sketch: str, rate: float) -> tuple[bytes, float | None]:
    """The reply of reference sketch ``sketch`` running at ``rate`` to command ``line``, and
    the new rate (None when unchanged): ``rate HZ`` and ``rate`` -> ``# rate=R``, anything else
    -> ``# error: ...``."""
    kind, hz = parse_command(line)
    lead = b"\r\n" if sketch == "teapot" else b""  # the teapot sketch ends its binary frame first
    if kind == "unknown":
        return lead + b"# error: send rate HZ (e.g. rate 50) or rate\r\n", None
    new = sketch_rate(sketch, hz) if kind == "set" else None
    return lead + f"# rate={rate if new is None else new:.3f}\r\n".encode(), new


# -- the host's side -----------------------------------------------------------------------

_REPLY = re.compile(rb"# (rate=(\d+(?:\.\d+)?)|error: [^\r\n]*)\r?\n")


def rate_command(hz: float | None = None) -> bytes:
    """``rate HZ\\n`` (HZ with up to 3 decimals), or the query ``rate\\n``."""
    if hz is None:
        return b"rate\n"
    return f"rate {hz:.3f}".rstrip("0").rstrip(".").encode() + b"\n"


def rate_reply(buf: bytes | bytearray) -> float | str | None:
    """The first reply line in ``buf``: the rate (Hz) of ``# rate=R``, the text of a
    ``# error: ...`` line, or None (not yet)."""
    match = _REPLY.search(buf)
    if match is None:
        return None
    if match.group(2) is not None:
        return float(match.group(2))
    return match.group(1).decode("ascii", "replace")


class SketchRateSetup(DeviceSetup):
    """The ``rate`` conversation of orientbridge's reference sketches (text and teapot)."""

    outputs = ("quaternion", "time")
    save_note = "the reference sketches keep no settings: a reset brings back their own rate"
    sketches = ""  # the sketch folder(s), for the message when nothing answers
    # the sketch reads the port in its loop (every millisecond or so)
    timeout = 0.25
    retries = 2

    def _ask(self, hz: float | None) -> float:
        what = "rate" if hz is None else f"rate {hz:g}"
        try:
            answer = self.request(rate_command(hz), rate_reply, f"'{what}'")
        except NoAnswer as exc:
            raise NoAnswer(
                f"{exc} Only orientbridge's reference sketches ({self.sketches}) take the rate "
                "command; other firmware has nothing to set from here",
                unheard=exc.unheard,
            ) from None
        if isinstance(answer, str):
            raise DeviceRefused(f"the {self.protocol} firmware answered '{what}' with: {answer}")
        return answer

    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        if request.rate is not None:
            report.rate = self._ask(request.rate)
            if format_rate(report.rate) != format_rate(request.rate):
                report.notes.append(
                    f"{self.protocol} firmware runs at {format_rate(report.rate)}, the nearest "
                    f"rate it can to {format_rate(request.rate)}"
                )
        if request.outputs is not None:
            report.outputs = self.outputs

    def query(self) -> DeviceConfig:
        return DeviceConfig(rate=self._ask(None), outputs=self.outputs)
