"""What the drivers under test are given: a port that keeps a copy of the traffic, and the skip
that says which package to install when a driver is missing."""

from __future__ import annotations

import pytest


def driver(module: str, package: str):
    """Import a driver's ``module``, or skip the test naming the PyPI ``package`` it comes in
    (all of them are in the test extra: ``pip install -e '.[test]'``)."""
    reason = f"{package} is not installed (it is in the test extra: pip install -e '.[test]')"
    return pytest.importorskip(module, reason=reason)


class Tap:
    """``port`` as a driver (or a `PtyBridge`) uses it, keeping what it reads (``rx``) and the
    two-way traffic in order (``records``: ``("tx" | "rx", bytes)``), so that orientbridge's
    parser can decode the very bytes the driver decoded. Every other attribute, read or set
    (``baudrate``, ``timeout`` ...), is the port's."""

    def __init__(self, port) -> None:
        object.__setattr__(self, "port", port)
        object.__setattr__(self, "rx", bytearray())
        object.__setattr__(self, "records", [])

    def __getattr__(self, name):
        return getattr(self.port, name)

    def __setattr__(self, name, value) -> None:
        setattr(self.port, name, value)

    def read(self, size: int = 1) -> bytes:
        data = self.port.read(size)
        if data:
            self.rx += data
            self.records.append(("rx", bytes(data)))
        return data

    def write(self, data) -> int | None:
        self.records.append(("tx", bytes(data)))
        return self.port.write(data)
