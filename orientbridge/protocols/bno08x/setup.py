"""Setting a BNO08x up over UART-SHTP: Set Feature per report (CEVA BNO080 datasheet 1000-3927
Figures 1-33 to 1-35 and §5.2; SH-2 reference manual), read back with Get Feature Request.

The hub keeps nothing across a reset (``--save`` is refused) and its UART-SHTP link runs at
3 000 000 baud only. Each report has its own rate: ``--outputs quaternion`` is the rotation
vector (0x05), ``accel``, ``gyro``, ``mag`` the accelerometer (0x01), gyroscope (0x02) and
magnetometer (0x03) reports; every report carries its time stamp (``time``); the hub has no
Euler or temperature report (orientbridge gives Euler angles from the quaternion). The hub
answers Set Feature with a Get Feature Response holding the interval it uses, which may differ
from the one asked: the set-up reports that interval's rate. On the streaming commands,
``--setup rate=..,outputs=..`` becomes the driver's ``rate_hz`` and ``imu`` (the driver enables
the reports after each reset of the hub). Host bytes go out 100 us apart, as the datasheet asks
(§1.3.3.1).
"""

from __future__ import annotations

import time
from typing import Any

from orientbridge.protocols.bno08x.driver import set_feature_command
from orientbridge.protocols.bno08x.shtp import (
    CH_CONTROL,
    REPORT_PRODUCT_ID_REQUEST,
    shtp_packet,
    uart_frame,
)
from orientbridge.protocols.setups import (
    BadRequest,
    DeviceConfig,
    DeviceSetup,
    NoAnswer,
    SetupReport,
    SetupRequest,
)

__all__ = ["REPORTS", "Bno08xSetup"]

#: output -> the report that carries it
REPORTS = {"quaternion": 0x05, "accel": 0x01, "gyro": 0x02, "mag": 0x03}
#: the hub's fastest rotation vector (BNO080 datasheet p. 50: 400 Hz)
FASTEST_HZ = 400.0
REPORT_GET_FEATURE_REQUEST = 0xFE
#: seconds between host bytes (the datasheet asks for at least 100 us)
BYTE_GAP_S = 100e-6


class Bno08xSetup(DeviceSetup):
    """The BNO08x's set-up conversation over UART-SHTP (see the module docstring)."""

    protocol = "bno08x-shtp"
    outputs = ("quaternion", "accel", "gyro", "mag", "time")
    can_save = False
    save_note = "the BNO08x forgets its reports at every reset (the host enables them)"
    timeout = 0.3
    retries = 2
    rates_text = "up to 400 Hz (the rotation vector's fastest)"
    #: the front's stream watch counts one sample per device time, and a BNO08x report's time
    #: is relative to its arrival (the same for every report): this set-up watches itself
    streams = False

    def __init__(self, link) -> None:
        super().__init__(link)
        self._seq = 0

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return min(float(hz), FASTEST_HZ)

    @classmethod
    def check(cls, request: SetupRequest) -> None:
        if request.outputs is not None and "quaternion" not in request.outputs:
            raise BadRequest("bno08x-shtp gives its orientation as a quaternion: add quaternion")

    @classmethod
    def driver_options(cls, request: SetupRequest) -> dict[str, Any] | None:
        options: dict[str, Any] = {}
        if request.rate is not None:
            options["rate_hz"] = cls.nearest_rate(request.rate)
        if request.outputs is not None:
            options["imu"] = any(o in request.outputs for o in ("accel", "gyro", "mag"))
        return options

    # -- commands ---------------------------------------------------------------------------
    def _write(self, cargo: bytes) -> None:
        frame = uart_frame(shtp_packet(CH_CONTROL, self._seq, cargo))
        self._seq = (self._seq + 1) & 0xFF
        for b in frame:
            self.link.write(bytes((b,)))
            if not self.link.timed:
                time.sleep(BYTE_GAP_S)

    def _feature(self, cargo: bytes, rid: int, what: str) -> int:
        """Send ``cargo`` and return the interval (us) of the Get Feature Response for ``rid``."""
        features = self.link.parser.features
        for _ in range(1 + self.link.retries):
            features.pop(rid, None)
            self.link.discard()
            self._write(cargo)
            self.link.round_trips += 1
            hit = self.link.expect(lambda _buf: features.get(rid), self.link.timeout)
            if hit is not None:
                return hit
            if rid in features:
                return features[rid]  # interval 0: the report is off
        raise NoAnswer(
            f"no Get Feature Response to {what} after {1 + self.link.retries} tries; is the "
            "BNO08x strapped for UART-SHTP (PS0 low, PS1 high) and the port at 3000000 baud?"
        )

    def set_feature(self, rid: int, hz: float) -> int:
        interval = round(1e6 / hz) if hz else 0
        return self._feature(set_feature_command(rid, interval), rid, f"Set Feature {rid:#04x}")

    def get_feature(self, rid: int) -> int:
        cargo = bytes((REPORT_GET_FEATURE_REQUEST, rid))
        return self._feature(cargo, rid, f"Get Feature Request {rid:#04x}")

    # -- the hooks --------------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        if request.rate is None:
            interval = self.get_feature(REPORTS["quaternion"])
            hz = 1e6 / interval if interval else 100.0
        else:
            hz = request.rate
        wanted = request.outputs or ("quaternion",)
        used = {}
        for name, rid in REPORTS.items():
            if name in wanted:
                used[name] = self.set_feature(rid, hz)
            elif request.outputs is not None:
                self.set_feature(rid, 0)
        interval = used["quaternion"]
        report.rate = round(1e6 / interval, 6) if interval else None
        if report.rate is not None and abs(report.rate - hz) > 1e-6 * hz:
            report.notes.append(
                f"the hub chose {report.rate:g} Hz for the rotation vector (asked {hz:g} Hz)"
            )
        report.outputs = (*(n for n in self.outputs if used.get(n)), "time")
        if request.rate is not None and report.rate:
            self._confirm(report)

    def _confirm(self, report: SetupReport, count: int = 4) -> None:
        """Watch the rotation vector until ``count`` intervals run at the rate set: the first
        of those samples is the first at the new rate (``report.first_sample_s``)."""
        period = 1.0 / report.rate
        since = self.link.now()

        def at_rate(_buf):
            times = [t for t, _ in self.link.samples if t > since]
            for i in range(len(times) - count):
                gaps = [times[j + 1] - times[j] for j in range(i, i + count)]
                if abs(sum(gaps) / count - period) <= 0.1 * period:
                    return times[i], count / (times[i + count] - times[i])
            return None

        hit = self.link.expect(at_rate, max(1.0, (count + 3) * period) + self.link.timeout)
        if hit is None:
            report.notes.append(
                f"bno08x-shtp took {report.rate:g} Hz, but its reports were not seen at that rate"
            )
            return
        report.first_sample_s = hit[0] - report.started
        report.measured_rate = hit[1]

    def query(self) -> DeviceConfig:
        intervals = {name: self.get_feature(rid) for name, rid in REPORTS.items()}
        parser = self.link.parser
        self._write(bytes((REPORT_PRODUCT_ID_REQUEST, 0)))
        self.link.round_trips += 1
        product = self.link.expect(lambda _buf: parser.product_id, self.link.timeout)
        on = {name: 1e6 / us for name, us in intervals.items() if us}
        return DeviceConfig(
            rate=on.get("quaternion"),
            outputs=(*on, "time") if on else (),
            baud=3_000_000,
            model=f"BNO08x part {product['part_number']}" if product else None,
            firmware=product["version"] if product else None,
            details={f"{name} report": f"{hz:g} Hz" for name, hz in on.items()},
        )
