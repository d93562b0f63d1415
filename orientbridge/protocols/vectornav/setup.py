"""Setting a VectorNav VN-100/200/300 up: its asynchronous ASCII output (register 6, ADOR: which
sentence) and rate (register 7, ADOF), the serial baud rate (register 5), ``$VNWNV`` for
``--save`` (VN-100 User Manual UM001 §5.1-5.2, VN-200 User Manual UM004 §4.4-4.5 and
§5.6-5.7; sources in ``firmware_protocols/vectornav/SPEC.md``).

The unit answers every command: a write with its echo, a read with the register's values, a
failure with ``$VNERR,<code>``. The set-up pauses the asynchronous output first (``$VNASY,0``, so
the answers are not buried in it), writes, checks each echo, and always resumes it
(``$VNASY,1``), also after an error. Nothing is stored without ``$VNWNV``, which only
``--save`` sends. ASCII output is one sentence: a quaternion (``$VNQTN``, or ``$VNQMR`` with
mag, accel and gyro) or Euler angles (``$VNYPR``, or ``$VNYMR``); temperature and time stamps
are in the binary outputs only, which this set-up does not write.
"""

from __future__ import annotations

import re

from orientbridge.protocols.setups import (
    BadRequest,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    SetupReport,
    SetupRequest,
    nearest,
)
from orientbridge.protocols.vectornav.parser import encode_ascii
from orientbridge.protocols.vectornav.sim import BAUDS, OUTPUT_RATES

__all__ = ["ERRORS", "VectorNavSetup", "async_output_for"]

#: $VNERR codes (VN-200 User Manual UM004 §4.5)
ERRORS = {
    1: "hard fault",
    2: "serial buffer overflow",
    3: "invalid checksum",
    4: "invalid command",
    5: "not enough parameters",
    6: "too many parameters",
    7: "invalid parameter",
    8: "invalid register",
    9: "unauthorized access",
    10: "watchdog reset",
    11: "output buffer overflow",
    12: "insufficient baud rate",
}
#: ADOR -> the outputs its sentence carries (VN-100 §5.2.7: VNYPR 1, VNQTN 2, VNQMR 8, VNYMR 14)
_ADOR_OUTPUTS = {
    1: ("euler",),
    2: ("quaternion",),
    8: ("quaternion", "accel", "gyro", "mag"),
    14: ("euler", "accel", "gyro", "mag"),
}
_SENTENCE = re.compile(rb"\$(VN[A-Z]{3}),?([^*\r\n]*)\*[0-9A-Fa-fX]{2,4}\r?\n")


def async_output_for(outputs: tuple[str, ...]) -> int:
    """The ADOR whose sentence carries ``outputs`` (`BadRequest` when no one sentence does)."""
    if "quaternion" in outputs and "euler" in outputs:
        raise BadRequest(
            "vectornav's ASCII output is one sentence: a quaternion ($VNQTN, $VNQMR) or Euler "
            "angles ($VNYPR, $VNYMR), not both; choose one"
        )
    imu = any(o in outputs for o in ("accel", "gyro", "mag"))
    if "quaternion" in outputs:
        return 8 if imu else 2
    return 14 if imu else 1


