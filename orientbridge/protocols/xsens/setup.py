"""Setting an Xsens MTi up: GoToConfig, SetOutputConfiguration, GoToMeasurement, with the acks
and Error messages checked (MT Low-Level Communication Protocol; MTi User Manual §5.3; sources
in ``firmware_protocols/xsens/SPEC.md``, "Set-up").

The conversation: GoToConfig (the stream stops), SetOptionFlags, ReqOutputConfiguration (to
keep the item precisions and coordinate frame the user chose), SetOutputConfiguration (answered
with the list of values the device really uses: a frequency it cannot do comes back changed,
and the set-up says so), then GoToMeasurement. GoToMeasurement is sent whatever happens in
between, an error or Ctrl-C included: an MTi left in Config streams nothing until power-cycled.

Non-volatile memory: an MTi stores every Set* message's setting as it takes it. Without
``--save`` the set-up first sets the option flag DisableAutoStore, so the output configuration
lives in RAM only and is gone at power-off; the flag itself is a stored setting, the one write
to the device's memory a set-up without ``--save`` makes (the first time only; the message
says so). ``--save`` clears the flag before the Set* messages, so they are stored. A new baud
rate takes effect only through a Reset, which reloads the stored settings, so ``--baud`` needs
``--save``.
"""

from __future__ import annotations

import struct

from orientbridge.protocols.setups import (
    OUTPUTS,
    BadRequest,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    NoAnswer,
    SetupReport,
    SetupRequest,
    format_rate,
    nearest,
)
from orientbridge.protocols.xsens.messages import (
    BAUD_CODES,
    BAUD_OF_CODE,
    DISABLE_AUTO_STORE,
    ERROR,
    ERROR_CODES,
    EVERY_PACKET,
    GO_TO_CONFIG,
    GO_TO_MEASUREMENT,
    REQ_DID,
    REQ_FW_REV,
    REQ_PRODUCT_CODE,
    RESET,
    SET_BAUDRATE,
    SET_OPTION_FLAGS,
    SET_OUTPUT_CONFIGURATION,
    decode_output_configuration,
    encode_output_configuration,
    option_flags,
    split_frames,
)
from orientbridge.protocols.xsens.wire import (
    ACCELERATION,
    EULER_ANGLES,
    MAGNETIC_FIELD,
    PACKET_COUNTER,
    QUATERNION,
    RATE_OF_TURN,
    ROTATION_MATRIX,
    SAMPLE_TIME_FINE,
    STATUS_WORD,
    TEMPERATURE,
    xbus_frame,
)

__all__ = ["RATES", "XsensSetup", "output_items"]

#: Output frequencies of the MTi-600 series (divisors of its 400 Hz; the MTi-1 series stops at
#: 100 Hz: 1, 2, 4, 5, 10, 20, 25, 50, 100), per the vendor ROS driver's parameter notes
RATES = (1, 2, 4, 5, 8, 10, 16, 20, 25, 40, 50, 80, 100, 200, 400)
#: the item type (DataID without its precision and frame bits) of each output
OUTPUT_TYPES = {
    "quaternion": QUATERNION,
    "euler": EULER_ANGLES,
    "accel": ACCELERATION,
    "gyro": RATE_OF_TURN,
    "mag": MAGNETIC_FIELD,
    "temp": TEMPERATURE,
}
_TIME = (PACKET_COUNTER, SAMPLE_TIME_FINE)
_ORIENTATION = (QUATERNION, ROTATION_MATRIX, EULER_ANGLES)
_NAMES = {
    GO_TO_CONFIG: "GoToConfig",
    GO_TO_MEASUREMENT: "GoToMeasurement",
    SET_OPTION_FLAGS: "SetOptionFlags",
    SET_OUTPUT_CONFIGURATION: "SetOutputConfiguration",
    SET_BAUDRATE: "SetBaudrate",
    RESET: "Reset",
    REQ_DID: "ReqDID",
    REQ_FW_REV: "ReqFWRev",
    REQ_PRODUCT_CODE: "ReqProductCode",
}


