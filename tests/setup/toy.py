"""A toy device family for the tests of the set-up front: a simulated device that answers
one-line commands, and its `DeviceSetup`. Real families are tested in their own files.

Device commands (each ends in ``\\n``): ``C`` Config state (the stream stops) -> ``OK C``;
``M`` back to measuring -> ``OK M``; ``R <hz>`` (rates 10, 20, 50, 100, 200; in Config only)
-> ``OK R <hz>`` or ``ERR 7``; ``S`` store -> ``OK S`` (counted in ``nvm_writes``); ``Q`` ->
``CFG <hz> <baud>``; ``B <baud>`` -> ``OK B``, then the device moves there. URL options:
``silent=1`` answers nothing; ``baud=stay`` acks a baud change but stays; ``baud=lost`` moves
to 1200 instead.
"""

from dataclasses import dataclass
from typing import ClassVar

from orientbridge.protocols.setups import (
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    nearest,
)
from orientbridge.protocols.simulated import SimulatedDevice
from tests.io.iotest_protocol import IoTestParser, encode_test_frame

RATES = (10, 20, 50, 100, 200)
BAUDS = (9600, 115200, 230400)


class ToyDevice(SimulatedDevice):
    name = "io-setup"
    url_options: ClassVar[dict[str, str]] = {"silent": "answer nothing", "baud": "stay|lost"}
    #: the last device built (tests look at its state)
    last: ClassVar["ToyDevice | None"] = None

    def configure(self, options):
        self.silent = options.pop("silent", "0") == "1"
        self.baud_mode = options.pop("baud", "ok")
        self.nvm_writes = 0
        self.config_mode = False
        self.current_baud = 115200
        self._line = b""
        ToyDevice.last = self

    def power_on(self, now):
        self.set_stream("data", self.rate, now, encode_test_frame, first=now)

    def _reply(self, text, now):
        if not self.silent:
            self.send(text.encode() + b"\n", now + 0.002)

    def receive(self, data, now):
        self._line += data
        while b"\n" in self._line:
            line, self._line = self._line.split(b"\n", 1)
            word, _, arg = line.decode(errors="replace").partition(" ")
            if word == "C":
                self.config_mode = True
                self.set_stream("data", None, now)
                self._reply("OK C", now)
            elif word == "M":
                self.config_mode = False
                self.set_stream("data", self.rate, now + 0.002, encode_test_frame)
                self._reply("OK M", now)
            elif word == "R" and arg.isdigit() and int(arg) in RATES and self.config_mode:
                self.rate = float(arg)
                self._reply(f"OK R {arg}", now)
            elif word == "S":
                self.nvm_writes += 1
                self._reply("OK S", now)
            elif word == "Q":
                self._reply(f"CFG {self.rate:g} {self.current_baud}", now)
            elif word == "B" and arg.isdigit():
                self._reply("OK B", now)
                if self.baud_mode == "stay":
                    self.set_baud(self.current_baud, now + 0.003)
                else:
                    self.current_baud = int(arg) if self.baud_mode == "ok" else 1200
                    self.set_baud(self.current_baud, now + 0.003)
            else:
                self._reply("ERR 7", now)


def line_reply(prefix: bytes):
    """A finder of the line starting with ``prefix`` (or an ``ERR`` line)."""

    def find(buf):
        for start in (buf.find(prefix), buf.find(b"ERR ")):
            if start >= 0:
                end = buf.find(b"\n", start)
                if end > 0:
                    return bytes(buf[start:end]).decode()
        return None

    return find


class ToySetup(DeviceSetup):
    protocol = "io-setup"
    outputs = ("quaternion", "time")
    bauds = BAUDS
    can_save = True
    rates_text = ", ".join(map(str, RATES)) + " Hz"
    timeout = 0.1
    retries = 1

    def __init__(self, link):
        super().__init__(link)
        self.in_config = False

    @classmethod
    def nearest_rate(cls, hz):
        return float(nearest(hz, RATES))

    def command(self, text):
        answer = self.request(f"{text}\n".encode(), line_reply(f"OK {text[0]}".encode()), text)
        if answer.startswith("ERR"):
            raise DeviceRefused(f"io-setup refused {text!r}: {answer}")
        return answer

    def apply(self, request, report):
        if request.baud is not None:
            self.switch_baud(
                request.baud,
                lambda: self.command(f"B {request.baud}"),
                self._heard,
                lambda old: self.link.send(f"B {old}\n".encode()),
            )
            report.baud = request.baud
        self.command("C")
        self.in_config = True
        if request.rate is not None:
            self.command(f"R {request.rate:g}")
            report.rate = request.rate
        if request.outputs is not None:
            report.outputs = request.outputs
        if request.save:
            self.command("S")
            report.saved = True

    def _heard(self):
        try:
            self.request(b"Q\n", line_reply(b"CFG "), "Q", retries=0)
        except Exception:
            return False
        return True

    def query(self):
        answer = self.request(b"Q\n", line_reply(b"CFG "), "Q")
        _, rate, baud = answer.split()
        return DeviceConfig(rate=float(rate), outputs=("quaternion", "time"), baud=int(baud))

    def finish(self):
        if self.in_config:
            self.command("M")
            self.in_config = False


@dataclass
class ToyParser(IoTestParser):
    name = "io-setup"
    simulator = ToyDevice
    setup_class = ToySetup
