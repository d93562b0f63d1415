"""The set-up front (`orientbridge.setup`, `protocols.setups`) on a toy family: the rules every
family gets from it (nearest rate, refusals before a byte, bounded retries with the port left as
found, baud moves checked or put back, no store without save, finish always, recordings)."""

import time

import pytest

from orientbridge.ports import open_port
from orientbridge.ports.urlhandlers.protocol_replay import make_replay_url
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import (
    BadRequest,
    BaudNotHeard,
    Link,
    NoAnswer,
    SetupRequest,
    check_outputs,
    nearest,
)
from orientbridge.setup import PortUnavailable, run_setup, setup
from tests.setup.toy import ToyDevice

URL = "imusim://io-setup?rate=50&speed=max"


def test_a_new_rate_is_set_and_seen_in_the_stream(toy, clock):
    report = setup(URL, "io-setup", rate=200)
    assert report.rate == 200 and report.notes == []
    assert report.round_trips == 3  # C, R, M
    assert report.measured_rate == pytest.approx(200, rel=1e-6)
    # C at t~0, R and M each written as the previous answer comes (2 ms later); the stream
    # resumes 2 ms after M, its first frame one period (5 ms) after that
    assert report.first_sample_s == pytest.approx(2 * 0.002 + 0.002 + 0.005, abs=1e-3)
    assert not report.saved and ToyDevice.last.nvm_writes == 0


def test_a_rate_the_device_cannot_do_becomes_the_nearest_said_in_one_line(toy):
    report = setup(URL, "io-setup", rate=140)
    assert report.rate == 100
    (note,) = report.notes
    assert note == (
        "io-setup cannot send at 140 Hz; set 100 Hz, the nearest rate it can "
        "(it can: 10, 20, 50, 100, 200 Hz)"
    )
    assert nearest(150, (100, 200)) == 200  # a tie goes up


def test_an_output_the_device_does_not_have_is_refused_with_its_list_before_opening(toy):
    with pytest.raises(BadRequest, match="no output mag; it can send: quaternion, time"):
        setup("imusim://io-setup?silent=1", "io-setup", outputs="quaternion,mag")
    with pytest.raises(BadRequest, match="unknown output speed; outputs are: quaternion, euler"):
        check_outputs("quaternion,speed")
    with pytest.raises(BadRequest, match="needs quaternion or euler"):
        setup(URL, "io-setup", outputs="time")
    assert check_outputs(" time,Quaternion,time") == ("quaternion", "time")


def test_a_silent_device_gets_bounded_tries_then_a_clear_error(toy):
    start = time.monotonic()
    with pytest.raises(NoAnswer, match=r"no answer to C after 2 tries \(0.05 s each\)"):
        setup("imusim://io-setup?rate=50&speed=max&silent=1", "io-setup", rate=200, timeout=0.05)
    assert time.monotonic() - start < 5  # bounded (generous: loaded machines)
    device = ToyDevice.last
    assert device.host_bytes == 2 * len(b"C\n")  # exactly the tries, nothing after


def test_the_port_is_left_at_its_baud_rate_when_the_device_fails(toy):
    port = open_port("imusim://io-setup?rate=50&speed=max&silent=1", baudrate=115200)
    link = Link(port, get_parser("io-setup"), timeout=0.05, retries=0)
    with pytest.raises(NoAnswer):
        run_setup(link, "io-setup", SetupRequest(rate=100))
    assert port.baudrate == 115200


def test_a_baud_move_is_checked_at_the_new_rate(toy):
    report = setup(URL, "io-setup", baud=230400, query=True)
    assert report.baud == 230400 and report.config.baud == 230400
    assert ToyDevice.last.current_baud == 230400


def test_a_device_that_stays_put_is_found_again_at_the_old_rate(toy):
    port = open_port(URL + "&baud=stay", baudrate=115200)
    link = Link(port, get_parser("io-setup"), timeout=0.05, retries=0)
    with pytest.raises(BaudNotHeard, match="not heard at 9600 baud; it still answers at 115200"):
        run_setup(link, "io-setup", SetupRequest(baud=9600))
    assert port.baudrate == 115200


