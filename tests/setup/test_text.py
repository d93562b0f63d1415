"""Setting the reference text firmware up (`protocols.text.setup`): its ``rate`` command
against the simulated sketches (`protocols.text.sim`), whose rates the host-built sketches are
checked against in tests/firmware/test_rate_command.py."""

import json

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import BadRequest, Link, NoAnswer, SetupRequest
from orientbridge.setup import run_setup, setup

URL = "imusim://text?rate=50&speed=max"


def test_the_bno055_sketch_runs_at_its_nearest_rate_and_says_so(clock):
    report = setup(URL, "text", rate=200)
    assert report.rate == 100
    assert report.notes == ["text firmware runs at 100 Hz, the nearest rate it can to 200 Hz"]
    assert report.round_trips == 1 and report.measured_rate == pytest.approx(100)
    # the command line reaches the sketch at t = 0, its reply and the new period start 1 ms
    # later; the first line at the new rate one period (10 ms) after that
    assert report.first_sample_s == pytest.approx(0.011, abs=1e-6)


def test_the_bno08x_sketch_takes_200_hz_and_the_query_reads_it_back():
    port = open_port(URL + "&sketch=bno08x")
    link = Link(port, get_parser("text"), timeout=0.25)
    report = run_setup(link, "text", SetupRequest(rate=200))
    assert report.rate == 200 and report.notes == []
    assert report.measured_rate == pytest.approx(200)
    config = run_setup(link, "text", SetupRequest(query=True)).config
    assert (config.rate, config.outputs) == (200.0, ("quaternion", "time"))


def test_other_firmware_does_not_answer_and_is_told_so():
    with pytest.raises(NoAnswer, match="Only orientbridge's reference sketches"):
        setup(URL + "&sketch=none", "text", rate=50, timeout=0.05, retries=1)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"outputs": "quaternion,euler"}, "text has no output euler; it can send: quaternion"),
        ({"rate": 50, "save": True}, "text cannot save its settings: the reference sketches"),
        ({"baud": 230400}, "text cannot be moved to another baud rate"),
    ],
)
def test_what_the_sketches_cannot_do_is_refused_before_a_byte(kwargs, message):
    with pytest.raises(BadRequest, match=message):
        setup(URL, "text", **kwargs)


def test_stream_setup_rate_gives_lines_at_the_new_rate(capsys):
    argv = ["stream", "--port", URL + "&sketch=bno08x", "--protocol", "text"]
    assert main([*argv, "--setup", "rate=250", "--count", "30", "--format", "jsonl"]) == 0
    out, err = capsys.readouterr()
    assert "set up: text: rate 250 Hz" in err
    t = [json.loads(line)["t"] for line in out.splitlines()]
    assert np.allclose(np.diff(t), 1 / 250, atol=1e-6)
