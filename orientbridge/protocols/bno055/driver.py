"""The host side of a BNO055 in UART mode: `Bno055Driver` sets the chip up and polls its
orientation (the parser's ``driver_class``); every byte it writes goes through the parser too."""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from typing import ClassVar, NamedTuple

from orientbridge.protocols.bno055.parser import (
    CHIP_ID,
    FIELDS,
    FROM_CONFIG_S,
    FUSION_MODES,
    MODES,
    POWER_ON_S,
    READ,
    REG_CHIP_ID,
    REG_OPR_MODE,
    REG_PAGE_ID,
    REG_UNIT_SEL,
    STATUS,
    TO_CONFIG_S,
    WRITE_SUCCESS,
    Bno055Parser,
    read_request,
    write_request,
)
from orientbridge.protocols.drivers import DeviceNotResponding

__all__ = ["Bno055Driver"]


def _read_span(fields: tuple[str, ...]) -> tuple[int, int]:
    """The smallest register block covering the quaternion and ``fields``."""
    spans = [FIELDS["quaternion"]] + [FIELDS[f] for f in fields]
    start = min(s for s, _ in spans)
    end = max(s + n for s, n in spans)
    return start, end - start


class _Step(NamedTuple):
    request: bytes
    what: str
    wait_after_s: float = 0.0
    expect: bytes | None = None  # the data a read must return


