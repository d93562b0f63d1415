"""Setting a MicroStrain MIP unit up (3DM-GX5, CV5, CV7): Set to Idle, Get Data Base Rate,
Message Format for the estimation-filter set (and the sensor set for the magnetometer),
Datastream Control, UART Baudrate, Device Settings save for ``--save``, Resume (3DM-GX5-45 DCP
§2.1-2.2 and its 3DM command pages, the 3DM-CV7 online manual; sources in
``firmware_protocols/mip/SPEC.md``).

Every command is answered with an ACK/NACK field (0xF1: the command echoed and an error code);
the set-up checks each and turns a NACK into an error naming the code. The unit is idled first
(heavy streaming can make commands fail, says mip_sdk) and always resumed at the end, also after
an error or Ctrl-C. A rate is a decimation of the set's base rate (asked of the unit, never
assumed): the achieved rate is said when it differs. Nothing is stored without Device Settings
save, which only ``--save`` sends.
"""

from __future__ import annotations

import struct

from orientbridge.protocols.mip import commands as cmd
from orientbridge.protocols.mip.parser import FILTER_SET, SENSOR_SET
from orientbridge.protocols.setups import (
    BadRequest,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    SetupReport,
    SetupRequest,
)

__all__ = ["FILTER_FIELDS", "MipSetup"]

#: output -> (descriptor set, field) that carries it
FILTER_FIELDS = {
    "quaternion": (FILTER_SET, 0x03),
    "euler": (FILTER_SET, 0x05),
    "gyro": (FILTER_SET, 0x0E),
    "accel": (FILTER_SET, 0x1C),
    "time": (FILTER_SET, 0xD5),
    "mag": (SENSOR_SET, 0x06),
}
_NAMES = {(s, d): name for name, (s, d) in FILTER_FIELDS.items()}
_NAMES[(FILTER_SET, 0x11)] = "time"  # the GPS timestamp a factory format may hold
#: what the sensor set's fields carry, for reading a format back (a factory format, or one
#: written by another tool, may stream IMU data and the complementary filter's attitude there)
_NAMES.update(
    {
        (SENSOR_SET, 0x04): "accel",
        (SENSOR_SET, 0x05): "gyro",
        (SENSOR_SET, 0x0A): "quaternion",
        (SENSOR_SET, 0x0C): "euler",
        (SENSOR_SET, 0x12): "time",
        (SENSOR_SET, 0xD5): "time",
    }
)
#: the attitude fields of each set, the orientation rate's
_ATTITUDE = {FILTER_SET: (0x03, 0x05), SENSOR_SET: (0x0A, 0x0C)}


class _Nack(DeviceRefused):
    """A NACK field's refusal, with its error ``code``."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def _firmware(version: int) -> str:
    """MicroStrain's X.Y.ZZ notation of the u16 firmware version (1106 -> 1.1.06, mip_sdk)."""
    return f"{version // 1000}.{version // 100 % 10}.{version % 100:02d}"


