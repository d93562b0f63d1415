"""Setting a WitMotion up (`protocols.witmotion.setup`) against the simulated unit
(`protocols.witmotion.sim`): unlock, RSW, RRATE, BAUD, save. No write is ever answered, so the
set-up reads the registers back and watches the stream change; a locked or deaf unit is found
out by the stream."""

import json
from pathlib import Path

import numpy as np
import pytest
from serial import SerialException

from orientbridge.cli import main
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.setups import (
    BaudNotHeard,
    DeviceRefused,
    Link,
    NoAnswer,
    SetupReport,
    SetupRequest,
)
from orientbridge.protocols.witmotion.parser import QUAT
from orientbridge.protocols.witmotion.registers import (
    BAUD,
    RRATE,
    RSW,
    read_reply,
    read_request,
    unlock,
    write,
)
from orientbridge.protocols.witmotion.setup import WitMotionSetup, outputs_of, rsw_of
from orientbridge.protocols.witmotion.sim import packet
from orientbridge.setup import run_setup, setup

URL = "imusim://witmotion?speed=max"  # as from the factory: angles at 10 Hz, 9600 baud


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def test_the_commands_are_the_protocol_documents_ones():
    assert unlock() == h("FF AA 69 88 B5")  # WIT standard protocol: unlock
    assert write(0x00, 0) == h("FF AA 00 00 00")  # save
    assert write(RRATE, 0x09) == h("FF AA 03 09 00")  # 100 Hz (HWT905-TTL datasheet p.19)
    assert write(RSW, rsw_of(("accel", "gyro", "euler", "mag", "quaternion"))) == h(
        "FF AA 02 1E 02"
    )
    assert read_request(RSW) == h("FF AA 27 02 00")
    reply = packet(0x5F, (0x1E, 6, 2, 0))  # RSW 0x1E, RRATE 10 Hz, BAUD 9600, AXOFFSET 0
    assert reply == h("55 5F 1E 00 06 00 02 00 00 00 DA")
    assert read_reply(b"\x55\x51" + reply) == (0x1E, 6, 2, 0)
    assert outputs_of(0x1E) == ("euler", "accel", "gyro", "mag", "temp")


CAPTURE = Path(__file__).parents[2] / "firmware_protocols" / "witmotion" / "captures"


def _types(data: bytes) -> list[int]:
    """The packet types in ``data`` (whole packets with good sums, from its first 0x55)."""
    out, i = [], data.find(b"\x55")
    while i >= 0 and i + 11 <= len(data):
        assert sum(data[i : i + 10]) & 0xFF == data[i + 10]
        out.append(data[i + 1])
        i += 11
    return out


def _drain(device, until: float) -> list[tuple[float, bytes]]:
    out = []
    while device.next_time() is not None and device.next_time() <= until:
        out.append(device.pop())
    return out


def test_imusim_witmotion_is_a_factory_fresh_unit():
    """As it ships (WT901 / HWT905-TTL datasheets: RSW 0x001E, 10 Hz, 9600 baud): accel, gyro,
    angle and mag packets each cycle, in the order a real HWT905-TTL sends them, no 0x59
    quaternion until the host unlocks and writes RSW; stored only by a save."""
    port = open_port("imusim://witmotion?speed=max", baudrate=9600)
    try:
        device = port.device
        assert device.stream_rates() == {"data": 10.0} and device.baud_at(0.0) == 9600
        assert (device.registers[RSW], device.registers[RRATE]) == (0x001E, 0x06)
    finally:
        port.close()
    real = _types((CAPTURE / "hwt905_4frames.bin").read_bytes())
    assert real == [0x51, 0x52, 0x53, 0x54]
    cycles = _drain(device, 0.95)
    assert [t for t, _ in cycles] == pytest.approx([k / 10 for k in range(10)])
    assert all(_types(frame) == real for _, frame in cycles)
    samples = get_parser("witmotion").feed(b"".join(f for _, f in cycles), t_ns=0)
    assert len(samples) == 10 and all(s.euler_seq == "ZYX" for s in samples)  # from 0x53
    # the quaternion bit without an unlock: dropped, as a real unit drops it
    device.write(write(RSW, 0x021E), now=1.0)
    assert all(QUAT not in _types(f) for _, f in _drain(device, 1.95))
    # unlock, then FF AA 02 1E 02: the 0x59 packet rides last in each cycle, in RAM only
    device.write(unlock() + h("FF AA 02 1E 02"), now=2.0)
    after = _drain(device, 2.95)
    assert all(_types(f) == [*real, QUAT] for _, f in after)
    assert device.flash[RSW] == 0x001E and device.nvm_writes == 0
    device.write(write(0x00, 0), now=3.0)  # save (within the unlock's 10 s)
    assert device.flash[RSW] == 0x021E and device.nvm_writes == 1