class VectorNavSetup(DeviceSetup):
    """The VN-100/200/300 set-up conversation (see the module docstring)."""

    protocol = "vectornav"
    outputs = ("quaternion", "euler", "accel", "gyro", "mag")
    bauds = BAUDS
    can_save = True
    rates_text = ", ".join(f"{r} Hz" for r in OUTPUT_RATES)
    # VectorNav's library waits 500 ms for an answer and sends the command again every 200 ms
    timeout = 0.25
    retries = 2

    def __init__(self, link) -> None:
        super().__init__(link)
        self._paused = False
        self._pause_sent = False  # $VNASY,0 went out (answered or not)

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return float(nearest(hz, OUTPUT_RATES))

    @classmethod
    def check(cls, request: SetupRequest) -> None:
        if request.outputs is not None:
            async_output_for(request.outputs)

    # -- commands ---------------------------------------------------------------------------
    def command(self, body: str, what: str, *, timeout: float | None = None) -> list[str]:
        """Send ``$<body>*XX`` and return the answer's fields (after the command word and,
        for register commands, the register id); ``$VNERR`` becomes `DeviceRefused`."""
        words = body.split(",")
        head = words[0]
        reg = words[1] if head in ("VNRRG", "VNWRG") else None

        def answer(buf: bytearray):
            for match in _SENTENCE.finditer(buf):
                word, fields = match.group(1).decode(), match.group(2).decode(errors="replace")
                values = fields.split(",") if fields else []
                if word == "VNERR":
                    code = int(values[0]) if values and values[0].isdigit() else 0
                    meaning = ERRORS.get(code, "unknown error")
                    raise DeviceRefused(f"vectornav answered error {code} ({meaning}) to {what}")
                if word != head:
                    continue  # an asynchronous output line between the answers
                if reg is not None:
                    if not values or not values[0].isdigit() or int(values[0]) != int(reg):
                        continue
                    return values[1:]
                return values
            return None

        return self.request(encode_ascii(head, words[1:]), answer, what, timeout=timeout)

    def write_register(self, reg: int, value: int, what: str) -> None:
        echo = self.command(f"VNWRG,{reg:02d},{value}", what)
        if not echo or not echo[0].isdigit() or int(echo[0]) != value:
            raise DeviceRefused(f"vectornav echoed {echo} to {what} (wrote {value})")

    def read_register(self, reg: int, what: str) -> list[str]:
        return self.command(f"VNRRG,{reg:02d}", what)

    def _pause(self) -> None:
        self._pause_sent = True
        self.command("VNASY,0", "$VNASY,0 (pause the asynchronous output)")
        self._paused = True

    # -- the hooks --------------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        self._pause()
        if request.outputs is not None:
            ador = async_output_for(request.outputs)
            self.write_register(6, ador, f"the output type (ADOR {ador})")
        else:
            ador = int(self.read_register(6, "the output type (ADOR)")[0])
        if request.rate is not None:
            hz = int(request.rate)
            self.write_register(7, hz, f"the output rate (ADOF {hz} Hz)")
        else:
            hz = int(float(self.read_register(7, "the output rate (ADOF)")[0]))
        report.rate = float(hz) if ador else None
        report.outputs = _ADOR_OUTPUTS.get(ador, ())
        if request.baud is not None:
            self._move_baud(request.baud)
            report.baud = request.baud
        if request.save:
            # writing the settings takes ~500 ms; the answer comes after it
            self.command("VNWNV", "$VNWNV (write settings)", timeout=1.5)
            report.saved = True

    def _move_baud(self, baud: int) -> None:
        def heard() -> bool:
            try:
                self.link.request(
                    encode_ascii("VNRRG", ["05"]), _any_sentence, "a read of register 5", retries=1
                )
            except Exception:
                return False
            return True

        def revert(old: int) -> None:
            self.link.send(encode_ascii("VNWRG", ["05", str(old)]))
            self.link.watch(0.05)

        self.switch_baud(
            baud, lambda: self.write_register(5, baud, f"the baud rate ({baud})"), heard, revert
        )

    def query(self) -> DeviceConfig:
        if not self._paused:
            self._pause()
        model = self.read_register(1, "the model number (register 1)")
        firmware = self.read_register(4, "the firmware version (register 4)")
        baud = self.read_register(5, "the baud rate (register 5)")
        ador = int(self.read_register(6, "the output type (register 6)")[0])
        hz = float(self.read_register(7, "the output rate (register 7)")[0])
        names = {0: "off", 1: "$VNYPR", 2: "$VNQTN", 8: "$VNQMR", 14: "$VNYMR"}
        return DeviceConfig(
            rate=hz if ador else None,
            outputs=_ADOR_OUTPUTS.get(ador, ()),
            baud=int(baud[0]) if baud and baud[0].isdigit() else None,
            model=model[0] if model else None,
            firmware=firmware[0] if firmware else None,
            details={"async output": names.get(ador, f"ADOR {ador}")},
        )

    def finish(self) -> None:
        if self._paused:
            self._paused = False
            self.command("VNASY,1", "$VNASY,1 (resume the asynchronous output)")
        elif self._pause_sent:  # unanswered (Ctrl-C, no echo): it may have paused all the same
            self.link.send(encode_ascii("VNASY", ["1"]))


def _any_sentence(buf: bytearray):
    return True if _SENTENCE.search(buf) else None