class MipSetup(DeviceSetup):
    """The MIP set-up conversation (see the module docstring)."""

    protocol = "mip"
    outputs = ("quaternion", "euler", "accel", "gyro", "mag", "time")
    bauds = (9600, 19200, 115200, 230400, 460800, 921600)
    can_save = True
    timeout = 0.5  # mip_sdk's examples allow seconds for a base-set reply; Device Settings ~1 s
    retries = 2

    def __init__(self, link) -> None:
        super().__init__(link)
        self._idled = False
        self._idle_sent = False  # Set to Idle went out (acknowledged or not)
        self._legacy_streams = False  # a Generation 5 unit: streams by their legacy ids

    @classmethod
    def check(cls, request: SetupRequest) -> None:
        if request.outputs is not None and request.outputs == ("mag",):
            raise BadRequest("mip: --outputs needs the attitude as well (quaternion or euler)")

    # -- commands ---------------------------------------------------------------------------
    def send(self, which: tuple[int, int], data: bytes, what: str, *, timeout=None):
        """Send a command and return its reply packet once ACKed; a NACK -> `DeviceRefused`."""
        desc_set, desc = which

        def reply(buf: bytearray):
            for packet in cmd.split_packets(buf):
                if packet.desc_set != desc_set:
                    continue  # data packets still streaming
                code = packet.ack(desc)
                if code is None:
                    continue
                if code:
                    meaning = cmd.ACK_CODES.get(code, "unknown code")
                    raise _Nack(f"mip answered NACK {code} ({meaning}) to {what}", code)
                return packet
            return None

        return self.request(cmd.command(which, data), reply, what, timeout=timeout)

    def base_rate(self, desc_set: int) -> int:
        packet = self.send(cmd.BASE_RATE, bytes((desc_set,)), f"Get Data Base Rate {desc_set:#04x}")
        field = packet.field(0x8E)
        return struct.unpack(">BH", field)[1]

    def read_format(self, desc_set: int) -> list[tuple[int, int]]:
        packet = self.send(
            cmd.MESSAGE_FORMAT, bytes((cmd.READ, desc_set)), f"a read of format {desc_set:#04x}"
        )
        field = packet.field(0x8F) or b"\0\0"
        return [struct.unpack_from(">BH", field, 2 + 3 * k) for k in range(field[1])]

    def write_format(self, desc_set: int, fields: list[tuple[int, int]]) -> None:
        body = bytes((cmd.APPLY, desc_set, len(fields))) + b"".join(
            struct.pack(">BH", d, dec) for d, dec in fields
        )
        self.send(cmd.MESSAGE_FORMAT, body, f"Message Format {desc_set:#04x}")

    def _stream_on(self, desc_set: int) -> None:
        """Datastream Control on for ``desc_set``: newer units take the descriptor set, a
        Generation 5 unit only its legacy stream id (mip_sdk); an invalid-parameter NACK to the
        set is answered by trying the legacy id, which the rest of the set-up then uses."""
        what = f"Datastream Control {desc_set:#04x}"
        legacy = cmd.LEGACY_STREAM[desc_set]
        if not self._legacy_streams:
            try:
                self.send(cmd.DATASTREAM, bytes((cmd.APPLY, desc_set, 1)), what)
                return
            except _Nack as refused:
                if refused.code != 3:  # invalid parameter: the set is not a stream it knows
                    raise
            self._legacy_streams = True
        self.send(cmd.DATASTREAM, bytes((cmd.APPLY, legacy, 1)), f"{what} (legacy id {legacy})")

    def _idle(self) -> None:
        self._idle_sent = True
        self.send(cmd.SET_IDLE, b"", "Set to Idle")
        self._idled = True

    # -- the hooks --------------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        self._idle()
        if request.rate is not None or request.outputs is not None:
            base = self.base_rate(FILTER_SET)
            current = self.read_format(FILTER_SET)
            if request.rate is not None:
                decimation = max(1, min(0xFFFF, round(base / request.rate)))
            else:
                decimation = min((d for _, d in current), default=max(1, base // 100))
            untouched: set[str] = set()  # what the sensor set streams on as it was
            if request.outputs is not None:
                wanted = request.outputs
            else:
                wanted = tuple(
                    _NAMES[(FILTER_SET, d)] for d, _ in current if (FILTER_SET, d) in _NAMES
                )
                sensor = self.read_format(SENSOR_SET)
                untouched = {_NAMES[SENSOR_SET, d] for d, _ in sensor if (SENSOR_SET, d) in _NAMES}
            fields = [
                (desc, decimation)
                for name, (s, desc) in FILTER_FIELDS.items()
                if s == FILTER_SET and name in wanted
            ]
            self.write_format(FILTER_SET, fields)
            if "mag" in wanted:
                mag_decimation = max(1, round(self.base_rate(SENSOR_SET) * decimation / base))
                self.write_format(SENSOR_SET, [(0x06, mag_decimation)])
                self._stream_on(SENSOR_SET)
            elif request.outputs is not None:
                self.write_format(SENSOR_SET, [])  # nothing asked of the sensor set: it goes quiet
            self._stream_on(FILTER_SET)
            rate = base / decimation
            report.rate = rate
            report.outputs = tuple(o for o in self.outputs if o in wanted or o in untouched)
            if request.rate is not None and abs(rate - request.rate) > 1e-9 * request.rate:
                report.notes.append(
                    f"mip: {request.rate:g} Hz is not a whole decimation of the {base} Hz base "
                    f"rate; set {rate:.4g} Hz (decimation {decimation})"
                )
        if request.baud is not None:
            self._move_baud(request.baud)
            report.baud = request.baud
        if request.save:
            self.send(cmd.DEVICE_SETTINGS, bytes((cmd.SAVE,)), "Device Settings save", timeout=1.5)
            report.saved = True

    def _move_baud(self, baud: int) -> None:
        def heard() -> bool:
            self.link.watch(0.25)  # the unit switches within 250 ms of its ACK
            try:
                self.link.request(cmd.command(cmd.PING), _acked(cmd.PING), "a Ping", retries=1)
            except Exception:
                return False
            return True

        def revert(old: int) -> None:
            self.link.send(cmd.command(cmd.UART_BAUD, bytes((cmd.APPLY,)) + old.to_bytes(4, "big")))
            self.link.watch(0.3)

        self.switch_baud(
            baud,
            lambda: self.send(
                cmd.UART_BAUD,
                bytes((cmd.APPLY,)) + baud.to_bytes(4, "big"),
                f"UART Baudrate {baud}",
            ),
            heard,
            revert,
        )

    def query(self) -> DeviceConfig:
        info = self.send(cmd.DEVICE_INFO, b"", "Get Device Information").field(0x81) or b""
        strings = [
            info[2 + 16 * k : 18 + 16 * k].decode(errors="replace").strip() for k in range(5)
        ]
        base = self.base_rate(FILTER_SET)
        formats = {s: self.read_format(s) for s in (FILTER_SET, SENSOR_SET)}
        baud = self.send(cmd.UART_BAUD, bytes((cmd.READ,)), "a read of the UART baud rate")
        field = baud.field(0x87)
        names = {
            _NAMES[(s, d)] for s, fields in formats.items() for d, _ in fields if (s, d) in _NAMES
        }
        rate = None
        for desc_set in (FILTER_SET, SENSOR_SET):  # the estimation filter's attitude first
            attitude = [dec for d, dec in formats[desc_set] if d in _ATTITUDE[desc_set]]
            if attitude:
                set_base = base if desc_set == FILTER_SET else self.base_rate(desc_set)
                rate = set_base / min(attitude)
                break
        return DeviceConfig(
            rate=rate,
            outputs=tuple(o for o in self.outputs if o in names),
            baud=struct.unpack(">I", field)[0] if field and len(field) == 4 else None,
            model=strings[0] if strings else None,
            firmware=_firmware(struct.unpack_from(">H", info)[0]) if len(info) >= 2 else None,
            details={
                "filter base rate": f"{base} Hz",
                "model number": strings[1] if strings else "",
            },
        )

    def finish(self) -> None:
        if self._idled:
            self._idled = False
            self.send(cmd.RESUME, b"", "Resume")
        elif self._idle_sent:  # unacknowledged (Ctrl-C, no answer): it may have idled all the same
            self.link.send(cmd.command(cmd.RESUME))


def _acked(which: tuple[int, int]):
    def find(buf: bytearray):
        for packet in cmd.split_packets(buf):
            if packet.desc_set == which[0] and packet.ack(which[1]) == 0:
                return True
        return None

    return find