class Bno055Driver:
    """Sets a BNO055 up over UART and polls its orientation (the parser's ``driver_class``).

    Never blocks: ``start()`` sends the first setup request and every ``poll(now_ns)`` moves on
    when the reply the streaming loop fed to the parser has come, so every byte both ways passes
    through the streaming code (and its recording). Setup: read CHIP_ID (0xA0; retried through
    the 650 ms power-on time), select register page 0, switch to CONFIG mode (wait 19 ms), read
    UNIT_SEL (so the parser scales correctly), switch to ``mode`` (default NDOF; wait 7 ms).
    Then one read at a time of the smallest block covering the quaternion and ``fields`` (any of
    accel, mag, gyro, euler, temp, calib) every 1 / ``rate_hz`` s. ``EE`` status replies (e.g.
    ``EE 07`` bus overrun) and replies missing after ``timeout_s`` are retried; ``max_retries``
    failures in a row raise `DeviceNotResponding`. Counters: ``status_counts`` (by name),
    ``timeouts``, ``retries``, ``polls``; ``ready`` once set up.
    """

    option_help: ClassVar[dict[str, str]] = {
        "rate_hz": "reads per second",
        "fields": "also read any of accel, mag, gyro, euler, temp, calib",
        "mode": "operating mode to switch to, e.g. NDOF, IMU",
        "timeout_s": "seconds to wait for a reply before retrying",
        "max_retries": "failures in a row before the device counts as not answering",
    }

    def __init__(
        self,
        port,
        parser: Bno055Parser,
        *,
        rate_hz: float = 100.0,
        fields: tuple[str, ...] | str = (),
        mode: str = "NDOF",
        timeout_s: float = 0.05,
        max_retries: int = 5,
        clock: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        if isinstance(fields, str):
            fields = tuple(f.strip() for f in fields.split(",") if f.strip())
        unknown = [f for f in fields if f not in FIELDS]
        if unknown:
            raise ValueError(f"unknown BNO055 fields {unknown}; choose from {', '.join(FIELDS)}")
        if mode.upper() not in FUSION_MODES:
            raise ValueError(
                f"mode {mode!r} gives no orientation; use one of {', '.join(sorted(FUSION_MODES))}"
            )
        if not 0 < rate_hz <= 200:
            raise ValueError(
                f"rate_hz must be in (0, 200] (the chip fuses at 100 Hz), not {rate_hz}"
            )
        self.port = port
        self.parser = parser
        self.mode = MODES[mode.upper()]
        self.period_ns = round(1e9 / rate_hz)
        self.span = _read_span(fields)
        self.timeout_ns = round(timeout_s * 1e9)
        self.max_retries = max_retries
        self._clock = clock
        self.status_counts: Counter = Counter()
        self.timeouts = 0
        self.retries = 0
        self.polls = 0
        self._steps = [
            _Step(read_request(REG_CHIP_ID, 1), "answer a chip-id read", 0.0, bytes((CHIP_ID,))),
            _Step(write_request(REG_PAGE_ID, b"\x00"), "select register page 0"),
            _Step(write_request(REG_OPR_MODE, b"\x00"), "enter CONFIG mode", TO_CONFIG_S),
            _Step(read_request(REG_UNIT_SEL, 1), "report its units"),
            _Step(write_request(REG_OPR_MODE, bytes((self.mode,))), "enter fusion", FROM_CONFIG_S),
        ]
        # Right after power-up the chip needs POWER_ON_S before it answers: allow for that.
        self._chip_patience = max(
            max_retries, math.ceil(POWER_ON_S * 1e9 / max(self.timeout_ns, 1))
        )
        self._step = 0
        self._failures = 0
        self._request: bytes | None = None
        self._sent_ns = 0
        self._replies_seen = 0
        self._not_before_ns = 0
        self._next_ns: int | None = None

    @property
    def ready(self) -> bool:
        """True once the chip is set up and being polled."""
        return self._step >= len(self._steps)

    @property
    def next_poll_ns(self) -> int | None:
        """When the next poll is due (the clock of `poll`), None before the first."""
        return self._next_ns

    def _send(self, request: bytes, now_ns: int) -> None:
        self.port.write(request)
        self.parser.feed_tx(request, now_ns)
        self._request = request
        self._sent_ns = now_ns
        self._replies_seen = self.parser.replies

    def start(self) -> None:
        """Begin the setup: send its first request (replies are handled by `poll`)."""
        self._step = 0
        self._failures = 0
        self._send(self._steps[0].request, self._clock())

    def poll(self, now_ns: int) -> None:
        if self._request is not None:
            self._check_reply(now_ns)
            return
        if now_ns < self._not_before_ns:
            return
        if not self.ready:
            self._send(self._steps[self._step].request, now_ns)
            return
        if self._next_ns is None or now_ns >= self._next_ns:
            self._next_ns = (self._next_ns or now_ns) + self.period_ns
            if self._next_ns < now_ns:  # fell behind: do not burst to catch up
                self._next_ns = now_ns + self.period_ns
            self.polls += 1
            self._send(read_request(*self.span), now_ns)

    def _check_reply(self, now_ns: int) -> None:
        parser = self.parser
        if parser.replies == self._replies_seen:
            if now_ns - self._sent_ns > self.timeout_ns:
                self.timeouts += 1
                parser.expire_request()
                self._fail(now_ns, "timeout")
            return
        reply = parser.last_reply
        is_read = self._request[1] == READ
        ok = reply.status is None if is_read else reply.status == WRITE_SUCCESS
        if not ok:
            name = STATUS.get(reply.status, "unexpected data")
            self.status_counts[name] += 1
            self._fail(now_ns, name)
            return
        self._request = None
        self._failures = 0
        if self.ready:
            return
        step = self._steps[self._step]
        if step.expect is not None and reply.data != step.expect:
            raise DeviceNotResponding(
                f"the device answered chip id {reply.data.hex() or 'nothing'}, not a0: not a BNO055"
            )
        self._not_before_ns = now_ns + round(step.wait_after_s * 1e9)
        self._step += 1

    def _fail(self, now_ns: int, reason: str) -> None:
        self._failures += 1
        limit = self._chip_patience if self._step == 0 else self.max_retries
        if self._failures > limit:
            request, self._request = self._request, None
            what = self._steps[self._step].what if not self.ready else "answer its reads"
            raise DeviceNotResponding(
                f"BNO055 did not {what} after {self._failures} tries (last: {reason};"
                f" statuses: {dict(self.status_counts) or 'none'}, timeouts: {self.timeouts},"
                f" request {request.hex(' ')}); check that PS1 is high (UART mode), the wiring"
                " and 115200 baud"
            )
        self.retries += 1
        self._send(self._request, now_ns)
