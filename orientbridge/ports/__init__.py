"""Opening ports: every port is a pyserial URL or a device path.

orientbridge's own schemes (``replay://``, ``imusim://``, ``dxlsim://``) are pyserial URL
handlers in `orientbridge.ports.urlhandlers`, registered here once, so a recorded log, a
simulated IMU and simulated servos go through the same code path as ``/dev/ttyUSB0``.
"""

from __future__ import annotations

import serial

from orientbridge.ports.locks import PortInUse

__all__ = ["PortInUse", "is_device", "open_port"]

URL_HANDLER_PACKAGE = "orientbridge.ports.urlhandlers"

if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)


def is_device(url: str) -> bool:
    """Whether ``url`` names a device (``/dev/ttyUSB0``, ``COM3``, a pty link), not a URL."""
    return "://" not in str(url)


def open_port(url: str, baudrate: int = 115200, timeout: float | None = 0.1, **kwargs):
    """Open ``url`` (a device path or any pyserial URL) and return the pyserial port object.

    A device is opened exclusively (pyserial's ``exclusive=True``, an advisory lock): if another
    program holds it, `PortInUse` says so at once, with its PID when it can be found.
    """
    from orientbridge.ports.locks import is_lock_refusal, lock_holder

    exclusive = is_device(url) and kwargs.setdefault("exclusive", True)
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout, **kwargs)
    except serial.SerialException as exc:
        if exclusive and is_lock_refusal(exc):
            raise PortInUse(str(url), lock_holder(str(url))) from None
        raise
