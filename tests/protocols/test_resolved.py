"""The protocol resolved once: `resolve` turns a name into what every layer needs (class, default
baud, driver, option schema), and the reader, the recording, detection and the log decoder take
that object as it is, without looking the name up again."""

from __future__ import annotations

import pytest

import orientbridge.protocols as protocols
from orientbridge.cli import main
from orientbridge.export import LogChunks
from orientbridge.logs import RX, open_log
from orientbridge.protocols import ResolvedProtocol, get_protocol, resolve
from orientbridge.protocols.bno055.driver import Bno055Driver
from orientbridge.protocols.detect import detect
from orientbridge.streaming import SampleReader


def test_resolve_carries_class_baud_driver_and_options():
    polled = resolve("bno055")
    assert polled.parser_class is get_protocol("bno055") and polled.name == "bno055"
    assert polled.default_baud == 115200 and polled.driver_class is Bno055Driver and polled.polled
    owners = {o.name: o.owner for o in polled.options}
    assert owners["max_norm_error"] == "parser" and owners["rate_hz"] == "driver"
    assert resolve(polled) is polled  # a resolved protocol passes the door as it is
    streaming = resolve("witmotion")
    assert streaming.driver_class is None and not streaming.polled
    assert streaming.default_baud == 9600 and 9600 in streaming.baud_rates
    assert isinstance(streaming, ResolvedProtocol) and str(streaming) == "witmotion"
    with pytest.raises(ValueError, match="known protocols"):
        resolve("nope")


@pytest.fixture
def recorded(tmp_path):
    log = tmp_path / "run.oblog"
    assert main(["record", "--port", "imusim://xsens?speed=max&duration=1", "-o", str(log)]) == 0
    return log


def test_a_resolved_protocol_is_never_looked_up_again(recorded, tmp_path, monkeypatch):
    """With the registry's lookup gone once the name is resolved, the reader (and its
    recording), detection and the log decoder all still work: none of them looks it up."""
    xsens = resolve("xsens")

    def looked_up(name):
        raise AssertionError(f"protocol {name!r} looked up again")

    monkeypatch.setattr(protocols, "get_protocol", looked_up)
    again = tmp_path / "again.oblog"
    with SampleReader(f"replay://{recorded}?speed=max", xsens, record=again) as reader:
        samples = []
        while not reader.finished:
            samples += reader.read(0.05)
    assert len(samples) == 101 and reader.protocol == "xsens"
    with open_log(recorded) as log:
        data = b"".join(r.data for r in log if r.direction == RX)
    assert detect(data, [xsens]).resolved is xsens  # handed back as it is, to pass on
    with LogChunks(again, xsens) as chunks:
        assert sum(len(chunk) for chunk in chunks) == 101


def test_the_command_line_resolves_the_name_once(recorded, monkeypatch, capsys):
    seen = []
    real = protocols.get_protocol

    def counted(name):
        seen.append(name)
        return real(name)

    monkeypatch.setattr(protocols, "get_protocol", counted)
    assert main(["replay", str(recorded), "--protocol", "xsens", "--format", "jsonl"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 101
    assert seen == ["xsens"]
