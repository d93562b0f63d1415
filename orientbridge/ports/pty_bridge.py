"""Serve a pyserial port on a pseudo-terminal, for programs that open a device path (Linux, macOS).

Drivers such as rsl-comm-py, vectornav-vn200, witmotion or pymavlink call
``serial.Serial("/dev/ttyUSB0")`` themselves; given the path of a `PtyBridge` they run unchanged
against any orientbridge port (``imusim://``, ``replay://``). The bridge copies what the program
writes to the port and what the port sends to the program, in a thread. A pty has no baud rate:
the port's own pacing (``imusim://`` in real time) is what the program sees, and a simulated
device with a baud rate of its own (a factory WitMotion at 9600) is served at that rate, also
after the program moves it (the port follows the device: it is heard whatever rate the program
opens the pty at). A driver whose calls
wait in compiled code without releasing Python's lock (MicroStrain's MSCL) starves a bridge in
its own process: serve the port from another one (``orientbridge simulate imu --pty-link``).
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import tty
from pathlib import Path

#: Seconds the bridge waits for the program's bytes before polling the port again.
_POLL_S = 0.001


class PtyBridge:
    """Serve ``port`` (an open pyserial-like port) on a new pty; `path` is what a program opens:
    the pty's slave, or ``link``, a symlink made to point at it (removed again at `stop`).

    Use as a context manager, or `start` / `stop`. If serving fails (a port error), the thread
    stops and ``error`` holds the exception.
    """

    def __init__(self, port, link: str | os.PathLike | None = None) -> None:
        self.port = port
        self.link = Path(link) if link is not None else None
        self.path: str | None = None
        self.slave_name: str | None = None
        self.error: BaseException | None = None
        self._master = self._slave = -1
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> str:
        """Create the pty and start serving; returns the path to open."""
        if self.link is not None and self.link.exists() and not self.link.is_symlink():
            raise FileExistsError(f"{self.link} exists and is not a symlink")
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.slave_name = os.ttyname(self._slave)
        self.path = self.slave_name
        if self.link is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()
            self.link.symlink_to(self.slave_name)
            self.path = str(self.link)
        self._thread = threading.Thread(target=self._serve, name="pty-bridge", daemon=True)
        self._thread.start()
        return self.path

    def stop(self) -> None:
        """Stop serving and close the pty (the port stays open: it is the caller's)."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = -1
        if self.link is not None and self.link.is_symlink():
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until serving stopped (an error) or ``timeout``; True if it has stopped."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def __enter__(self) -> PtyBridge:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _serve(self) -> None:
        port, master = self.port, self._master
        device = getattr(port, "device", None)  # an imusim:// port's simulated device
        try:
            while not self._stopping.is_set():
                readable, _, _ = select.select([master], [], [], _POLL_S)
                if readable:
                    data = os.read(master, 4096)
                    if data:
                        port.write(data)
                baud = getattr(device, "baud", None)
                if baud is not None and baud != port.baudrate:
                    port.baudrate = baud  # no baud rate on a pty: stay at the device's
                waiting = port.in_waiting
                if waiting:
                    out = port.read(waiting)
                    while out:
                        out = out[os.write(master, out) :]
        except Exception as exc:  # the pty or the port went away under us: report it
            if not self._stopping.is_set():
                self.error = exc
