"""Setting an autopilot up over MAVLink (`protocols.mavlink.setup`) against the simulated
autopilot (`protocols.mavlink.sim`), with pymavlink (the reference implementation) as the
independent decoder and encoder of every frame both ways."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.mavlink.commands import (
    command_ack,
    command_long,
    frame,
    heartbeat,
    message_interval,
    request_data_stream,
)
from orientbridge.protocols.setups import BadRequest, DeviceRefused, Link, NoAnswer, SetupRequest
from orientbridge.setup import run_setup, setup

URL = "imusim://mavlink?rate=50&speed=max"


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def decode_all(data: bytes) -> list:
    """Every message pymavlink finds in ``data``, v1 or v2."""
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    out = []
    for b in data:
        m = mav.parse_char(bytes([b]))
        if m is not None and m.get_type() != "BAD_DATA":
            out.append(m)
    return out


def test_the_frames_are_those_pymavlink_makes():
    # GCS 255/190 to autopilot 1/1, seq 0 (the frames of the research notes, made by pymavlink)
    assert frame(0, heartbeat(), version=1) == h(
        "FE 09 00 FF BE 00 00 00 00 00 06 08 00 00 03 28 42"
    )
    assert frame(0, heartbeat()) == h(
        "FD 09 00 00 00 FF BE 00 00 00 00 00 00 00 06 08 00 00 03 5C 2B"
    )
    set31 = command_long(511, [31, 10000], (1, 1))
    assert frame(76, set31, version=1) == h(
        "FE 21 00 FF BE 4C 00 00 F8 41 00 40 1C 46" + " 00" * 20 + " FF 01 01 01 00 E5 7D"
    )
    assert frame(76, set31) == h(
        "FD 20 00 00 00 FF BE 4C 00 00 00 00 F8 41 00 40 1C 46" + " 00" * 20 + " FF 01 01 01 AA 35"
    )
    accepted, unsupported = command_ack(511, 0), command_ack(511, 3)
    assert frame(77, accepted, version=1, sysid=1, compid=1) == h(
        "FE 03 00 01 01 4D FF 01 00 46 5D"
    )
    assert frame(77, accepted, sysid=1, compid=1) == h("FD 02 00 00 00 01 01 4D 00 00 FF 01 2A 17")
    assert frame(77, unsupported, sysid=1, compid=1) == h(
        "FD 03 00 00 00 01 01 4D 00 00 FF 01 03 71 D2"
    )
    stream = request_data_stream(10, 50, (1, 1), start=True)
    assert frame(66, stream, version=1) == h("FE 06 00 FF BE 42 32 00 01 01 0A 01 6A 8F")
    interval = message_interval(31, 10000)
    assert frame(244, interval, sysid=1, compid=1) == h(
        "FD 05 00 00 00 01 01 F4 00 00 10 27 00 00 1F 7D 61"
    )


def _session(url: str, request: SetupRequest):
    sent, heard = bytearray(), bytearray()
    port = open_port(url)
    link = Link(
        port,
        get_parser("mavlink"),
        on_tx=sent.extend,
        on_rx=lambda _t, data: heard.extend(data),
        timeout=0.5,
    )
    return run_setup(link, "mavlink", request), port.device, decode_all(bytes(sent)), heard


def test_rate_200_is_set_by_message_interval_and_acknowledged():
    report, device, sent, heard = _session(URL, SetupRequest(rate=200))
    assert report.rate == 200 and report.outputs == ("quaternion", "gyro", "time")
    assert report.measured_rate == pytest.approx(200)
    assert device.stream_rates()["ATTITUDE_QUATERNION"] == pytest.approx(200)
    first, command = sent[0], sent[1]
    assert first.get_type() == "HEARTBEAT" and first.type == 6 and first.autopilot == 8
    assert command.get_type() == "COMMAND_LONG" and command.command == 511
    assert (command.param1, command.param2) == (31, 5000)
    assert (command.target_system, command.target_component) == (1, 1)
    acks = [m for m in decode_all(bytes(heard)) if m.get_type() == "COMMAND_ACK"]
    assert [(a.command, a.result) for a in acks] == [(511, 0)]
    assert device.rates[30] == 0  # ATTITUDE untouched (not asked)


def test_the_query_reads_the_intervals_back():
    port = open_port(URL)
    link = Link(port, get_parser("mavlink"), timeout=0.5)
    run_setup(link, "mavlink", SetupRequest(rate=100, outputs=("euler", "accel")))
    config = run_setup(link, "mavlink", SetupRequest(query=True)).config
    assert config.rate == 100 and config.model == "ArduPilot"
    assert config.outputs == ("euler", "accel", "gyro", "mag", "temp", "time")
    assert config.details["intervals"] == (
        "ATTITUDE_QUATERNION off, ATTITUDE 10000 us, HIGHRES_IMU 10000 us"
    )
    samples = [s for _, s in link.watch(0.3)]
    assert samples and all(s.euler is not None for s in samples)  # the quaternion is stopped


@pytest.mark.parametrize(
    ("firmware", "said"), [("ardupilot-3.6", "UNSUPPORTED"), ("noack", "no COMMAND_ACK")]
)
def test_old_firmware_falls_back_to_request_data_stream_confirmed_by_the_stream(firmware, said):
    report, device, sent, _ = _session(f"{URL}&firmware={firmware}", SetupRequest(rate=100))
    assert report.rate == 100 and report.outputs == ("euler", "gyro", "time")
    (note,) = report.notes
    assert f"ATTITUDE_QUATERNION: {said}" in note and "REQUEST_DATA_STREAM" in note
    assert device.stream_rates()["ATTITUDE"] == pytest.approx(100)
    (request,) = [m for m in sent if m.get_type() == "REQUEST_DATA_STREAM"]
    assert (request.req_stream_id, request.req_message_rate, request.start_stop) == (10, 100, 1)
    if firmware == "noack":  # resent with the confirmation count increased, then given up
        confirmations = [m.confirmation for m in sent if m.get_type() == "COMMAND_LONG"]
        assert confirmations == [0, 1, 2]


def test_an_autopilot_quiet_until_a_ground_station_appears_hears_our_heartbeat():
    report, device, _, _ = _session(f"{URL}&gcs=wait", SetupRequest(rate=150))
    assert report.rate == 150  # an interval of 6667 us: 149.99 Hz
    assert device.stream_rates()["ATTITUDE_QUATERNION"] == pytest.approx(150, rel=1e-4)


def test_a_silent_port_gets_bounded_tries_then_a_clear_error():
    with pytest.raises(NoAnswer, match="no answer to our HEARTBEAT after 2 tries"):
        setup("imusim://xsens?speed=max&rate=50", "mavlink", rate=50, timeout=0.1, retries=1)


def test_what_mavlink_cannot_do_here_is_refused():
    with pytest.raises(BadRequest, match="cannot save its settings: rates set by command hold"):
        setup(URL, "mavlink", rate=50, save=True)
    with pytest.raises(BadRequest, match="serial-port parameter \\(ArduPilot SERIALn_BAUD\\)"):
        setup(URL, "mavlink", baud=115200)


def test_an_autopilot_that_takes_no_rate_at_all_is_a_refusal(monkeypatch):
    from orientbridge.protocols.mavlink import sim

    monkeypatch.setattr(sim.SimulatedMavlink, "_set_rate", lambda self, *a: None)
    with pytest.raises(DeviceRefused, match="ATTITUDE did not come at 100 Hz"):
        setup(f"{URL}&firmware=ardupilot-3.6", "mavlink", rate=100)