def output_items(
    outputs: tuple[str, ...], rate: int, current: list[tuple[int, int]]
) -> list[tuple[int, int]]:
    """The SetOutputConfiguration list for ``outputs`` at ``rate``: packet counter and
    SampleTimeFine (``time``) and the status word with every packet, the others at ``rate``;
    each item keeps the precision and frame bits it has in ``current``, a new orientation item
    takes the frame of the current orientation output."""
    nibble = {data_id & 0xFFF0: data_id & 0x000F for data_id, _ in current}
    frame = next(
        (data_id & 0x000C for data_id, _ in current if data_id & 0xFFF0 in _ORIENTATION), 0
    )
    items = []
    if "time" in outputs:
        items += [(data_id, EVERY_PACKET) for data_id in _TIME]
    for name in OUTPUTS:
        kind = OUTPUT_TYPES.get(name)
        if kind is None or name not in outputs:
            continue
        bits = nibble.get(kind, frame if kind in _ORIENTATION else 0)
        items.append((kind | bits, rate))
    items.append((STATUS_WORD | nibble.get(STATUS_WORD, 0), EVERY_PACKET))
    return items


def _outputs_of(items: list[tuple[int, int]]) -> tuple[str, ...]:
    kinds = {data_id & 0xFFF0 for data_id, _ in items}
    names = {name for name, kind in OUTPUT_TYPES.items() if kind in kinds}
    if ROTATION_MATRIX in kinds:
        names.add("quaternion")  # the parser takes q from the matrix
    if kinds & set(_TIME):
        names.add("time")
    return tuple(o for o in OUTPUTS if o in names)


def _orientation_rate(items: list[tuple[int, int]]) -> int | None:
    rates = [f for data_id, f in items if data_id & 0xFFF0 in _ORIENTATION and f != EVERY_PACKET]
    return max(rates) if rates else None


