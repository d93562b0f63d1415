"""Serve a `SimBus` on a pseudo-terminal, for tools that open a device path (Linux, macOS).

The stock ``dynamixel_sdk.PortHandler(path)`` opens the pty's slave like any serial port; this
server holds the master side with two threads:

- a reader blocked on the master descriptor (``select`` with no timeout, then ``read``), which
  hands each piece to the bus the moment the kernel delivers it: nothing that reaches the master
  is lost. A client that flushes its output before each packet (pypot calls ``flushOutput()``)
  can still discard a packet inside the kernel, before it reaches the master (``pty_flush_buffer``
  frees the master's flip buffer before ``flush_to_ldisc`` has moved it); no reader on this side
  can prevent that (docs/servo-simulator.md, tools/bench_pypot.py).
- a writer that writes reply bytes to the master when the bus says they have been transmitted.

Baud rate: a pty carries no signal, but the rate a client sets is in the slave's termios, which
the master reads (``tcgetattr``; custom rates with Linux's ``TCGETS2``). Before each piece it
hands over, the reader sets the bus's rate to the client's: wire time follows it, and with the
bus's ``match_baud`` a servo at another rate does not hear the client, as on a real bus (the CLI's
``--baud any`` turns that off).

The link: a second server (another ``simulate servos``) on a link in use is refused with
`LinkInUseError` and leaves the link alone; the first keeps serving. The owner holds an advisory
lock (``flock``) on ``LINK.lock``, a file holding its PID, for as long as it serves; the kernel
drops the lock if the owner dies, so a stale link is taken over.
"""

from __future__ import annotations

import array
import contextlib
import fcntl
import os
import select
import sys
import termios
import threading
import tty
from pathlib import Path

from orientbridge.dxlsim.bus import SimBus

_LINUX = sys.platform.startswith("linux")
#: Linux: struct termios2 ioctl and the "other rate" flag (the rate is then in c_ospeed).
_TCGETS2 = 0x802C542A
_BOTHER = 0o010000
_CBAUD = getattr(termios, "CBAUD", 0o010017)
#: termios speed constants -> bits per second.
_SPEEDS = {
    getattr(termios, f"B{rate}"): rate
    for rate in (
        50, 75, 110, 134, 150, 200, 300, 600, 1200, 1800, 2400, 4800, 9600, 19200, 38400,
        57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000, 1152000, 1500000,
        2000000, 2500000, 3000000, 3500000, 4000000,
    )
    if hasattr(termios, f"B{rate}")
}  # fmt: skip


class LinkInUseError(FileExistsError):
    """Another program serves on this link; ``pid`` is its process ID when it can be found."""

    def __init__(self, link: Path, pid: int | None):
        self.link, self.pid = link, pid
        holder = f" (PID {pid})" if pid else ""
        super().__init__(f"{link} is in use by another program{holder}")


def termios_baudrate(fd: int) -> int | None:
    """The output rate set on the tty ``fd`` (either side of a pty), bits/s; None if unknown."""
    attrs = termios.tcgetattr(fd)
    code = attrs[5]
    if _LINUX and attrs[2] & _CBAUD == _BOTHER:
        buf = array.array("i", [0] * 64)
        fcntl.ioctl(fd, _TCGETS2, buf)
        return buf[10] or None
    if code in _SPEEDS:
        return _SPEEDS[code] or None
    return code if not _LINUX and code > 0 else None  # BSD/macOS: speed_t is the rate


