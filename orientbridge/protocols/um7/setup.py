"""Setting a UM7 up: broadcast rates in CREG_COM_RATES1..7, the baud code in
CREG_COM_SETTINGS, FLASH_COMMIT for ``--save`` (UM7 datasheet, "Serial communication" and the
register descriptions; sources in ``firmware_protocols/um7/SPEC.md``).

The UM7 has no configuration state: its registers are written while it broadcasts. A write is
answered COMMAND_COMPLETE (PT 0, the address written) or COMMAND_FAILED (PT bit 0), a read with
the registers. Each register packs several rates (whole hertz, 0 = off, up to 255), so the
set-up reads COM_SETTINGS and RATES1..7 in one batch, changes its fields and writes RATES1..7
back in one batch: two round trips for a new rate or content. Nothing reaches flash without
FLASH_COMMIT, which only ``--save`` sends.
"""

from __future__ import annotations

from orientbridge.protocols.setups import (
    OUTPUTS,
    BadRequest,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    SetupReport,
    SetupRequest,
)
from orientbridge.protocols.um7.parser import (
    BAUD_CODES,
    CREG_COM_RATES1,
    CREG_COM_RATES2,
    CREG_COM_RATES3,
    CREG_COM_RATES4,
    CREG_COM_RATES5,
    CREG_COM_SETTINGS,
    ERROR_ADDRESSES,
    FLASH_COMMIT,
    GET_FW_REVISION,
    PT_COMMAND_FAILED,
    PT_HAS_DATA,
    encode_packet,
    read_request,
    split_packets,
)

__all__ = ["UM7Setup", "rates_of", "with_rates"]

#: output -> (register, bit shift) of its broadcast rate (temperature: RATES2 31:24)
RATE_FIELDS = {
    "quaternion": (CREG_COM_RATES5, 24),
    "euler": (CREG_COM_RATES5, 16),
    "accel": (CREG_COM_RATES3, 24),
    "gyro": (CREG_COM_RATES3, 16),
    "mag": (CREG_COM_RATES3, 8),
    "temp": (CREG_COM_RATES2, 24),
}
_PROCESSED = ("accel", "gyro", "mag")  # CREG_COM_RATES4 bits 7:0 set them all at once
_NAMES = {CREG_COM_SETTINGS: "CREG_COM_SETTINGS", CREG_COM_RATES1: "CREG_COM_RATES1..7"}


def rates_of(regs: dict[int, int]) -> dict[str, int]:
    """Broadcast rate (Hz) per output in registers ``regs`` (RATES4 overrides the processed)."""
    rates = {name: (regs[reg] >> shift) & 0xFF for name, (reg, shift) in RATE_FIELDS.items()}
    everything = regs[CREG_COM_RATES4] & 0xFF
    if everything:
        rates.update(dict.fromkeys(_PROCESSED, everything))
    return rates


def with_rates(regs: dict[int, int], rates: dict[str, int]) -> dict[int, int]:
    """``regs`` with the outputs' rate fields set to ``rates`` (RATES4's "all processed" off,
    so that the single rates hold); the other fields of each register kept."""
    out = dict(regs)
    out[CREG_COM_RATES4] &= ~0xFF
    for name, hz in rates.items():
        reg, shift = RATE_FIELDS[name]
        out[reg] = (out[reg] & ~(0xFF << shift)) | (int(hz) << shift)
    return out


def _outputs(rates: dict[str, int]) -> tuple[str, ...]:
    on = {name for name, hz in rates.items() if hz}
    if on & {"quaternion", "euler"}:
        on.add("time")  # both orientation broadcasts carry their time register
    return tuple(o for o in OUTPUTS if o in on)


def _orientation_rate(rates: dict[str, int]) -> int:
    return max(rates["quaternion"], rates["euler"])


