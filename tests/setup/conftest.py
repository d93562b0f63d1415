"""Fixtures of the set-up tests: the toy family ``io-setup`` registered per test."""

import pytest

from orientbridge import protocols
from orientbridge.ports import virtual
from orientbridge.ports.virtual import SteppedTime
from tests.setup.toy import ToyDevice, ToyParser


@pytest.fixture
def toy(monkeypatch):
    """``io-setup`` registered for this test only."""
    protocols.names()
    monkeypatch.setattr(protocols, "_REGISTRY", dict(protocols._REGISTRY))
    protocols.register(ToyParser)
    ToyDevice.last = None
    return ToyParser


@pytest.fixture
def clock(monkeypatch):
    """Virtual ports on a `SteppedTime`: the host's own work takes no simulated time, so the
    times of a set-up conversation on ``imusim://`` are exact (the figures' conditions)."""
    stepped = SteppedTime()
    monkeypatch.setattr(virtual, "time", stepped)
    return stepped