def test_a_port_at_another_baud_hears_no_packets():
    port = open_port("imusim://witmotion?speed=max&duration=1", baudrate=115200)
    try:
        assert get_parser("witmotion").feed(port.read(400), t_ns=0) == []
    finally:
        port.close()
    # a unit set to 115200 earlier (as several HWT/USB models ship) is heard there
    port = open_port("imusim://witmotion?speed=max&duration=1&baud=115200", baudrate=115200)
    try:
        assert len(get_parser("witmotion").feed(port.read(440), t_ns=0)) == 10
        assert port.device.registers[BAUD] == 6  # the BAUD code of 115200
    finally:
        port.close()
    with pytest.raises(SerialException, match="baud=1000: use one of 4800, 9600"):
        open_port("imusim://witmotion?baud=1000")


def test_orientbridge_setup_turns_the_quaternion_on_and_saves_it(capsys):
    argv = ["setup", "--port", URL, "--protocol", "witmotion"]
    outputs = "quaternion,accel,gyro,mag"
    assert main([*argv, "--outputs", outputs, "--save"]) == 0
    assert "saved" in capsys.readouterr().err
    port, link = _link()
    report = run_setup(
        link, "witmotion", SetupRequest(outputs=tuple(outputs.split(",")), save=True)
    )
    device = port.device
    assert report.outputs == ("quaternion", "accel", "gyro", "mag", "temp") and report.saved
    assert device.registers[RSW] == device.flash[RSW] == 0x0216 and device.nvm_writes == 1
    samples = [s for _, s in link.watch(0.5)]
    assert samples and all(s.euler is None and s.mag is not None for s in samples)  # 0x59 only


def _link(url=URL, baud=9600, **kwargs):
    port = open_port(url, baudrate=baud)
    return port, Link(port, get_parser("witmotion"), timeout=0.2, **kwargs)


def test_a_factory_unit_gets_its_quaternion_at_100_hz_seen_in_the_stream(clock):
    port, link = _link()
    request = SetupRequest(rate=100, outputs=("quaternion", "time"))
    report = run_setup(link, "witmotion", request)
    assert report.rate == 100 and report.outputs == ("quaternion", "time")
    assert report.measured_rate == pytest.approx(100)
    device = port.device
    assert device.registers[RSW] == 0x0201 and device.nvm_writes == 0
    samples = [s for _, s in link.watch(0.2)]
    assert samples and all(s.euler is None and s.device_t is not None for s in samples)
    # 2 packets x 11 bytes at 100 Hz do not fit 9600 baud: said
    assert report.notes == [
        "witmotion: 2 packets at 100 Hz need about 22000 baud, more than the 9600 the unit "
        "talks at: it will send fewer; raise --baud"
    ]


def test_stream_setup_on_the_factory_unit(capsys):
    argv = ["stream", "--port", URL, "--protocol", "witmotion", "--setup", "rate=50"]
    assert main([*argv, "--count", "30", "--format", "jsonl"]) == 0
    out, err = capsys.readouterr()
    assert "set up: witmotion: rate 50 Hz" in err
    t = [json.loads(line)["t"] for line in out.splitlines()]
    assert np.allclose(np.diff(t), 1 / 50, atol=1e-6)


