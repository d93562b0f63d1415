"""The host side of a BNO08x over UART-SHTP: the Set Feature commands that make the sensor hub
send its reports, and `Bno08xShtpDriver`, which sends them (the parser's ``driver_class``)."""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from typing import ClassVar

from orientbridge.protocols.bno08x.shtp import (
    CH_CONTROL,
    REPORT_IDS,
    REPORT_SET_FEATURE,
    Bno08xShtpParser,
    shtp_packet,
    uart_frame,
)
from orientbridge.protocols.drivers import DeviceNotResponding

__all__ = ["Bno08xShtpDriver", "set_feature_command"]


def set_feature_command(
    report_id: int,
    interval_us: int,
    *,
    batch_us: int = 0,
    flags: int = 0,
    sensitivity: int = 0,
    sensor_specific: int = 0,
) -> bytes:
    """Cargo of a Set Feature command (channel 2) enabling ``report_id`` every ``interval_us``."""
    return struct.pack(
        "<BBBHIII",
        REPORT_SET_FEATURE,
        report_id,
        flags,
        sensitivity,
        interval_us,
        batch_us,
        sensor_specific,
    )


def _report_id(report: int | str) -> int:
    if isinstance(report, int):
        return report
    try:
        return REPORT_IDS[report.replace("-", "_").lower()]
    except KeyError:
        raise ValueError(
            f"unknown BNO08x report {report!r}; use one of: {', '.join(sorted(REPORT_IDS))}"
        ) from None


class Bno08xShtpDriver:
    """Enables reports on a BNO08x over UART-SHTP with Set Feature, and re-enables after resets.

    ``report`` (name or id, default the rotation vector 0x05) is enabled every
    1 / ``rate_hz`` seconds (or every ``interval_us`` microseconds); ``imu=True`` also enables
    accelerometer, gyroscope and magnetometer at that rate. ``poll(now_ns)`` re-sends the
    commands when the hub reports a reset (it forgets its features) or when no sample has come
    for ``timeout_s``; after ``max_retries`` silent timeouts in a row it raises
    `DeviceNotResponding`; ``close()`` disables the reports again. Host-to-sensor bytes are
    spaced ``byte_gap_s`` apart, as the BNO08x UART requires (>= 100 us).
    """

    option_help: ClassVar[dict[str, str]] = {
        "report": "report to enable, by name or id (default rotation_vector)",
        "rate_hz": "reports per second",
        "interval_us": "report interval in microseconds (instead of rate_hz)",
        "imu": "also enable accelerometer, gyroscope and magnetometer",
        "timeout_s": "seconds without a sample before re-enabling",
        "max_retries": "silent timeouts in a row before the device counts as not answering",
        "byte_gap_s": "seconds between bytes sent (the BNO08x UART needs >= 100 us)",
    }

    def __init__(
        self,
        port,
        parser: Bno08xShtpParser,
        *,
        report: int | str = "rotation_vector",
        rate_hz: float = 100.0,
        interval_us: int | None = None,
        imu: bool = False,
        timeout_s: float = 1.0,
        max_retries: int = 3,
        byte_gap_s: float = 100e-6,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if interval_us is None:
            if not 0 < rate_hz <= 1000:
                raise ValueError(f"rate_hz must be in (0, 1000], not {rate_hz}")
            interval_us = round(1e6 / rate_hz)
        elif not 1000 <= interval_us <= 0xFFFFFFFF:
            raise ValueError(f"interval_us must be at least 1000 (1 kHz), not {interval_us}")
        self.port = port
        self.parser = parser
        self.reports = [_report_id(report)]
        if imu:
            self.reports += [0x01, 0x02, 0x03]
        self.interval_us = int(interval_us)
        self.timeout_ns = int(timeout_s * 1e9)
        self.max_retries = max_retries
        self.byte_gap_s = byte_gap_s
        self._sleep = sleep
        self._seq = [0] * 6
        self.commands_sent = 0
        self.reenables = 0
        self.retries = 0
        self._resets_seen = 0
        self._samples_seen = 0
        self._last_data_ns: int | None = None

    def _send(self, channel: int, cargo: bytes) -> None:
        frame = uart_frame(shtp_packet(channel, self._seq[channel], cargo))
        self._seq[channel] = (self._seq[channel] + 1) & 0xFF
        if self.byte_gap_s > 0:
            for b in frame:
                self.port.write(bytes((b,)))
                self._sleep(self.byte_gap_s)
        else:
            self.port.write(frame)
        self.commands_sent += 1

    def enable(self) -> None:
        """Send one Set Feature command per enabled report."""
        for rid in self.reports:
            self._send(CH_CONTROL, set_feature_command(rid, self.interval_us))

    def close(self) -> None:
        """Disable the reports again (interval 0), so the hub stops sending when we stop."""
        for rid in self.reports:
            self._send(CH_CONTROL, set_feature_command(rid, 0))

    def start(self) -> None:
        self._resets_seen = self.parser.resets
        self._samples_seen = self.parser.stats.samples
        self.enable()

    def poll(self, now_ns: int) -> None:
        parser = self.parser
        if self._last_data_ns is None:
            self._last_data_ns = now_ns
        if parser.resets != self._resets_seen:  # the hub rebooted and forgot its features
            self._resets_seen = parser.resets
            self.reenables += 1
            self._last_data_ns = now_ns
            self.enable()
        elif parser.stats.samples != self._samples_seen:
            self._samples_seen = parser.stats.samples
            self._last_data_ns = now_ns
            self.retries = 0
        elif now_ns - self._last_data_ns > self.timeout_ns:
            if self.retries >= self.max_retries:
                raise DeviceNotResponding(
                    f"BNO08x sent no report for {self.timeout_ns * (self.retries + 1) / 1e9:.1f} s"
                    f" after {self.retries} Set Feature retries; check wiring (PS0 low, PS1 high"
                    " for UART-SHTP) and the baud rate (3000000)"
                )
            self.retries += 1
            self._last_data_ns = now_ns
            self.enable()
