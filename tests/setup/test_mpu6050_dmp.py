"""Setting the MPU6050 teapot reference sketch up (`protocols.mpu6050_dmp.setup`): its ``rate``
line against the simulated sketch, whose DMP rates the host-built sketch is checked against in
tests/firmware/test_rate_command.py; the reply comes between binary frames."""

import json

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import BadRequest, Link, NoAnswer, SetupRequest
from orientbridge.setup import run_setup, setup

URL = "imusim://mpu6050-dmp?speed=max"  # the DMP's 100 Hz


def test_the_dmp_runs_at_its_nearest_rate_and_the_query_reads_it(clock):
    port = open_port(URL)
    link = Link(port, get_parser("mpu6050-dmp"), timeout=0.25)
    report = run_setup(link, "mpu6050-dmp", SetupRequest(rate=60))
    assert report.rate == pytest.approx(200 / 3, abs=1e-3)  # X = 2
    assert report.notes == [
        "mpu6050-dmp firmware runs at 66.67 Hz, the nearest rate it can to 60 Hz"
    ]
    assert report.measured_rate == pytest.approx(200 / 3, rel=1e-3)
    assert link.parser.stats.checksum_errors == 0  # the reply line between frames is skipped
    config = run_setup(link, "mpu6050-dmp", SetupRequest(query=True)).config
    assert config.rate == pytest.approx(66.667) and config.outputs == ("quaternion",)


def test_stream_setup_with_the_start_key_driver_running(capsys):
    argv = ["stream", "--port", URL, "--protocol", "mpu6050-dmp", "--setup", "rate=50"]
    assert main([*argv, "--count", "20", "--format", "jsonl"]) == 0
    out, err = capsys.readouterr()
    assert "set up: mpu6050-dmp: rate 50 Hz" in err
    t = [json.loads(line)["t"] for line in out.splitlines()]
    assert np.allclose(np.diff(t), 1 / 50, atol=1e-6)


def test_the_library_demo_reads_no_commands_and_is_told_so():
    with pytest.raises(NoAnswer, match="Only orientbridge's reference sketches"):
        setup(URL + "&sketch=i2cdev", "mpu6050-dmp", rate=50, timeout=0.05, retries=0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rate": 50, "save": True}, "cannot save its settings: the reference sketches keep"),
        ({"outputs": "quaternion,gyro"}, "has no output gyro; it can send: quaternion"),
        ({"baud": 230400}, "cannot be moved to another baud rate"),
    ],
)
def test_what_the_sketch_cannot_do_is_refused(kwargs, message):
    with pytest.raises(BadRequest, match=message):
        setup(URL, "mpu6050-dmp", **kwargs)
