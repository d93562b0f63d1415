"""Setting a UM7 up (`protocols.um7.setup`) against the simulated UM7 (`protocols.um7.sim`):
the datasheet's packets, COMMAND_COMPLETE / COMMAND_FAILED, broadcast rates and content that
change, FLASH_COMMIT only with save, baud moves, and the front's failure modes."""

import numpy as np
import pytest

from orientbridge.imusim import SimulatedImu
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import DeviceRefused, Link, NoAnswer, SetupRequest
from orientbridge.protocols.um7 import encode_packet
from orientbridge.protocols.um7.parser import (
    CREG_COM_RATES5,
    FLASH_COMMIT,
    GET_FW_REVISION,
    read_request,
    split_packets,
)
from orientbridge.protocols.um7.setup import UM7Setup, rates_of, with_rates
from orientbridge.protocols.um7.sim import SimulatedUM7
from orientbridge.setup import run_setup, setup

URL = "imusim://um7?rate=50&speed=max"


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def test_the_packets_are_the_datasheet_ones():
    # UM7 datasheet p.38: the GET_FW_REVISION request
    assert encode_packet(GET_FW_REVISION) == h("73 6E 70 00 AA 01 FB")
    # built from the datasheet's layout (sums recomputed here by hand: 0x73+0x6E+0x70 = 0x151)
    assert encode_packet(FLASH_COMMIT) == h("73 6E 70 00 AB 01 FC")
    assert read_request(0x01, 7) == h("73 6E 70 5C 01 01 AE")  # batch read of RATES1..7
    assert encode_packet(CREG_COM_RATES5, bytes([100, 0, 0, 0])) == h(
        "73 6E 70 80 05 64 00 00 00 02 3A"
    )
    (packet,) = split_packets(b"\x00sn" + h("73 6E 70 01 05 01 57") + b"sn")
    assert (packet.pt, packet.address, packet.failed, packet.data) == (1, 5, True, b"")


def _device(rate=50):
    truth = SimulatedImu("um7", rate=rate, motion="tumble", seed=1).samples_at
    return SimulatedUM7(truth, rate=rate)


def _answers(device, data, t):
    device.write(data, t)
    out = []
    while device._replies:
        out.append(device.pop())
    return [d for _, d in out if not d.startswith(b"snp\xcc\x6d")]  # not the broadcasts


def test_the_device_answers_writes_reads_and_commands_as_the_datasheet_says():
    device = _device()
    device.pop()  # the first broadcast, at t = 0
    # write RATES5: quaternion 100 Hz -> COMMAND_COMPLETE for register 5
    assert _answers(device, h("73 6E 70 80 05 64 00 00 00 02 3A"), 0.01) == [
        h("73 6E 70 00 05 01 56")
    ]
    assert device.stream_rates() == {"quaternion": 100}
    (reply,) = _answers(device, read_request(CREG_COM_RATES5), 0.02)
    assert reply == h("73 6E 70 80 05 64 00 00 00 02 3A")  # the register as written
    (reply,) = _answers(device, encode_packet(0xB7), 0.03)  # no such command
    assert reply == h("73 6E 70 01 B7 02 09")  # COMMAND_FAILED, CF bit set
    bad = bytearray(read_request(CREG_COM_RATES5))
    bad[-1] ^= 1
    assert _answers(device, bytes(bad), 0.04) == []  # a wrong sum: silence
    assert device.nvm_writes == 0
    assert _answers(device, encode_packet(FLASH_COMMIT), 0.05) == [encode_packet(FLASH_COMMIT)]
    assert device.nvm_writes == 1 and device.flash[CREG_COM_RATES5] == 100 << 24


def test_a_rate_change_takes_effect_at_once_on_the_device_clock():
    device = _device(rate=50)
    times = [device.pop()[0] for _ in range(3)]  # 0, 0.02, 0.04
    device.write(encode_packet(CREG_COM_RATES5, bytes([200, 0, 0, 0])), 0.05)
    device.pop()  # COMMAND_COMPLETE
    after = [device.pop()[0] for _ in range(4)]
    assert times == pytest.approx([0, 0.02, 0.04])
    assert after == pytest.approx([0.05 + (k + 1) / 200 for k in range(4)])


