"""Setting an Xsens MTi up (`protocols.xsens.setup`) against the simulated MTi
(`protocols.xsens.sim`): the documents' messages as vectors, acks and Error codes, the rate the
device really uses, DisableAutoStore vs --save, never left in Config, baud through a reset."""

import json
from pathlib import Path

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.logs import RX, TX, create_log
from orientbridge.ports import open_port
from orientbridge.ports.urlhandlers.protocol_replay import make_replay_url
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import (
    BadRequest,
    DeviceRefused,
    Link,
    NoAnswer,
    SetupRequest,
)
from orientbridge.protocols.xsens.messages import (
    DISABLE_AUTO_STORE,
    ERROR_CODES,
    GO_TO_CONFIG,
    SET_OUTPUT_CONFIGURATION,
    decode_output_configuration,
    encode_output_configuration,
    split_frames,
)
from orientbridge.protocols.xsens.setup import XsensSetup, output_items
from orientbridge.protocols.xsens.wire import xbus_frame
from orientbridge.setup import run_setup, setup

URL = "imusim://xsens?rate=50&speed=max"
ROOT = Path(__file__).resolve().parents[2]
XSENS_CAPTURES = ROOT / "firmware_protocols" / "xsens" / "captures"


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def test_the_documents_messages_are_ours():
    assert xbus_frame(GO_TO_CONFIG) == h("FA FF 30 00 D1")
    # MT Low Level Communication Protocol p.66: counter, SampleTimeFine, quaternion 100 Hz,
    # accel 400, gyro 400, mag 100, status, lat/lon 100, altitude 100, velocity 100
    doc = h(
        "FA FF C0 28 10 20 FF FF 10 60 FF FF 20 10 00 64 40 20 01 90 80 20 01 90 C0 20 00 64"
        " E0 20 FF FF 50 42 00 64 50 22 00 64 D0 12 00 64 73"
    )
    (frame,) = split_frames(doc)
    items = decode_output_configuration(frame.data)
    assert items[:6] == [
        (0x1020, 0xFFFF),
        (0x1060, 0xFFFF),
        (0x2010, 100),
        (0x4020, 400),
        (0x8020, 400),
        (0xC020, 100),
    ]
    assert xbus_frame(SET_OUTPUT_CONFIGURATION, encode_output_configuration(items)) == doc
    # what the set-up sends for counter + time, quaternion at 100 Hz, status (computed)
    ours = output_items(("quaternion", "time"), 100, [])
    assert xbus_frame(SET_OUTPUT_CONFIGURATION, encode_output_configuration(ours)) == h(
        "FA FF C0 10 10 20 FF FF 10 60 FF FF 20 10 00 64 E0 20 FF FF 03"
    )


def test_the_real_captures_read_as_acks():
    ack = (XSENS_CAPTURES / "OutputConfiguration.bin").read_bytes()
    (frame,) = split_frames(ack)
    assert frame.mid == 0xC1
    assert decode_output_configuration(frame.data) == [(0x1020, 0xFFFF), (0x1060, 0xFFFF)]
    (error,) = split_frames((XSENS_CAPTURES / "test_handler_override.bin").read_bytes())
    assert (error.mid, error.data) == (0x42, b"\x21")
    assert ERROR_CODES[error.data[0]] == "invalid parameter"


def test_the_query_runs_against_an_mti_300s_own_replies(tmp_path):
    """The query's conversation, replayed with the replies a real MTi-300 (firmware 1.8.2) gave
    where they were captured (GoToConfigAck, OutputConfiguration, FirmwareRev,
    GotoMeasurementAck); DeviceID carries the unit's id from its captured InitMTResults, the
    product code and baud answers are computed from the SPEC."""
    real = {name: (XSENS_CAPTURES / f"{name}.bin").read_bytes() for name in (
        "GoToConfigAck", "OutputConfiguration", "FirmwareRev", "GotoMeasurementAck",
        "InitMTResults")}  # fmt: skip
    device_id = real["InitMTResults"][4:8]  # 03 70 03 F8
    conversation = [
        ("FA FF 30 00 D1", real["GoToConfigAck"]),  # GoToConfig
        ("FA FF C0 00 41", real["OutputConfiguration"]),  # ReqOutputConfiguration
        ("FA FF 00 00 01", xbus_frame(0x01, device_id)),  # ReqDID
        ("FA FF 12 00 EF", real["FirmwareRev"]),  # ReqFWRev
        ("FA FF 1C 00 E5", xbus_frame(0x1D, b"MTi-300-2A8G4".ljust(20, b"\x00"))),
        ("FA FF 18 00 E9", h("FA FF 19 01 02 E5")),  # ReqBaudrate: 115200
        ("FA FF 10 00 F1", real["GotoMeasurementAck"]),  # GoToMeasurement
    ]
    path = tmp_path / "mti300.oblog"
    with create_log(path, protocol="xsens", baud=115200, port="MTi-300") as log:
        for k, (ask, answer) in enumerate(conversation):
            log.write(TX, h(ask), k * 2_000_000)
            log.write(RX, answer, k * 2_000_000 + 1_000_000)
    port = open_port(make_replay_url(path), baudrate=115200)
    link = Link(port, get_parser("xsens"), timeout=0.2, retries=0)
    config = run_setup(link, "xsens", SetupRequest(query=True)).config
    assert port.stats["tx_mismatches"] == 0 and port.stats["tx_matched"] == len(conversation)
    assert (config.firmware, config.model, config.baud) == ("1.8.2", "MTi-300-2A8G4", 115200)
    assert config.details == {
        "device id": "037003F8",
        "output configuration": "0x1020 at every packet, 0x1060 at every packet",
    }
    assert config.outputs == ("time",) and config.rate is None  # counter + SampleTimeFine only


