"""Setting a WitMotion up (WT901, JY901, HWT905, ...): unlock, RSW (which packets), RRATE (how
often), BAUD, save (WIT standard protocol; HWT905-TTL datasheet; sources in
``firmware_protocols/witmotion/SPEC.md``, "Set-up").

These units never answer a write. The set-up unlocks the registers (they lock again 10 s
later), writes what changes, reads the registers back (``FF AA 27 02 00`` is answered by a
``55 5F`` packet with RSW, RRATE, BAUD) and then watches the stream until it runs at the new
rate: that is the only proof the unit took it. ``--save`` adds the save command; without it the
settings hold until the unit is powered off. A new baud code takes effect at once: the port
follows, and the unit must then be heard there.
"""

from __future__ import annotations

from orientbridge.protocols.setups import (
    OUTPUTS,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    NoAnswer,
    SetupReport,
    SetupRequest,
    format_rate,
    nearest,
)
from orientbridge.protocols.witmotion.registers import (
    BAUD,
    BAUD_CODES,
    BAUD_OF_CODE,
    RATE_CODES,
    RATE_OF_CODE,
    RRATE,
    RSW,
    RSW_BITS,
    SAVE,
    VERSION,
    read_reply,
    read_request,
    unlock,
    write,
)

__all__ = ["WitMotionSetup", "outputs_of", "rsw_of"]

PACKET_BYTES = 11


def rsw_of(outputs: tuple[str, ...]) -> int:
    """The RSW bits of ``outputs``."""
    value = 0
    for name in outputs:
        value |= 1 << RSW_BITS[name]
    return value


def outputs_of(rsw: int) -> tuple[str, ...]:
    on = {name for name, bit in RSW_BITS.items() if rsw >> bit & 1}
    return tuple(o for o in OUTPUTS if o in on)


def _packets(rsw: int) -> int:
    return bin(rsw & 0x7FF).count("1")


class WitMotionSetup(DeviceSetup):
    """The WitMotion's set-up conversation (see the module docstring)."""

    protocol = "witmotion"
    outputs = OUTPUTS
    bauds = tuple(BAUD_CODES)
    can_save = True
    rates_text = ", ".join(format_rate(hz).removesuffix(" Hz") for hz in RATE_CODES) + " Hz"
    # the SDK's own scan waits 200 ms for a read, 2 tries
    timeout = 0.2
    retries = 2

    def __init__(self, link) -> None:
        super().__init__(link)
        self._rsw: int | None = None  # what the unit sends after `apply`, when known

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return float(nearest(hz, RATE_CODES))

    def stream_filter(self):
        """With both the angle (0x53) and the quaternion (0x59) packet on, a cycle gives two
        samples, which a real port may read apart: count the quaternion ones only."""
        both = 1 << RSW_BITS["euler"] | 1 << RSW_BITS["quaternion"]
        if self._rsw is not None and self._rsw & both == both:
            return lambda sample: sample.euler is None
        return None

    def read(self, register: int) -> tuple[int, int, int, int] | None:
        """Four registers from ``register`` (None when the unit does not answer reads)."""
        try:
            return self.request(read_request(register), read_reply, "a register read")
        except NoAnswer:
            return None

    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        before = self.read(RSW)
        rsw = rsw_of(request.outputs) if request.outputs is not None else None
        if rsw is None and before is not None:
            rsw_now = before[0]
        else:
            rsw_now = rsw
        self.link.send(unlock())  # the registers take writes for 10 s
        if rsw is not None:
            self.link.send(write(RSW, rsw))
        if request.rate is not None:
            self.link.send(write(RRATE, RATE_CODES[request.rate]))
        if request.baud is not None:
            self._move_baud(request.baud, request.save)
            report.baud = request.baud
        if request.save:
            self.link.send(write(SAVE, 0))
            report.saved = True
        after = self.read(RSW) if before is not None else None
        if after is not None:
            self._check(after, rsw, request.rate)
            rsw_now = after[0]
        self._rsw = rsw_now
        if request.rate is not None:
            since = self.link.now()
            self.link.round_trips += 1  # the stream is the answer
            seen = self.link.confirm_rate(
                request.rate, since, timeout=max(2.0, 8 / request.rate), select=self.stream_filter()
            )
            if seen is None and before is None and not self.link.sample_count:
                raise NoAnswer(
                    f"witmotion sent nothing: no reply to a register read after "
                    f"{self.link.retries + 1} tries, no packet in the stream; is the device on "
                    "this port, powered, and at this baud rate?",
                    unheard=True,
                )
            if seen is None:
                raise DeviceRefused(
                    f"witmotion: the stream did not change to {format_rate(request.rate)} (these "
                    "units never answer a write: is it a WIT standard-protocol unit, unlocked, at "
                    "this baud rate?)"
                )
            report.rate = request.rate
        if rsw_now is not None:
            report.outputs = outputs_of(rsw_now)
            baud = request.baud or self.link.baud
            hz = request.rate or (RATE_OF_CODE.get(after[1]) if after else None)
            if hz and baud and hz * _packets(rsw_now) * PACKET_BYTES * 10 > baud:
                report.notes.append(
                    f"witmotion: {_packets(rsw_now)} packets at {format_rate(hz)} need about "
                    f"{round(hz * _packets(rsw_now) * PACKET_BYTES * 10)} baud, more than the "
                    f"{baud} the unit talks at: it will send fewer; raise --baud"
                )

    def _check(self, regs, rsw: int | None, rate: float | None) -> None:
        if rsw is not None and regs[0] != rsw:
            raise DeviceRefused(
                f"witmotion: RSW reads back {regs[0]:#06x}, not the {rsw:#06x} written (locked?)"
            )
        if rate is not None and regs[1] != RATE_CODES[rate]:
            raise DeviceRefused(
                f"witmotion: RRATE reads back {regs[1]:#04x}, not {RATE_CODES[rate]:#04x} (locked?)"
            )

    def _move_baud(self, baud: int, save: bool) -> None:
        def heard() -> bool:  # a register read answered, else packets that pass their sums
            return self.read(RSW) is not None or len(self.link.watch(0.5)) >= 3

        def revert(old: int) -> None:
            self.link.send(unlock())
            self.link.send(write(BAUD, BAUD_CODES[old]))

        self.switch_baud(baud, lambda: self.link.send(write(BAUD, BAUD_CODES[baud])), heard, revert)

    def query(self) -> DeviceConfig:
        regs = self.read(RSW)
        if regs is None:
            raise NoAnswer(
                "witmotion did not answer the register read (FF AA 27): older units cannot be "
                "asked; watch the stream instead (orientbridge stream)"
            )
        version = self.read(VERSION)
        return DeviceConfig(
            rate=RATE_OF_CODE.get(regs[1]),
            outputs=outputs_of(regs[0]),
            baud=BAUD_OF_CODE.get(regs[2]),
            firmware=f"{version[0]:#06x}" if version else None,
            details={"RSW": f"{regs[0]:#06x}", "RRATE code": f"{regs[1]:#04x}"},
        )