class XsensSetup(DeviceSetup):
    """The MTi's set-up conversation (see the module docstring)."""

    protocol = "xsens"
    outputs = OUTPUTS
    bauds = tuple(sorted(BAUD_CODES))
    can_save = True
    rates_text = ", ".join(map(str, RATES)) + " Hz (MTi-600 series; MTi-1 series up to 100)"
    # the Xsens SDK waits 200 ms for GoToConfig's ack (1500 ms just after power-up)
    timeout = 0.2
    retries = 4

    def __init__(self, link) -> None:
        super().__init__(link)
        self.in_config = False  # GoToConfig acknowledged, GoToMeasurement not yet
        self.asked_config = False  # GoToConfig sent (its ack may have been lost)

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return float(nearest(hz, RATES))

    @classmethod
    def check(cls, request: SetupRequest) -> None:
        if request.baud is not None and not request.save:
            raise BadRequest(
                "xsens takes a new baud rate only through a reset, which reloads the stored "
                "settings: add --save to store the new baud rate (and the rest) in the device"
            )

    # -- messages -----------------------------------------------------------------------------
    def message(self, mid: int, data: bytes = b"", **kwargs) -> bytes:
        """Send message ``mid`` and return its ack's data; an Error becomes `DeviceRefused`."""
        name = _NAMES.get(mid, f"message {mid:#04x}")

        def reply(buf):
            for frame in split_frames(buf):
                if frame.mid == mid + 1:
                    return frame.data
                if frame.mid == ERROR and frame.data:
                    code = frame.data[0]
                    meaning = ERROR_CODES.get(code, "an error code the documents do not list")
                    raise DeviceRefused(f"xsens answered {name} with Error {code} ({meaning})")
            return None

        return self.request(xbus_frame(mid, data), reply, name, **kwargs)

    def go_to_config(self, **kwargs) -> None:
        self.asked_config = True
        self.message(GO_TO_CONFIG, **kwargs)
        self.in_config = True

    # -- the hooks ------------------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        self.go_to_config()
        try:
            if request.save:
                self.message(SET_OPTION_FLAGS, option_flags(clear_flags=DISABLE_AUTO_STORE))
            else:
                self.message(SET_OPTION_FLAGS, option_flags(set_flags=DISABLE_AUTO_STORE))
        except DeviceRefused as exc:
            if not request.save:  # with --save: a unit without the flag stores anyway
                raise DeviceRefused(
                    f"{exc}: this MTi cannot be kept from storing what it is sent, so nothing "
                    "was sent; add --save to store the new settings in it"
                ) from None
        if not request.save:
            report.notes.append(
                "xsens: option flag DisableAutoStore set (a setting the device keeps) so that "
                "this set-up is not stored; --save clears it and stores"
            )
        if request.baud is not None:
            self._move_baud(request.baud)
            report.baud = request.baud
        if request.rate is not None or request.outputs is not None or request.save:
            current = self._output_configuration()
            rate = request.rate if request.rate is not None else _orientation_rate(current)
            outputs = request.outputs if request.outputs is not None else _outputs_of(current)
            if rate is None:
                raise BadRequest("xsens sends no orientation now: give --rate as well")
            if request.rate is None and request.outputs is None:
                items = current  # --save alone: the present configuration, stored
            elif request.outputs is None:
                items = [(d, f if f == EVERY_PACKET else int(rate)) for d, f in current]
            else:
                items = output_items(outputs, int(rate), current)
            used = self._set_output_configuration(items)
            report.rate = float(_orientation_rate(used) or 0) or None
            report.outputs = _outputs_of(used)
            if request.rate is not None and report.rate != request.rate:
                report.notes.append(
                    f"xsens uses {format_rate(report.rate)}, not the {format_rate(request.rate)} "
                    "asked: the nearest its series can do"
                )
        report.saved = request.save

    def _output_configuration(self) -> list[tuple[int, int]]:
        items = decode_output_configuration(self.message(SET_OUTPUT_CONFIGURATION))
        if items is None:
            raise DeviceRefused("xsens sent a malformed OutputConfiguration")
        return items

    def _set_output_configuration(self, items) -> list[tuple[int, int]]:
        data = self.message(SET_OUTPUT_CONFIGURATION, encode_output_configuration(items))
        used = decode_output_configuration(data)
        if used is None:
            raise DeviceRefused("xsens acknowledged SetOutputConfiguration with a malformed list")
        return used

    def _move_baud(self, baud: int) -> None:
        """SetBaudrate (ack at the old rate), Reset: the MTi comes back at the new rate."""

        def command() -> None:
            self.message(SET_BAUDRATE, bytes([BAUD_CODES[baud]]))
            self.message(RESET)
            self.in_config = False

        def heard() -> bool:
            try:  # the unit reboots: the SDK allows 1.5 s for GoToConfig after power-up
                self.go_to_config(timeout=0.5, retries=3)
            except (NoAnswer, DeviceRefused):
                return False
            return True

        def revert(old: int) -> None:
            self.link.send(xbus_frame(GO_TO_CONFIG))
            self.link.send(xbus_frame(SET_BAUDRATE, bytes([BAUD_CODES[old]])))
            self.link.send(xbus_frame(RESET))
            self.link.watch(1.0)

        self.switch_baud(baud, command, heard, revert)

    def query(self) -> DeviceConfig:
        if not self.in_config:
            self.go_to_config()
        items = self._output_configuration()
        device_id = struct.unpack(">I", self.message(REQ_DID)[:4])[0]
        firmware = self.message(REQ_FW_REV)
        product = self.message(REQ_PRODUCT_CODE).rstrip(b"\x00 ").decode("ascii", "replace")
        baud_code = self.message(SET_BAUDRATE)
        listed = ", ".join(
            f"{data_id:#06x} at {'every packet' if f == EVERY_PACKET else format_rate(f)}"
            for data_id, f in items
        )
        return DeviceConfig(
            rate=_orientation_rate(items),
            outputs=_outputs_of(items),
            baud=BAUD_OF_CODE.get(baud_code[0]) if baud_code else None,
            model=product or None,
            firmware=".".join(str(b) for b in firmware[:3]) if len(firmware) >= 3 else None,
            details={"device id": f"{device_id:08X}", "output configuration": listed},
        )

    def finish(self) -> None:
        if not self.in_config and self.asked_config:
            # a GoToConfig went out unacknowledged: the unit may have taken it all the same
            self.link.send(xbus_frame(GO_TO_MEASUREMENT))
        if self.in_config:
            try:
                self.message(GO_TO_MEASUREMENT)
            except NoAnswer:
                raise NoAnswer(
                    "xsens did not acknowledge GoToMeasurement: it may still be in its Config "
                    "state and stream nothing; run the set-up again or power-cycle it"
                ) from None
            self.in_config = False
