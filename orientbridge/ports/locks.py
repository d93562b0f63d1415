"""Exclusive use of a serial device: who holds the advisory lock (``flock``) on a port.

Every device port is opened with pyserial's ``exclusive=True``, an advisory ``flock`` that a
second orientbridge (and minicom, screen, pyserial's miniterm) respects. When the lock is taken,
`PortInUse` says so at once, with the holder's PID when the system tells it (Linux:
``/proc/locks``), instead of both programs garbling each other's traffic.
"""

from __future__ import annotations

import contextlib
import os

import serial

__all__ = ["PortInUse", "lock_holder"]


class PortInUse(serial.SerialException):
    """``port`` is locked by another program; ``pid`` is the holder's process ID, if known."""

    def __init__(self, port: str, pid: int | None = None):
        self.port = port
        self.pid = pid
        holder = ""
        if pid is not None:
            command = _command_line(pid)
            holder = f" (PID {pid}{': ' + command if command else ''})"
        super().__init__(f"{port} is in use by another program{holder}")


def lock_holder(path: str, locks: str = "/proc/locks") -> int | None:
    """The PID holding a ``flock`` on device ``path`` (Linux ``/proc/locks``), or None."""
    try:
        st = os.stat(path)
        with open(locks, encoding="ascii", errors="replace") as f:
            table = f.read()
    except OSError:
        return None
    # "1: FLOCK  ADVISORY  WRITE 32351 00:1b:3 0 EOF": pid, then MAJOR:MINOR (hex):INODE
    wanted = (os.major(st.st_dev), os.minor(st.st_dev), st.st_ino)
    for line in table.splitlines():
        fields = line.split()
        if len(fields) < 6 or fields[1] != "FLOCK" or fields[1] == "->":
            continue
        try:
            major, minor, inode = fields[5].split(":")
            if (int(major, 16), int(minor, 16), int(inode)) == wanted:
                return int(fields[4])
        except ValueError:
            continue
    return None


def _command_line(pid: int, limit: int = 60) -> str:
    with contextlib.suppress(OSError):
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            words = f.read().split(b"\0")
        text = " ".join(w.decode(errors="replace") for w in words if w)
        return text if len(text) <= limit else text[: limit - 3] + "..."
    return ""


def is_lock_refusal(exc: Exception) -> bool:
    """Whether pyserial's ``exc`` says the exclusive lock was refused (EAGAIN/EWOULDBLOCK)."""
    import errno

    return getattr(exc, "errno", None) in (errno.EAGAIN, errno.EWOULDBLOCK) or (
        "exclusively lock" in str(exc)
    )
