"""`UrlPortHandler`: a dynamixel-sdk PortHandler that opens any pyserial URL.

The stock ``PortHandler`` builds a plain ``serial.Serial(port_name)``, so only device paths work,
only at 17 whitelisted baud rates, and it busy-spins on non-blocking reads. This subclass keeps
the SDK's packet handlers and group classes untouched and changes only the port:

- opens ``/dev/ttyUSB0``, a pty, or any pyserial URL (``dxlsim://``, ``spy://``...) through
  `orientbridge.ports.open_port`;
- accepts any positive baud rate the port itself accepts (the AX/MX default 57,142, 4.5 Mbps);
- reads with a short blocking timeout instead of spinning (the reply wait still follows the SDK's
  packet timeout, with the adapter's latency instead of the SDK's fixed 16 ms when known);
- fixes Protocol 2.0 byte stuffing on transmit: dynamixel-sdk 4.1.0's ``txPacket`` computes the
  stuffed packet and throws it away, so a payload holding ``FF FF FD`` goes out unstuffed. We
  stuff such packets in ``writePort``, once (only if the installed SDK does not do it itself).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from functools import cache

import serial
from dynamixel_sdk import PacketHandler, PortHandler
from dynamixel_sdk import port_handler as sdk_port_handler

from orientbridge.dynamixel import latency
from orientbridge.dynamixel.errors import PortGoneError, PortOpenError
from orientbridge.dynamixel.packets import HEADER_P2, crc16, stuff
from orientbridge.ports import PortInUse, open_port

try:  # POSIX: tcflush & co. raise termios.error (not an OSError) on a vanished tty
    import termios

    _PORT_ERRORS: tuple[type[BaseException], ...] = (
        serial.SerialException,
        OSError,
        termios.error,
    )
except ImportError:  # pragma: no cover - Windows
    _PORT_ERRORS = (serial.SerialException, OSError)

#: Longest a single read blocks, seconds. Bounds how late a timeout is noticed.
DEFAULT_POLL_S = 0.001


def restuff_p2_instruction(frame: bytes) -> bytes:
    """Return ``frame`` byte-stuffed if it is an unstuffed P2 instruction that needs it.

    ``frame`` must be a complete packet whose CRC matches its bytes; anything else (Protocol 1.0,
    stuffed or stuffing-free packets) comes back unchanged. The stuffed packet gets the new LEN
    and a CRC over the stuffed bytes, as the e-Manual specifies.
    """
    if len(frame) < 10 or frame[:4] != HEADER_P2:
        return frame
    length = frame[5] | (frame[6] << 8)
    region = frame[7:-2]
    if b"\xff\xff\xfd" not in region:  # the common case: nothing to do, no CRC to check
        return frame
    if len(frame) != length + 7 or crc16(frame[:-2]) != (frame[-2] | (frame[-1] << 8)):
        return frame
    region = stuff(region)
    new_length = len(region) + 2
    head = frame[:5] + bytes((new_length & 0xFF, new_length >> 8)) + region
    crc = crc16(head)
    return head + bytes((crc & 0xFF, crc >> 8))


class _CapturePort:
    """Just enough of a PortHandler for `PacketHandler.txPacket` to write into a buffer."""

    def __init__(self):
        self.is_using = False
        self.sent = b""

    def clearPort(self):
        pass

    def writePort(self, packet):
        self.sent = bytes(packet)
        return len(packet)


@cache
def sdk_stuffs_tx() -> bool:
    """Whether the installed dynamixel-sdk byte-stuffs P2 instructions itself (4.1.0 does not)."""
    port = _CapturePort()
    PacketHandler(2.0).writeTxOnly(port, 1, 116, 4, [0xFF, 0xFF, 0xFD, 0x00])
    return b"\xff\xff\xfd\xfd" in port.sent[7:]


def _open_advice(port_name: str, exc: Exception) -> str:
    """What to type instead, for a port that would not open. A URL whose handler refused its
    options has said why already; a device path or an unknown URL scheme gets the choices."""
    if "://" in port_name and "not known" not in str(exc):
        return ""
    if "://" in port_name:
        return (
            ". Give a device path (/dev/ttyUSB0, COM3) or a pyserial URL such as dxlsim://?ids=1,2"
        )
    return (
        ". Check the device path (`orientbridge ports` lists the serial ports) and the "
        "permissions (on Linux: the dialout group), or use a pyserial URL such as dxlsim://?ids=1"
    )


class UrlPortHandler(PortHandler):
    """dynamixel-sdk PortHandler over any pyserial URL or device path.

    ``latency_ms``: the adapter latency used in the SDK's reply timeout
    (``bytes * tx_time + 2 * latency + 2`` ms). None: the USB latency timer read from sysfs
    when the port is a USB serial adapter, 1 ms for pyserial URLs (in-process simulators),
    else the SDK's 16 ms. ``poll_s``: the longest one read blocks, seconds.
    ``fix_tx_stuffing``: None = only if the installed SDK does not stuff by itself.
    A port that vanishes (adapter unplugged) raises `PortGoneError` from reads and writes.
    Counters: ``tx_bytes``, ``rx_bytes``, ``stuffed_packets`` (packets we had to stuff).
    ``on_discard``: called with the bytes dropped before each request.
    """

    def __init__(
        self,
        port_name: str,
        *,
        latency_ms: float | None = None,
        poll_s: float = DEFAULT_POLL_S,
        fix_tx_stuffing: bool | None = None,
    ):
        super().__init__(port_name)
        if latency_ms is None:
            latency_ms = latency.default_latency_ms(port_name, sdk_port_handler.LATENCY_TIMER)
        self.latency_ms = float(latency_ms)
        self.poll_s = poll_s
        self.fix_tx_stuffing = (not sdk_stuffs_tx()) if fix_tx_stuffing is None else fix_tx_stuffing
        self.tx_bytes = 0
        self.rx_bytes = 0
        self.stuffed_packets = 0
        #: called with the bytes `clearPort` drops (None: dropped unseen)
        self.on_discard: Callable[[bytes], None] | None = None

    # --- opening and baud rate -------------------------------------------------------------------

    def getCFlagBaud(self, baudrate):
        """Any positive integer; the port decides whether it can do it."""
        return int(baudrate) if isinstance(baudrate, int) and baudrate > 0 else -1

    def setupPort(self, cflag_baud):
        if self.is_open:
            self.closePort()
        try:
            self.ser = open_port(self.port_name, baudrate=self.baudrate, timeout=self.poll_s)
        except PortInUse as exc:  # another program drives this bus: leave it alone
            raise PortOpenError(f"{exc}; stop it first, or give another port") from exc
        except (serial.SerialException, ValueError, OSError) as exc:
            raise PortOpenError(
                f"cannot open {self.port_name!r} at {self.baudrate} baud: {exc}"
                f"{_open_advice(self.port_name, exc)}"
            ) from exc
        self.is_open = True
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

    def setBaudRate(self, baudrate):
        """Change the baud rate; on an open port without reopening it. False if refused."""
        if self.getCFlagBaud(baudrate) <= 0:
            return False
        if not self.is_open:
            self.baudrate = baudrate
            return self.setupPort(baudrate)
        try:
            self.ser.baudrate = baudrate
        except (serial.SerialException, ValueError, OSError):
            with contextlib.suppress(serial.SerialException, ValueError, OSError):
                self.ser.baudrate = self.baudrate
            return False
        self.baudrate = baudrate
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

    def closePort(self):
        if self.ser is not None:
            self.ser.close()
        self.is_open = False

    # --- I/O -------------------------------------------------------------------------------------

    def clearPort(self):
        """Drop what came in before a request (dynamixel-sdk clears before each one); the
        dropped bytes go to ``on_discard`` first, if set (the bus's reply guard)."""
        try:
            if self.on_discard is not None:
                waiting = self.ser.in_waiting
                if waiting:
                    data = self.ser.read(waiting)
                    self.rx_bytes += len(data)
                    self.on_discard(bytes(data))
            self.ser.reset_input_buffer()
        except _PORT_ERRORS as exc:
            raise self._gone(exc) from exc

    def getBytesAvailable(self):
        try:
            return self.ser.in_waiting
        except _PORT_ERRORS as exc:
            raise self._gone(exc) from exc

    def readPort(self, length):
        try:
            data = self.ser.read(length)  # blocks at most poll_s
        except _PORT_ERRORS as exc:
            raise self._gone(exc) from exc
        self.rx_bytes += len(data)
        return data

    def _gone(self, exc: Exception) -> PortGoneError:
        return PortGoneError(
            f"{self.port_name} went away ({exc}); was the adapter unplugged or its power lost?"
        )

    def writePort(self, packet):
        frame = bytes(packet)
        out = restuff_p2_instruction(frame) if self.fix_tx_stuffing else frame
        if out is not frame:
            self.stuffed_packets += 1
        try:
            written = self.ser.write(out)
        except _PORT_ERRORS as exc:
            raise self._gone(exc) from exc
        if written is None:
            written = len(out)
        self.tx_bytes += written
        # The SDK compares the return value with the length of the packet it built.
        return len(frame) if written == len(out) else -1

    def setPacketTimeout(self, packet_length):
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (
            (self.tx_time_per_byte * packet_length) + (self.latency_ms * 2.0) + 2.0
        )