def test_setup_rate_200_on_a_50_hz_um7_streams_200_samples_a_second(clock):
    report = setup(URL, "um7", rate=200)
    assert report.rate == 200 and report.outputs == ("quaternion", "time")
    assert report.round_trips == 2  # one batch read, one batch write
    assert report.measured_rate == pytest.approx(200, rel=1e-6)
    # read at ~0, answered 1 ms later; write at 1 ms, answered at 2 ms; the new rate's first
    # broadcast one period (5 ms) after the write reached the device
    assert report.first_sample_s == pytest.approx(0.001 + 0.005, abs=1e-4)
    assert not report.saved


def test_content_changes_and_the_query_reads_back_what_was_set():
    port = open_port(URL)
    link = Link(port, get_parser("um7"), timeout=0.2)
    request = SetupRequest(rate=20, outputs=("euler", "gyro", "temp"))
    run_setup(link, "um7", request)
    device = port.device
    assert device.stream_rates() == {"euler": 20, "gyro": 20, "temp": 20}
    samples = [s for _, s in link.watch(0.5)]
    assert samples and all(s.euler is not None and s.gyro is not None for s in samples)
    assert all(s.temp_c == pytest.approx(25.0) for s in samples)
    query = run_setup(link, "um7", SetupRequest(query=True)).config
    assert query.rate == 20 and query.outputs == ("euler", "gyro", "temp", "time")
    assert query.baud == 115200 and query.firmware == "USIM"
    assert device.nvm_writes == 0


def test_save_commits_to_flash_and_only_then():
    port = open_port(URL)
    link = Link(port, get_parser("um7"), timeout=0.2)
    run_setup(link, "um7", SetupRequest(rate=100))
    assert port.device.nvm_writes == 0
    report = run_setup(link, "um7", SetupRequest(rate=100, save=True))
    assert report.saved and port.device.nvm_writes == 1
    assert rates_of(port.device.flash)["quaternion"] == 100


def test_a_rate_above_255_becomes_255_said_in_one_line():
    report = setup(URL, "um7", rate=1000)
    assert report.rate == 255
    assert report.notes == [
        "um7 cannot send at 1000 Hz; set 255 Hz, the nearest rate it can "
        "(it can: 1 to 255 Hz in whole hertz)"
    ]


def test_baud_moves_and_the_device_is_heard_there():
    port = open_port(URL, baudrate=115200)
    link = Link(port, get_parser("um7"), timeout=0.2)
    report = run_setup(link, "um7", SetupRequest(baud=921600, query=True))
    assert port.baudrate == 921600 and port.device.baud == 921600
    assert report.config.baud == 921600


def test_a_device_at_another_baud_is_not_heard_and_the_port_stays_as_found():
    port = open_port(URL, baudrate=9600)
    link = Link(port, get_parser("um7"), timeout=0.05, retries=1)
    with pytest.raises(NoAnswer, match="no answer to a read of 8 registers after 2 tries"):
        run_setup(link, "um7", SetupRequest(rate=100))
    assert port.baudrate == 9600 and port.device.stream_rates() == {"quaternion": 50}


def test_command_failed_is_a_refusal():
    port = open_port(URL)
    family = UM7Setup(Link(port, get_parser("um7"), timeout=0.2))
    with pytest.raises(DeviceRefused, match="COMMAND_FAILED to the write of register 0x99"):
        family.write(0x99, [0])


def test_register_fields_keep_their_neighbours():
    regs = dict.fromkeys(range(9), 0)
    regs[CREG_COM_RATES5] = 0x000A0B0C  # Euler 10, position 11, velocity 12
    regs[4] = 0x55  # all processed at 85 Hz
    assert rates_of(regs)["gyro"] == 85
    new = with_rates(regs, {"quaternion": 200, "euler": 0})
    assert new[CREG_COM_RATES5] == 0xC8000B0C and new[4] == 0


def test_stream_setup_streams_the_new_rate(capsys):
    from orientbridge.cli import main

    argv = ["stream", "--port", URL, "--protocol", "um7", "--setup", "rate=125"]
    assert main([*argv, "--count", "30", "--format", "jsonl"]) == 0
    out = capsys.readouterr().out
    import json

    t = [json.loads(line)["t"] for line in out.splitlines()]
    assert np.allclose(np.diff(t), 1 / 125, atol=1e-6)
