"""A live table that refreshes in place (plain ANSI): rate, q, Euler angles, gimbal-lock marker.

On a terminal the block is redrawn at most ``refresh_hz`` times a second by moving the cursor
up; on anything else (a pipe, a file) one summary line is printed per refresh instead. Every
line fits the terminal's width (read at each redraw): columns are abbreviated, then dropped,
then the line is cut, because a line that wraps moves everything below it down a row and the
next redraw, counting rows, leaves stale lines and a second header behind.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from typing import TextIO

from orientbridge.output.fit import cut as _cut
from orientbridge.output.fit import fit as _fit
from orientbridge.output.fit import terminal_width
from orientbridge.protocols.base import ParserStats, Sample
from orientbridge.rotation import gimbal_margin, quat_to_euler

_UP = "\x1b[{}F"  # cursor to the start of the line n lines up
_CLEAR = "\x1b[2K"


class RateMeter:
    """Samples per second over the last ``window`` seconds of the given times."""

    def __init__(self, window: float = 1.0):
        self.window = window
        self._times: deque[float] = deque()

    def add(self, t: float) -> None:
        self._times.append(t)
        while self._times and t - self._times[0] > self.window:
            self._times.popleft()

    @property
    def rate(self) -> float:
        if len(self._times) < 2 or self._times[-1] <= self._times[0]:
            return 0.0
        return (len(self._times) - 1) / (self._times[-1] - self._times[0])


def _signed(values, fmt: str = "{:+9.3f}") -> str:
    return "  ".join(fmt.format(v) for v in values)


class LiveTable:
    """Live view of a stream. ``stats`` returns the parser counters to show (optional).

    The Euler angles are the core's `quat_to_euler` in ``euler_seq``; the gimbal-lock marker
    shows when the core's `gimbal_margin` (distance of the middle angle from its singularity)
    is below ``lock_band_deg``.
    """

    def __init__(
        self,
        stream: TextIO,
        euler_seq: str = "ZYX",
        title: str = "",
        stats: Callable[[], ParserStats] | None = None,
        refresh_hz: float = 10.0,
        ansi: bool | None = None,
        clock: Callable[[], float] = time.monotonic,
        lock_band_deg: float = 5.0,
        width: int | None = None,
    ):
        self.stream = stream
        self.euler_seq = euler_seq
        self.title = title
        self.stats = stats
        self.period = 1.0 / refresh_hz
        self.ansi = stream.isatty() if ansi is None else ansi
        self.clock = clock
        self.lock_band_deg = lock_band_deg
        self._width = width  # None: the terminal's, read at each redraw
        self.count = 0
        self.meter = RateMeter()
        self._last: tuple[Sample, float | None] | None = None
        self._drawn = 0
        self._dirty = False
        self._next_render = 0.0
        if not self.ansi:
            self.period = max(self.period, 1.0)

    def write(self, sample: Sample, t: float | None) -> None:
        self.count += 1
        now = self.clock()
        self.meter.add(t if t is not None else now)
        self._last = (sample, t)
        self._dirty = True
        if now >= self._next_render:
            self._next_render = now + self.period
            self.render()

    @property
    def width(self) -> int:
        """Columns to fit: as given, else the terminal's (80 when it cannot be asked)."""
        if self._width is not None:
            return self._width
        if self.ansi:  # a terminal asked for (ansi=True) may be a test's stream: 80 then
            return terminal_width(self.stream, 80) or 80
        return 80

    def lines(self, width: int | None = None) -> list[str]:
        """The block's lines for the latest sample, each at most ``width - 1`` characters
        (the last column is left free: writing there leaves some terminals about to wrap)."""
        room = (width or 10_000) - 1
        out = [_cut(self.title, room)] if self.title else []
        if self._last is None:
            return [*out, _cut("waiting for samples...", room)]
        sample, t = self._last
        t_txt = "t -" if t is None else f"t {t:10.3f} s"
        rate = self.meter.rate
        out.append(
            _fit(
                room,
                f"rate    {rate:8.1f} Hz   samples {self.count:<9d} {t_txt}",
                f"{rate:6.1f} Hz  n {self.count}  {t_txt}",
            )
        )
        out.append(
            _fit(
                room,
                "q       w x y z " + _signed(sample.q, "{:+8.5f}"),
                "q " + " ".join(f"{c:+.4f}" for c in sample.q),
            )
        )
        seq = self.euler_seq
        angles, _ = quat_to_euler(sample.q, seq, degrees=True)
        margin = math.degrees(float(gimbal_margin(sample.q, seq)))
        locked = margin < self.lock_band_deg
        labels = "  ".join(f"{axis} {a:+8.2f}" for axis, a in zip(seq, angles, strict=True))
        short = " ".join(f"{a:+7.2f}" for a in angles)
        out.append(
            _fit(
                room,
                f"euler   {seq} deg  {labels}   margin {margin:5.1f} deg"
                + ("  GIMBAL LOCK" if locked else ""),
                f"{seq} {short}  margin {margin:4.1f}" + ("  GIMBAL LOCK" if locked else ""),
                f"{seq} {short} m{margin:4.1f}" + (" LOCK" if locked else ""),
            )
        )
        if sample.euler is not None:
            device = [math.degrees(a) for a in sample.euler]
            out.append(
                _fit(
                    room,
                    f"device  {sample.euler_seq or '?'} deg  {_signed(device, '{:+8.2f}')}",
                    "device " + " ".join(f"{a:+7.2f}" for a in device),
                )
            )
        if self.stats is not None:
            s = self.stats()
            out.append(
                _fit(
                    room,
                    f"frames {s.frames}  checksum errors {s.checksum_errors}  resyncs {s.resyncs}"
                    f"  skipped {s.skipped_bytes} B  unknown {s.unknown_frames}"
                    f"  bad q {s.bad_quaternions}",
                    f"frames {s.frames}  crc err {s.checksum_errors}  resync {s.resyncs}"
                    f"  skip {s.skipped_bytes} B  unk {s.unknown_frames}"
                    f"  bad q {s.bad_quaternions}",
                    f"frames {s.frames}  crc err {s.checksum_errors}  skip {s.skipped_bytes} B",
                )
            )
        return out

    def render(self) -> None:
        self._dirty = False
        lines = self.lines(self.width if self.ansi else None)
        if self.ansi:
            head = _UP.format(self._drawn) if self._drawn else ""
            body = "".join(f"{_CLEAR}{line}\n" for line in lines)
            # a shorter block than last time: clear the leftover lines
            tail = "".join(f"{_CLEAR}\n" for _ in range(self._drawn - len(lines)))
            self.stream.write(head + body + tail)
            self._drawn = max(len(lines), self._drawn)
        else:
            self.stream.write(" | ".join(line.strip() for line in lines[1 if self.title else 0 :]))
            self.stream.write("\n")
        self.stream.flush()

    def close(self) -> None:
        if self._dirty:
            self.render()
