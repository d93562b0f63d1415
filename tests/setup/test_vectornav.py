"""Setting a VectorNav up (`protocols.vectornav.setup`) against the simulated VN-100
(`protocols.vectornav.sim`): the manuals' sentences, echoes and $VNERR, a rate and a sentence
that change, $VNWNV only with save, the output always resumed, baud moves, and the failures."""

import pytest

from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import BadRequest, DeviceRefused, Link, NoAnswer, SetupRequest
from orientbridge.protocols.vectornav import encode_ascii
from orientbridge.protocols.vectornav.setup import VectorNavSetup, async_output_for
from orientbridge.setup import run_setup, setup

URL = "imusim://vectornav?rate=50&speed=max"


def test_the_commands_are_the_manuals_sentences():
    # VN-200 UM004 §4.4 / VN-100 UM001 §5.1 examples, checksums as printed
    assert encode_ascii("VNRRG", ["5"]) == b"$VNRRG,5*46\r\n"
    assert encode_ascii("VNWRG", ["5", "9600"]) == b"$VNWRG,5,9600*60\r\n"
    assert encode_ascii("VNWNV", []) == b"$VNWNV*57\r\n"
    assert encode_ascii("VNWRG", ["06", "0"]) == b"$VNWRG,06,0*6C\r\n"
    assert async_output_for(("quaternion",)) == 2 and async_output_for(("euler", "gyro")) == 14


def test_setup_rate_200_on_a_50_hz_unit_streams_200_samples_a_second(clock):
    report = setup(URL, "vectornav", rate=200)
    assert report.rate == 200 and report.outputs == ("quaternion", "accel", "gyro", "mag")
    # pause, read ADOR, write ADOF, resume
    assert report.round_trips == 4
    assert report.measured_rate == pytest.approx(200, rel=1e-6)
    assert not report.saved
    # three answers 1 ms each before the resume reaches the unit; the new rate's first line one
    # period (5 ms) after it
    assert report.first_sample_s == pytest.approx(0.003 + 0.005, abs=2e-4)


def test_outputs_change_the_sentence_and_the_query_reads_back_what_was_set():
    port = open_port(URL)
    link = Link(port, get_parser("vectornav"), timeout=0.2)
    run_setup(link, "vectornav", SetupRequest(rate=100, outputs=("euler", "accel")))
    assert port.device.registers[6] == 14 and port.device.registers[7] == 100
    assert not port.device.paused  # resumed
    samples = [s for _, s in link.watch(0.2)]
    assert len(samples) >= 15 and all(s.euler is not None for s in samples)
    config = run_setup(link, "vectornav", SetupRequest(query=True)).config
    assert config.rate == 100 and config.outputs == ("euler", "accel", "gyro", "mag")
    assert config.model == "VN-100T-CR" and config.firmware == "2.1.0.0"
    assert config.baud == 115200 and not port.device.paused
    assert port.device.saves == 0


def test_save_writes_settings_and_only_then():
    port = open_port(URL)
    link = Link(port, get_parser("vectornav"), timeout=0.2)
    run_setup(link, "vectornav", SetupRequest(rate=20))
    assert port.device.saves == 0
    report = run_setup(link, "vectornav", SetupRequest(rate=20, save=True))
    assert report.saved and port.device.saves == 1 and port.device.saved[7] == 20


def test_a_rate_the_unit_cannot_do_becomes_the_nearest_said_in_one_line():
    report = setup(URL, "vectornav", rate=150)
    assert report.rate == 200
    assert report.notes[0].startswith("vectornav cannot send at 150 Hz; set 200 Hz")


def test_quaternion_and_euler_together_are_refused_before_a_byte():
    with pytest.raises(BadRequest, match="one sentence"):
        setup(URL, "vectornav", outputs="quaternion,euler")
    with pytest.raises(BadRequest, match="no output temp; it can send: quaternion, euler"):
        setup(URL, "vectornav", outputs="quaternion,temp")


def test_baud_moves_and_the_unit_is_heard_there():
    port = open_port(URL, baudrate=115200)
    link = Link(port, get_parser("vectornav"), timeout=0.2)
    report = run_setup(link, "vectornav", SetupRequest(baud=921600, query=True))
    assert port.baudrate == 921600 and port.device.baud == 921600
    assert report.config.baud == 921600


def test_a_refusal_is_decoded_and_the_output_still_resumed():
    port = open_port(URL)
    link = Link(port, get_parser("vectornav"), timeout=0.2)
    family = VectorNavSetup(link)
    family._pause()
    with pytest.raises(DeviceRefused, match=r"error 7 \(invalid parameter\)"):
        family.write_register(7, 33, "the output rate")
    family.finish()
    assert not port.device.paused


def test_a_silent_port_is_a_clear_error_after_bounded_tries():
    port = open_port("imusim://vectornav?rate=50&speed=max", baudrate=9600)
    port.device.set_baud(115200, 0.0)  # the unit talks at 115200, the port listens at 9600
    link = Link(port, get_parser("vectornav"), timeout=0.05, retries=1)
    with pytest.raises(NoAnswer, match=r"\$VNASY,0 .* after 2 tries"):
        run_setup(link, "vectornav", SetupRequest(rate=100))
    assert port.baudrate == 9600  # left as found
