"""Setting a BNO08x (UART-SHTP) and a BNO055 up against their simulated chips: Set Feature read
back from the Get Feature Response, the streaming commands' --setup mapped onto the drivers,
what the chips cannot do refused before a byte."""

import pytest

from orientbridge.cli import main
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.bno055.setup import Bno055Setup
from orientbridge.protocols.bno08x.setup import Bno08xSetup
from orientbridge.protocols.setups import BadRequest, Link, NoAnswer, SetupRequest
from orientbridge.setup import run_setup, setup

SHTP = "imusim://bno08x-shtp?speed=max"
BNO055 = "imusim://bno055?speed=max"


def test_bno08x_rate_200_is_set_read_back_and_streams(clock):
    report = setup(SHTP, "bno08x-shtp", rate=200)
    assert report.rate == 200 and report.outputs == ("quaternion", "time")
    assert report.round_trips == 1  # one Set Feature, answered by its Get Feature Response
    assert report.measured_rate == pytest.approx(200, rel=1e-6)
    assert report.first_sample_s == pytest.approx(0.005, abs=1e-4)  # one period after it


def test_bno08x_outputs_enable_the_imu_reports_and_the_query_reads_them_back():
    port = open_port(SHTP)
    link = Link(port, get_parser("bno08x-shtp"), timeout=0.2)
    run_setup(link, "bno08x-shtp", SetupRequest(rate=50, outputs=("quaternion", "gyro")))
    assert port.device.features == {0x05: 20_000, 0x02: 20_000}
    config = run_setup(link, "bno08x-shtp", SetupRequest(query=True)).config
    assert config.rate == 50 and config.outputs == ("quaternion", "gyro", "time")
    assert config.model == "BNO08x part 10003608"


def test_bno08x_faster_than_the_hub_becomes_its_fastest():
    report = setup(SHTP, "bno08x-shtp", rate=1000)
    assert report.rate == 400 and "nearest rate it can" in report.notes[0]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rate": 100, "save": True}, "forgets its reports at every reset"),
        ({"baud": 115200}, "fixed baud rate"),
        ({"outputs": "euler"}, "no output euler"),
        ({"outputs": "gyro,quaternion,temp"}, "no output temp"),
    ],
)
def test_bno08x_refusals_before_a_byte(kwargs, message):
    with pytest.raises(BadRequest, match=message):
        setup(SHTP, "bno08x-shtp", **kwargs)


def test_bno08x_a_hub_that_does_not_answer_is_a_clear_error():
    port = open_port(SHTP)
    port.device.receive = lambda data, now: None  # a hub that hears nothing (wrong straps)
    link = Link(port, get_parser("bno08x-shtp"), timeout=0.05, retries=1)
    with pytest.raises(NoAnswer, match="PS0 low, PS1 high"):
        run_setup(link, "bno08x-shtp", SetupRequest(rate=100))


def test_stream_setup_maps_onto_the_drivers():
    assert Bno08xSetup.driver_options(SetupRequest(rate=250, outputs=("quaternion", "accel"))) == {
        "rate_hz": 250.0,
        "imu": True,
    }
    assert Bno055Setup.driver_options(SetupRequest(rate=400, outputs=("quaternion", "euler"))) == {
        "rate_hz": 100.0,
        "fields": ("euler",),
    }


def test_stream_setup_rate_on_a_simulated_bno08x(capsys):
    url = "imusim://bno08x-shtp?speed=max&duration=0.5"
    argv = ["stream", "--port", url, "--protocol", "bno08x-shtp", "--format", "jsonl"]
    assert main([*argv, "--setup", "rate=50"]) == 0
    import json

    import numpy as np

    times = [json.loads(line)["t"] for line in capsys.readouterr().out.splitlines()]
    assert len(times) >= 5 and np.allclose(np.diff(times), 1 / 50)


def test_bno055_query_reads_the_chip_and_a_rate_says_where_it_goes():
    report = setup(BNO055, "bno055", query=True)
    # a real chip's revisions as Bosch's forum quotes them: firmware 0x0311, bootloader 0x15
    assert report.config.model == "BNO055"
    assert report.config.firmware == "0x0311 (bootloader 0x15)"
    assert report.config.details["mode"] == "CONFIG"
    with pytest.raises(BadRequest, match="--setup rate=50"):
        setup(BNO055, "bno055", rate=50)
    with pytest.raises(BadRequest, match="no settings across a power cycle"):
        setup(BNO055, "bno055", rate=50, save=True)


@pytest.mark.parametrize(
    ("protocol", "asked", "nearest", "options"),
    [
        ("bno055", 400, "100 Hz", "--option rate_hz=100"),
        ("bno08x-shtp", 1000, "400 Hz", "--option rate_hz=400"),
    ],
)
def test_stream_setup_says_the_nearest_rate_of_a_polled_chip(
    capsys, protocol, asked, nearest, options
):
    """--setup on a family set up through its driver: a rate the chip cannot do becomes the
    nearest it can, said in one line, as for the families set up by a conversation; the summary
    says which driver options it became."""
    url = f"imusim://{protocol}?speed=max&duration=0.3"
    argv = ["stream", "--port", url, "--protocol", protocol, "--format", "jsonl"]
    assert main([*argv, "--setup", f"rate={asked}"]) == 0
    err = capsys.readouterr().err.splitlines()
    note = f"{protocol} cannot send at {asked} Hz; set {nearest}, the nearest rate it can"
    assert sum(line.startswith(note) for line in err) == 1
    assert f"set up: {protocol}: rate {nearest}, given to its driver as {options}" in err