def test_a_device_lost_at_the_new_rate_is_told_to_go_back(toy):
    port = open_port(URL + "&baud=lost", baudrate=115200)
    link = Link(port, get_parser("io-setup"), timeout=0.05, retries=0)
    with pytest.raises(BaudNotHeard, match="neither at 9600 nor at 115200"):
        run_setup(link, "io-setup", SetupRequest(baud=9600))
    assert port.baudrate == 115200
    assert link.bytes_out > len(b"B 9600\nQ\nQ\n")  # the revert was sent at 9600


def test_a_baud_rate_the_family_cannot_do_is_refused(toy):
    with pytest.raises(BadRequest, match="cannot run at 57600 baud; it can: 9600, 115200, 230400"):
        setup(URL, "io-setup", baud=57600)


def test_nothing_is_stored_unless_saved(toy):
    setup(URL, "io-setup", rate=20)
    assert ToyDevice.last.nvm_writes == 0
    report = setup(URL, "io-setup", rate=20, save=True)
    assert report.saved and ToyDevice.last.nvm_writes == 1


def test_ctrl_c_in_the_middle_still_leaves_the_device_measuring(toy):
    port = open_port(URL)

    def interrupt_at_rate(data):
        if data.startswith(b"R"):
            raise KeyboardInterrupt

    link = Link(port, get_parser("io-setup"), on_tx=interrupt_at_rate, timeout=0.1)
    with pytest.raises(KeyboardInterrupt):
        run_setup(link, "io-setup", SetupRequest(rate=100))
    device = ToyDevice.last
    assert not device.config_mode and device.stream_rates() == {"data": 100.0}  # R went out


def test_a_device_refusal_ends_the_setup_and_still_finishes(toy):
    from tests.setup.toy import ToySetup

    class Stubborn(ToySetup):
        @classmethod
        def nearest_rate(cls, hz):
            return hz  # lets 33 Hz through, which the device refuses

    port = open_port(URL)
    link = Link(port, get_parser("io-setup"), timeout=0.1)
    toy.setup_class = Stubborn
    try:
        with pytest.raises(Exception, match="refused 'R 33': ERR 7"):
            run_setup(link, "io-setup", SetupRequest(rate=33))
    finally:
        toy.setup_class = ToySetup
    assert not ToyDevice.last.config_mode


def test_a_port_that_does_not_open_is_said(toy):
    with pytest.raises(PortUnavailable, match="cannot open /nonexistent/tty"):
        setup("/nonexistent/tty", "io-setup", rate=100)


def test_a_protocol_without_a_setup_part_says_which_have_one(toy):
    with pytest.raises(BadRequest, match=r"bno08x-rvc cannot be set up: .*that can: .*io-setup"):
        setup(URL, "bno08x-rvc", rate=100)


def test_a_recorded_conversation_replays_as_a_regression_test(toy, tmp_path):
    path = tmp_path / "toy.oblog"
    first = setup(URL, "io-setup", rate=200, query=True, record=path)
    port = open_port(make_replay_url(path, tx_timeout=0.2))
    link = Link(port, get_parser("io-setup"), timeout=0.5)
    again = run_setup(link, "io-setup", SetupRequest(rate=200, query=True))
    assert port.stats["tx_mismatches"] == 0 and port.stats["tx_matched"] > 0
    assert (again.rate, again.config, again.round_trips) == (first.rate, first.config, 4)
    assert again.first_sample_s == pytest.approx(first.first_sample_s, abs=1e-6)


def test_a_signal_during_finish_waits_until_the_device_is_measuring(toy):
    import os
    import signal

    port = open_port(URL)

    def signal_at_measure(data):
        if data.startswith(b"M"):
            os.kill(os.getpid(), signal.SIGINT)  # arrives while finish waits for "OK M"

    link = Link(port, get_parser("io-setup"), on_tx=signal_at_measure, timeout=0.1)
    with pytest.raises(KeyboardInterrupt):
        run_setup(link, "io-setup", SetupRequest(rate=100))
    device = ToyDevice.last
    assert not device.config_mode and link.round_trips == 3  # "OK M" was waited for
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
