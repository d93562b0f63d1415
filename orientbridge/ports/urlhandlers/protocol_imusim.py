"""``imusim://`` is a simulated IMU: a protocol's bytes along a known motion, as a serial port.

URL grammar::

    imusim://PROTOCOL[?rate=100][&motion=spin_z][&period=S][&amplitude=DEG][&seed=0]
                     [&noise=DEG][&garbage=P][&speed=1.0|max][&duration=S][&eof=idle|gone]

- ``PROTOCOL``: a registered protocol whose parser class has a simulated device
  (``simulator``) or at least an ``encode_sample`` function.
- ``rate``: samples per second of simulated time (default 100; a device with a documented
  factory rate, e.g. a WitMotion's 10 Hz, streams at that when the URL does not say);
  ``motion``: one of `orientbridge.imusim.motions` (still, spin_z, nod, sweep, figure8,
  zenith-pass, tumble, boat), with optional ``period`` (s), ``amplitude`` (degrees) and ``seed``.
- ``noise``: orientation noise, degrees (1 sigma); ``garbage``: probability of random bytes
  before a frame.
- ``speed``: real-time factor (default 1: paced like the device), ``max``: as fast as read.
- ``duration``: stop after S seconds of simulated time; then ``eof=idle`` (reads time out) or
  ``eof=gone`` (reads raise ``SerialException``, as an unplugged adapter).

The port hosts the protocol's simulated device (its parser class's ``simulator``, a
`orientbridge.protocols.simulated.SimulatedDevice`): the device streams what the real one
streams and answers what the host writes, as the real one does (acks, replies, errors, silence);
a protocol without one streams its ``encode_sample`` frames at ``rate`` and ignores host bytes.
A device may take URL options of its own (listed when an unknown option is refused). At
``speed=max`` the device's time runs ahead with the bytes read (a reply comes after what is
already queued); once a device has moved to a baud rate (``device.baud``), a host port at
another rate hears noise and is not heard. ``read_chunk()`` returns each output with its
simulated time (ns), ``sim.samples`` gives the true samples for comparison.

A polled device (``imusim://bno055``, `orientbridge.protocols.bno055.sim`) sends nothing
unasked: it answers each request the host writes (its driver sets the rate); ``rate`` and
``garbage`` do not apply, ``duration`` ends the session.
"""

from __future__ import annotations

import math

from serial.serialutil import SerialException

from orientbridge.imusim.device import SimulatedImu
from orientbridge.ports.virtual import (
    TimedVirtualPort,
    option_choice,
    option_float,
    option_speed,
    refuse_unknown,
    split_url,
)
from orientbridge.protocols.simulated import device_for

GRAMMAR = (
    "imusim://PROTOCOL?rate=100&motion=spin_z&period=S&amplitude=DEG&seed=0&noise=DEG"
    "&garbage=P&speed=1|max&duration=S&eof=idle|gone"
)
#: Seconds between polls of a reader waiting on a device with nothing planned (a reply to a
#: write from another thread shows up within this).
_IDLE_POLL_S = 0.002


#: The fastest simulated IMU: real ones top out at a few kHz (Xsens MTi 2 kHz, VN-100 800 Hz).
MAX_RATE_HZ = 10_000.0