class PtyServer:
    """Serve ``bus`` on a new pty; ``link`` (optional) is a symlink made to point at its slave.

    Use as a context manager, or `start` / `stop`. ``path`` is the slave device name (or the
    link when given), which clients open. ``follow_baud`` (default True) sets the bus's rate to
    the client's termios rate before each instruction. If serving fails, the threads stop and
    ``error`` holds the exception (`wait` returns True).
    """

    def __init__(
        self, bus: SimBus, link: str | os.PathLike | None = None, *, follow_baud: bool = True
    ):
        self.bus = bus
        self.link = Path(link) if link is not None else None
        self.follow_baud = follow_baud
        self.slave_name: str | None = None
        self._master = self._slave = -1
        self._wake_r = self._wake_w = -1
        self._lock_fd = -1
        self._threads: list[threading.Thread] = []
        self._stopping = threading.Event()
        self._replies = threading.Condition()
        self.error: BaseException | None = None

    @property
    def path(self) -> str:
        if self.slave_name is None:
            raise RuntimeError("the pty server is not started")
        return str(self.link) if self.link is not None else self.slave_name

    @property
    def lock_path(self) -> Path | None:
        """The lock file that marks the link as served (None without a link)."""
        return None if self.link is None else self.link.with_name(self.link.name + ".lock")

    def start(self) -> str:
        """Create the pty (and the symlink), start serving; returns `path`.

        Raises `LinkInUseError` if another server holds the link, FileExistsError if the link
        path is a file that is not a symlink.
        """
        if self.link is not None:
            if self.link.exists() and not self.link.is_symlink():
                raise FileExistsError(
                    f"{self.link} exists and is not a symlink; choose another --pty-link path"
                )
            self._take_link()
        try:
            self._master, self._slave = os.openpty()
            tty.setraw(self._slave)
            self.slave_name = os.ttyname(self._slave)
            if self.link is not None:
                with contextlib.suppress(FileNotFoundError):
                    self.link.unlink()
                self.link.symlink_to(self.slave_name)
            self._wake_r, self._wake_w = os.pipe()
        except BaseException:
            self._close_fds()
            self._release_link()
            raise
        self._threads = [
            threading.Thread(target=self._guard(self._read_loop), name="dxlsim-pty-rx"),
            threading.Thread(target=self._guard(self._write_loop), name="dxlsim-pty-tx"),
        ]
        for thread in self._threads:
            thread.daemon = True
            thread.start()
        return self.path

    def stop(self) -> None:
        """Stop serving, close the pty and remove the symlink (and its lock)."""
        self._stopping.set()
        if self._wake_w >= 0:
            with contextlib.suppress(OSError):
                os.write(self._wake_w, b"x")
        with self._replies:
            self._replies.notify_all()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads = []
        self._close_fds()
        if self._lock_fd >= 0 and self.link is not None and self.link.is_symlink():
            with contextlib.suppress(OSError):
                if os.readlink(self.link) == self.slave_name:  # never someone else's link
                    self.link.unlink()
        self._release_link()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the server stops (or ``timeout``); True if it has stopped."""
        return self._stopping.wait(timeout)

    def __enter__(self) -> PtyServer:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- the link and its lock ------------------------------------------------------------

    def _take_link(self) -> None:
        lock_path = self.lock_path
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _read_pid(fd)
            os.close(fd)
            raise LinkInUseError(self.link, pid) from None
        except BaseException:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock_fd = fd

    def _release_link(self) -> None:
        if self._lock_fd < 0:
            return
        with contextlib.suppress(OSError):
            self.lock_path.unlink()
        with contextlib.suppress(OSError):
            os.close(self._lock_fd)
        self._lock_fd = -1

    def _close_fds(self) -> None:
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = self._wake_r = self._wake_w = -1

    # --- serving --------------------------------------------------------------------------

    def _guard(self, loop):
        def run():
            try:
                loop()
            except Exception as exc:  # the pty went away under us, or a simulator bug
                if not self._stopping.is_set():
                    self.error = exc
            finally:
                self._stopping.set()
                with self._replies:
                    self._replies.notify_all()

        return run

    def _read_loop(self) -> None:
        bus, master, wake = self.bus, self._master, self._wake_r
        while not self._stopping.is_set():
            readable, _, _ = select.select([master, wake], [], [])  # blocks: no timeout
            if wake in readable:
                return
            data = os.read(master, 4096)
            if not data:
                continue
            if self.follow_baud:
                rate = termios_baudrate(master)
                if rate and rate != bus.baudrate:
                    with bus.lock:
                        bus.baudrate = rate
            bus.write(data)
            with self._replies:
                self._replies.notify()

    def _write_loop(self) -> None:
        bus, master = self.bus, self._master
        replies = self._replies
        while not self._stopping.is_set():
            with replies:
                due = bus.next_due()
                if due is None:
                    replies.wait()
                    continue
                if not bus.clock.auto_advance:
                    delay = due - bus.clock.now()
                    if delay > 0:
                        replies.wait(delay)
                        continue
            out = bus.read(1 << 16)
            if not out:  # a late reply on a virtual clock: its time comes with real time
                with replies:
                    replies.wait(0.001)
            while out:
                written = os.write(master, out)
                out = out[written:]


def _read_pid(fd: int) -> int | None:
    with contextlib.suppress(OSError, ValueError):
        os.lseek(fd, 0, os.SEEK_SET)
        return int(os.read(fd, 32).decode().strip() or 0) or None
    return None
