"""Fixtures of the io tests: the test-only ``io-test`` protocol, the shared ``replay_url``."""

import pytest

from orientbridge import protocols
from orientbridge.ports import virtual
from orientbridge.ports.virtual import SteppedTime
from orientbridge.testing import replay_url  # noqa: F401 (fixture)
from tests.io.iotest_protocol import IoTestParser


@pytest.fixture(autouse=True)
def io_test_protocol(monkeypatch):
    """``io-test`` is registered for each io test and gone afterwards, with anything the test
    registered itself, so other parts' tests see only the real protocols."""
    protocols.names()  # load the built-ins first
    monkeypatch.setattr(protocols, "_REGISTRY", dict(protocols._REGISTRY))
    protocols.register(IoTestParser)
    return IoTestParser


@pytest.fixture
def clock(monkeypatch):
    """Virtual ports (``replay://``, ``imusim://``) on a `SteppedTime`, returned."""
    stepped = SteppedTime()
    monkeypatch.setattr(virtual, "time", stepped)
    return stepped