class UM7Setup(DeviceSetup):
    """The UM7's set-up conversation (see the module docstring)."""

    protocol = "um7"
    outputs = OUTPUTS
    bauds = BAUD_CODES
    can_save = True
    rates_text = "1 to 255 Hz in whole hertz"
    # ros-drivers/um7 sends a command up to 5 times; um7py re-reads after 0.2 s
    timeout = 0.2
    retries = 4

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return float(max(1, min(255, round(hz))))

    # -- the registers --------------------------------------------------------------------
    def read(self, address: int, count: int) -> dict[int, int]:
        """Registers ``address`` .. ``address + count - 1`` as read from the device."""

        def reply(buf):
            for p in split_packets(buf):
                if p.pt & PT_HAS_DATA and p.address == address and p.count == count:
                    return {address + i: p.register(address + i) for i in range(count)}
                _refused(p, address)
            return None

        return self.request(read_request(address, count), reply, f"a read of {count} registers")

    def write(self, address: int, values: list[int]) -> None:
        """Write registers from ``address``; COMMAND_FAILED becomes `DeviceRefused`."""
        data = b"".join(v.to_bytes(4, "big") for v in values)
        what = _NAMES.get(address, f"the write of register {address:#04x}")
        self.command(encode_packet(address, data), address, what)

    def command(self, packet: bytes, address: int, what: str) -> None:
        """Send a write or a command and wait for its COMMAND_COMPLETE (PT 0, ``address``, no
        data); COMMAND_FAILED becomes `DeviceRefused`. (A command's COMMAND_COMPLETE has the
        bytes of the command itself: an adapter that echoes what it is sent passes for it.)"""

        def reply(buf):
            for p in split_packets(buf):
                if p.address == address and p.pt & ~PT_COMMAND_FAILED == 0:
                    if p.failed:
                        raise DeviceRefused(f"um7 answered COMMAND_FAILED to {what}")
                    return True
                _refused(p, address)
            return None

        self.request(packet, reply, what)

    # -- the hooks --------------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        regs = self.read(CREG_COM_SETTINGS, 8)
        if request.rate is not None or request.outputs is not None:
            rates = rates_of(regs)
            hz = request.rate if request.rate is not None else _orientation_rate(rates)
            if not hz:
                raise BadRequest("um7 sends no orientation now: give --rate as well")
            wanted = request.outputs if request.outputs is not None else _outputs(rates)
            new = with_rates(regs, {name: hz if name in wanted else 0 for name in RATE_FIELDS})
            if new != regs:
                self.write(CREG_COM_RATES1, [new[r] for r in range(CREG_COM_RATES1, 8)])
                regs = new
            report.rate = float(hz)
            report.outputs = _outputs(rates_of(regs))
        if request.baud is not None:
            self._move_baud(regs, request.baud)
            report.baud = request.baud
        if request.save:
            self.command(encode_packet(FLASH_COMMIT), FLASH_COMMIT, "FLASH_COMMIT")
            report.saved = True

    def _move_baud(self, regs: dict[int, int], baud: int) -> None:
        settings = regs[CREG_COM_SETTINGS]

        def with_baud(rate: int) -> int:
            return (settings & 0x0FFFFFFF) | (BAUD_CODES.index(rate) << 28)

        def heard() -> bool:
            try:
                self.link.request(
                    read_request(CREG_COM_SETTINGS),
                    _any_reply(CREG_COM_SETTINGS),
                    "a read",
                    retries=1,
                )
            except Exception:
                return False
            return True

        def revert(old: int) -> None:
            self.link.send(encode_packet(CREG_COM_SETTINGS, with_baud(old).to_bytes(4, "big")))
            self.link.watch(0.05)

        self.switch_baud(
            baud, lambda: self.write(CREG_COM_SETTINGS, [with_baud(baud)]), heard, revert
        )

    def query(self) -> DeviceConfig:
        regs = self.read(CREG_COM_SETTINGS, 8)
        rates = rates_of(regs)
        code = regs[CREG_COM_SETTINGS] >> 28
        firmware = self._firmware()
        on = ", ".join(f"{name} {hz} Hz" for name, hz in rates.items() if hz)
        return DeviceConfig(
            rate=float(_orientation_rate(rates)) or None,
            outputs=_outputs(rates),
            baud=BAUD_CODES[code] if code < len(BAUD_CODES) else None,
            firmware=firmware,
            details={"broadcasts": on or "none"},
        )

    def _firmware(self) -> str | None:
        def reply(buf):
            for p in split_packets(buf):
                if p.address == GET_FW_REVISION and p.pt & PT_HAS_DATA and p.count == 1:
                    return p.data.decode("ascii", "replace")
            return None

        return self.request(encode_packet(GET_FW_REVISION), reply, "GET_FW_REVISION")


def _any_reply(address: int):
    def find(buf):
        for p in split_packets(buf):
            if p.address == address and p.pt & PT_HAS_DATA:
                return True
        return None

    return find


def _refused(packet, address: int) -> None:
    """An error reply (addresses 253-255) while waiting for ``address``: `DeviceRefused`."""
    name = ERROR_ADDRESSES.get(packet.address)
    if name is not None:
        raise DeviceRefused(f"um7 answered {name} to the packet for register {address:#04x}")