def _link(url=URL, **kwargs):
    port = open_port(url)
    return port, Link(port, get_parser("xsens"), timeout=0.2, **kwargs)


def test_rate_200_on_a_50_hz_mti_gives_200_samples_a_second_and_stores_nothing_of_it(clock):
    port, link = _link()
    device = port.device
    factory = list(device.nvm["config"])
    report = run_setup(link, "xsens", SetupRequest(rate=200))
    assert report.rate == 200 and report.measured_rate == pytest.approx(200)
    assert (
        report.round_trips == 5
    )  # GoToConfig, SetOptionFlags, Req/SetOutputConfiguration, GoToMeasurement
    assert device.state == "measurement"
    assert device.nvm["config"] == factory  # the output configuration is not stored ...
    assert device.nvm["flags"] == DISABLE_AUTO_STORE and device.nvm_writes == 1  # ... the flag is
    assert "DisableAutoStore" in report.notes[0]
    run_setup(link, "xsens", SetupRequest(rate=100))
    assert device.nvm_writes == 1  # the flag was set already: no write at all the second time


def test_stream_setup_rate_200_on_imusim_xsens_at_50(capsys):
    argv = ["stream", "--port", URL, "--protocol", "xsens", "--setup", "rate=200"]
    assert main([*argv, "--count", "50", "--format", "jsonl"]) == 0
    out, err = capsys.readouterr()
    assert "set up: xsens: rate 200 Hz" in err
    t = [json.loads(line)["t"] for line in out.splitlines()]
    assert len(t) == 50 and np.allclose(np.diff(t), 1 / 200, atol=1e-6)


def test_content_changes_and_the_query_reads_it_back():
    port, link = _link()
    run_setup(link, "xsens", SetupRequest(rate=100, outputs=("euler", "gyro", "time")))
    samples = [s for _, s in link.watch(0.2)]
    assert samples and all(s.euler is not None and s.gyro is not None for s in samples)
    assert all(s.accel is None and s.mag is None for s in samples)
    config = run_setup(link, "xsens", SetupRequest(query=True)).config
    assert (config.rate, config.outputs) == (100, ("euler", "gyro", "time"))
    assert (config.baud, config.model, config.firmware) == (115200, "MTi-630-SIM", "1.8.2")
    assert config.details["device id"] == "0123ABCD"
    assert port.device.state == "measurement"


def test_a_rate_the_series_cannot_do_comes_back_changed_and_is_said():
    report = setup(URL + "&series=1", "xsens", rate=200)
    assert report.rate == 100
    assert report.notes[-1] == (
        "xsens uses 100 Hz, not the 200 Hz asked: the nearest its series can do"
    )
    report = setup(URL, "xsens", rate=150)  # not on the 600 series' list either
    assert report.rate == 200 and report.notes[0].startswith(
        "xsens cannot send at 150 Hz; set 200 Hz"
    )


def test_save_clears_the_flag_and_stores():
    port, link = _link()
    run_setup(link, "xsens", SetupRequest(rate=100))
    report = run_setup(link, "xsens", SetupRequest(rate=40, outputs=("quaternion",), save=True))
    device = port.device
    assert report.saved and device.nvm["flags"] == 0
    assert device.nvm["config"] == device.config and (0x2010, 40) in device.config


def test_baud_needs_save_and_moves_through_a_reset():
    with pytest.raises(BadRequest, match=r"only through a reset.*add --save"):
        setup(URL, "xsens", baud=921600)
    port, link = _link()
    report = run_setup(link, "xsens", SetupRequest(baud=921600, rate=400, save=True, query=True))
    assert port.baudrate == 921600 and port.device.baud == 921600
    assert report.baud == 921600 and report.config.baud == 921600 and report.rate == 400
    assert port.device.state == "measurement"


def test_old_firmware_without_the_flag_is_never_written_to_without_save():
    port, link = _link(URL + "&firmware=old")
    with pytest.raises(DeviceRefused, match=r"Error 4 .*cannot be kept from storing.*add --save"):
        run_setup(link, "xsens", SetupRequest(rate=200))
    device = port.device
    assert device.nvm_writes == 0 and device.state == "measurement"
    report = run_setup(link, "xsens", SetupRequest(rate=200, save=True))
    assert report.rate == 200 and device.nvm_writes == 1


def test_an_error_answer_is_a_refusal_with_its_meaning():
    port, link = _link()
    family = XsensSetup(link)
    family.go_to_config()
    with pytest.raises(DeviceRefused, match=r"Error 33 \(invalid parameter\)"):
        family.message(SET_OUTPUT_CONFIGURATION, b"\x20\x10\x00")
    family.finish()
    assert port.device.state == "measurement"


def test_ctrl_c_mid_setup_leaves_the_mti_measuring():
    def interrupt(data):
        if data[2] == SET_OUTPUT_CONFIGURATION and len(data) > 5:
            raise KeyboardInterrupt

    port, link = _link(on_tx=interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_setup(link, "xsens", SetupRequest(rate=200))
    assert port.device.state == "measurement"
    assert link.watch(0.1)  # and it streams


def test_a_silent_mti_gets_bounded_tries_and_the_port_stays_as_found():
    port = open_port(URL, baudrate=9600)  # the unit talks at 115200
    link = Link(port, get_parser("xsens"), timeout=0.05, retries=1)
    with pytest.raises(NoAnswer, match="no answer to GoToConfig after 2 tries"):
        run_setup(link, "xsens", SetupRequest(rate=100))
    assert port.baudrate == 9600 and port.device.state == "measurement"