class Serial(TimedVirtualPort):
    """A port that emits a simulated IMU's frames in (scaled) real time."""

    def _configure(self, url: str) -> None:
        protocol, options = split_url(url, "imusim", GRAMMAR)
        protocol = protocol.strip("/")
        rate_given = "rate" in options  # else a device may stream at its factory rate
        rate = option_float(options, "rate", 100.0, maximum=MAX_RATE_HZ)
        motion = options.pop("motion", "spin_z")
        period = option_float(options, "period", None)
        amplitude = option_float(options, "amplitude", None, minimum=-1e9)
        noise = option_float(options, "noise", 0.0, inclusive=True)
        garbage = option_float(options, "garbage", 0.0, inclusive=True)
        try:
            seed = int(options.pop("seed", "0"))
        except ValueError:
            raise SerialException("option seed: use an integer, e.g. seed=1") from None
        self.speed = option_speed(options)
        self.duration = option_float(options, "duration", None)
        self._eof_gone = option_choice(options, "eof", ("idle", "gone")) == "gone"
        if not protocol:
            raise SerialException(f"imusim:// needs a protocol: {GRAMMAR}")
        try:
            self.sim = SimulatedImu(
                protocol, rate, motion, seed, period, amplitude, noise_deg=noise, garbage=garbage
            )
            self.device = device_for(
                self.sim.parser_class,
                self.sim.samples_at,
                rate=rate,
                rate_given=rate_given,
                options=options,
                garbage=garbage,
                seed=seed,
            )
        except ValueError as exc:
            raise SerialException(f"imusim: {exc}") from None
        extra = getattr(self.device, "url_options", {})
        refuse_unknown(options, GRAMMAR + "".join(f"&{key}=..." for key in extra))
        self._start: float | None = None
        self._cursor = 0.0  # simulated time of the last output released
        self._noise = None  # a generator of the noise a mismatched baud rate makes

    def motion_time(self, t: float) -> float | None:
        """Seconds of simulated time (the motion's ``t``) at host time ``t`` (`time.monotonic`
        seconds), None before the port first produced a sample: ``sim.motion.q`` of it is the
        device's true orientation then (for measuring against the truth). Real-time speeds
        only (``speed=max`` has no such mapping: None)."""
        if self._start is None or not math.isfinite(self.speed):
            return None
        return (t - self._start) * self.speed

    def _sim_time(self, now: float) -> float:
        """Simulated seconds at monotonic ``now``; at speed=max the time of the last output
        (or the real time since opening, when that is later: a silent device still ages)."""
        if self._start is None:
            self._start = now
        elapsed = now - self._start
        if math.isfinite(self.speed):
            return elapsed * self.speed
        return max(self._cursor, elapsed)

    def _mismatched(self, t: float) -> bool:
        baud = self.device.baud_at(t)
        return baud is not None and self._baudrate != baud

    def _heard(self, data: bytes, t: float) -> bytes:
        """What the host hears of ``data`` sent at ``t``: noise when its baud rate is not the
        device's."""
        if not self._mismatched(t):
            return data
        if self._noise is None:
            import numpy as np

            self._noise = np.random.default_rng(len(data))
        return self._noise.integers(0, 256, size=len(data), dtype="u1").tobytes()

    def _on_write(self, data: bytes, now: float) -> None:
        if self._finished:
            return
        if math.isfinite(self.speed):
            self._pump(now)  # what was due before the write goes out first
        t = self._sim_time(now)
        if not self._mismatched(t):  # else the device hears framing errors and drops them
            self.device.write(data, t)

    def _pump(self, now: float) -> None:
        device = self.device
        t = self._sim_time(now) if math.isfinite(self.speed) else math.inf
        end = math.inf if self.duration is None else self.duration + 1e-9
        ahead = device.max_ahead if not math.isfinite(self.speed) else None
        while self._room() and (ahead is None or len(self._chunks) < ahead):
            due = device.next_time()
            if due is None or due > t or due > end:
                break
            at, data = device.pop()
            self._cursor = max(self._cursor, at)
            self._release(round(at * 1e9), self._heard(data, at))
        if self.duration is not None:
            # over once nothing more falls in the duration: at speed=max as soon as the next
            # output is later (a silent device waits out the duration, for a host's write)
            due = device.next_time()
            over = due is None or due > end
            if over and ((due is not None and t == math.inf) or self._sim_time(now) >= end):
                self._finished = True

    def _wait_hint(self, now: float) -> float:
        due = self.device.next_time()
        if due is None or self._start is None:
            return _IDLE_POLL_S
        if not math.isfinite(self.speed):
            return 0.0
        return max(0.0, due / self.speed + self._start - now)