def test_save_stores_and_the_query_reads_back():
    port, link = _link()
    run_setup(link, "witmotion", SetupRequest(rate=20, outputs=("euler", "accel"), save=True))
    device = port.device
    assert device.nvm_writes == 1 and device.flash[RSW] == 0x000A
    config = run_setup(link, "witmotion", SetupRequest(query=True)).config
    assert (config.rate, config.outputs, config.baud) == (20, ("euler", "accel", "temp"), 9600)


def test_a_rate_not_in_the_code_list_is_the_nearest_said_in_one_line():
    report = setup(URL, "witmotion", rate=150)
    assert report.rate == 200
    assert report.notes[0].startswith("witmotion cannot send at 150 Hz; set 200 Hz")


def test_baud_moves_at_once_and_the_unit_is_heard_there():
    port, link = _link()
    report = run_setup(link, "witmotion", SetupRequest(baud=115200, rate=200))
    assert port.baudrate == 115200 and port.device.baud == 115200
    assert report.baud == 115200 and report.measured_rate == pytest.approx(200)
    assert port.device.nvm_writes == 0  # not saved: back to 9600 at power-off


def test_a_locked_unit_is_found_out(monkeypatch):
    from orientbridge.protocols.witmotion import sim

    monkeypatch.setattr(sim, "UNLOCK_S", -1.0)  # every write lands after the window
    with pytest.raises(DeviceRefused, match=r"RRATE reads back 0x06, not 0x09 \(locked\?\)"):
        setup(URL, "witmotion", rate=100)


def test_a_unit_without_register_reads_is_confirmed_from_the_stream_alone(monkeypatch):
    from orientbridge.protocols.witmotion import sim

    monkeypatch.setattr(sim, "READADDR", -1)  # the unit ignores FF AA 27
    report = setup(URL, "witmotion", rate=50)
    assert report.rate == 50 and report.measured_rate == pytest.approx(50)
    with pytest.raises(NoAnswer, match="older units cannot be asked"):
        setup(URL, "witmotion", query=True, timeout=0.05, retries=0)


def test_a_stream_that_never_changes_is_a_refusal(monkeypatch):
    from orientbridge.protocols.witmotion import sim

    monkeypatch.setattr(sim, "READADDR", -1)
    monkeypatch.setattr(sim, "UNLOCK_S", -1.0)
    with pytest.raises(DeviceRefused, match="the stream did not change to 100 Hz"):
        setup(URL, "witmotion", rate=100, timeout=0.05, retries=0)


def test_a_baud_the_adapter_cannot_hear_is_put_back(monkeypatch):
    from orientbridge.protocols.witmotion import sim

    monkeypatch.setattr(sim, "BAUD_OF_CODE", {**sim.BAUD_OF_CODE, 7: 250000})  # a wrong clock
    port, link = _link()
    with pytest.raises(BaudNotHeard, match="neither at 230400 nor at 9600"):
        run_setup(link, "witmotion", SetupRequest(baud=230400))
    assert port.baudrate == 9600


def test_with_angle_and_quaternion_packets_on_the_rate_is_counted_on_the_quaternions():
    # two samples per cycle (0x53 and 0x59), which a real port may read apart: the set-up
    # watches the quaternion ones, one per cycle
    _port, link = _link()
    family = WitMotionSetup(link)
    request = SetupRequest(rate=50, outputs=("quaternion", "euler"))
    family.apply(request, SetupReport("witmotion", request))
    select = family.stream_filter()
    seen = [s for _, s in link.watch(0.5)]
    kept = [s for s in seen if select(s)]
    assert kept and len(seen) == 2 * len(kept) and all(s.euler is None for s in kept)
    factory = WitMotionSetup(_link()[1])
    factory.apply(SetupRequest(rate=20), SetupReport("witmotion", SetupRequest(rate=20)))
    assert factory.stream_filter() is None  # angles only: every sample counts
