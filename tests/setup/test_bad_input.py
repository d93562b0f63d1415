"""Bad input, for every family with a set-up part (issue 14, "Bad input and safety"): an output
the device does not have is refused with the list it has, before the port is opened; a rate it
cannot do becomes the nearest one it can, said in one line; a device that sends nothing at all
gets a clear error after its bounded tries (exit 4 on the command line), whatever the family;
a baud rate the port cannot reach is put back and said."""

import pytest

from orientbridge.cli import main
from orientbridge.ports import open_port
from orientbridge.ports.urlhandlers import protocol_imusim
from orientbridge.protocols import get_parser, get_protocol
from orientbridge.protocols.setups import (
    OUTPUTS,
    BadRequest,
    BaudNotHeard,
    Link,
    NoAnswer,
    SetupRequest,
    format_rate,
)
from orientbridge.setup import configurable_protocols, run_setup, setup, setup_class

FAMILIES = configurable_protocols()
#: a rate off a family's list (the families whose devices pick the rate themselves have none)
OFF_LIST = (333.0, 7.0, 150.0)


def test_every_family_with_a_set_up_part_is_here():
    assert set(FAMILIES) >= {"xsens", "vectornav", "witmotion", "um7", "mip", "mavlink",
                             "bno055", "bno08x-shtp", "text", "mpu6050-dmp"}  # fmt: skip


@pytest.fixture
def silent(tmp_path):
    """A port that opens and takes writes but never sends a byte (a device not there)."""
    empty = tmp_path / "silent.bin"
    empty.write_bytes(b"")
    return f"replay://{empty}?speed=max"


@pytest.mark.parametrize(
    "protocol", [p for p in FAMILIES if set(setup_class(p).outputs) < set(OUTPUTS)]
)
def test_an_output_the_device_has_not_is_refused_with_its_list(protocol):
    family = setup_class(protocol)
    missing = next(o for o in OUTPUTS if o not in family.outputs)
    orientation = "quaternion" if "quaternion" in family.outputs else "euler"
    with pytest.raises(BadRequest) as refused:  # before any port is opened
        setup("replay:///no/such/port.bin", protocol, outputs=f"{orientation},{missing}")
    assert str(refused.value) == (
        f"{protocol} has no output {missing}; it can send: {', '.join(family.outputs)}"
    )


def _off_list(protocol):
    family = setup_class(protocol)
    return next(
        (hz for hz in OFF_LIST if format_rate(family.nearest_rate(hz)) != format_rate(hz)), None
    )


@pytest.mark.parametrize(
    "protocol", [p for p in FAMILIES if _off_list(p) is not None and setup_class(p).streams]
)
def test_a_rate_the_device_cannot_do_is_the_nearest_said_in_one_line(protocol):
    asked = _off_list(protocol)
    near = setup_class(protocol).nearest_rate(asked)
    report = setup(f"imusim://{protocol}?rate=50&speed=max", protocol, rate=asked)
    assert report.rate == pytest.approx(near)
    said = [n for n in report.notes if "the nearest rate it can" in n]
    assert said == [n for n in report.notes if "cannot send at" in n]
    assert len(said) == 1 and said[0].startswith(
        f"{protocol} cannot send at {format_rate(asked)}; set {format_rate(near)}, the nearest"
    )


@pytest.mark.parametrize("protocol", FAMILIES)
def test_a_device_that_sends_nothing_is_no_answer_after_its_tries(protocol, silent):
    ask = {"query": True} if protocol == "bno055" else {"rate": 50}  # the BNO055 is polled
    with pytest.raises(NoAnswer, match="after 2 tries"):
        setup(silent, protocol, timeout=0.05, retries=1, **ask)


def test_on_the_command_line_it_exits_4_and_says_what_to_try(silent, capsys):
    argv = ["setup", "--port", silent, "--protocol", "vectornav", "--rate", "50"]
    assert main([*argv, "--timeout", "0.05", "--retries", "1"]) == 4
    err = capsys.readouterr().err
    assert "no answer to $VNASY,0" in err and "--port-baud auto finds it" in err


@pytest.mark.parametrize("protocol", [p for p in FAMILIES if setup_class(p).bauds])
def test_a_baud_the_port_cannot_hear_is_put_back_and_said(protocol, monkeypatch):
    """The device moves, but the adapter cannot talk at the new rate (a clock it cannot make):
    the port goes back to the rate it was found at and the error says where the device may be,
    also when the family's last command (a resume) then goes unanswered."""
    old = get_protocol(protocol).default_baud
    new = next(b for b in (230400, 460800, 57600) if b in setup_class(protocol).bauds and b != old)
    heard = protocol_imusim.Serial._mismatched
    monkeypatch.setattr(
        protocol_imusim.Serial,
        "_mismatched",
        lambda port, t: port._baudrate == new or heard(port, t),
    )
    port = open_port(f"imusim://{protocol}?rate=50&speed=max", baudrate=old)
    link = Link(port, get_parser(protocol), timeout=0.05, retries=1)
    with pytest.raises(BaudNotHeard, match=f"heard neither at {new} nor at {old} baud"):
        run_setup(link, protocol, SetupRequest(baud=new, save=protocol == "xsens"))
    assert port.baudrate == old
    port.close()


STREAMING = [p for p in FAMILIES if p not in ("bno055", "bno08x-shtp")]  # these stream unasked


@pytest.mark.parametrize("protocol", STREAMING)
def test_ctrl_c_at_the_first_command_leaves_the_device_streaming(protocol):
    """Ctrl-C right after the first command went out (a pause, an idle, GoToConfig, not yet
    answered): the family's last step still puts the device back to streaming."""

    pressed = []

    def interrupt(_data):  # one Ctrl-C, as the first command's bytes have gone out
        if not pressed:
            pressed.append(True)
            raise KeyboardInterrupt

    family = setup_class(protocol)
    port = open_port(
        f"imusim://{protocol}?rate=50&speed=max", baudrate=get_protocol(protocol).default_baud
    )
    link = Link(
        port, get_parser(protocol), timeout=family.timeout, retries=family.retries, on_tx=interrupt
    )
    with pytest.raises(KeyboardInterrupt):
        run_setup(link, protocol, SetupRequest(rate=100))
    assert len(link.watch(0.3)) >= 10  # 50 Hz: about 15 samples in 0.3 s
    port.close()
