"""Recorded set-up conversations (tests/setup/recordings/, see recordings.py) replay through
``replay://``: the set-up writes exactly the recorded bytes and reports what it reported then."""

import json

import pytest

from orientbridge.logs import TX, open_log
from orientbridge.ports import open_port
from orientbridge.ports.urlhandlers.protocol_replay import make_replay_url
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import Link, SetupRequest
from orientbridge.setup import run_setup, setup_class
from tests.setup.recordings import CASES, FOLDER, MANIFEST, outcome

MANIFESTED = json.loads(MANIFEST.read_text())


def test_every_case_is_recorded():
    assert sorted(MANIFESTED) == sorted(CASES)
    assert all((FOLDER / f"{name}.oblog").is_file() for name in CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_recorded_setup_replays_byte_for_byte(name):
    entry = MANIFESTED[name]
    protocol = entry["protocol"]
    path = FOLDER / f"{name}.oblog"
    log = open_log(path)
    writes = [r.data for r in log if r.direction == TX]
    port = open_port(make_replay_url(path), baudrate=log.header.baud)
    family = setup_class(protocol)
    link = Link(port, get_parser(protocol), timeout=family.timeout, retries=family.retries)
    report = run_setup(link, protocol, SetupRequest(**_request(entry["request"])))
    assert port.stats["tx_mismatches"] == 0, "the set-up now writes other bytes"
    assert port.stats["tx_matched"] == len(writes) and port.stats["tx_timeouts"] == 0
    assert link.bytes_out == sum(map(len, writes))
    got, want = outcome(report), dict(entry["outcome"])
    assert got.pop("first_sample_s") == pytest.approx(want.pop("first_sample_s"), abs=1e-9)
    assert got == want


def _request(kwargs: dict) -> dict:
    out = dict(kwargs)
    if isinstance(out.get("outputs"), str):
        out["outputs"] = tuple(out["outputs"].split(","))
    return out
