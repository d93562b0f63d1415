"""Setting a MIP unit up (`protocols.mip.setup`) against the simulated GX5-25 (`protocols.mip
.sim`): the DCP manual's command and ACK packets, a rate and content that change, save only with
--save, always resumed, NACKs decoded, baud moves."""

import pytest

from orientbridge.imusim import SimulatedImu
from orientbridge.ports import open_port
from orientbridge.protocols import get_parser
from orientbridge.protocols.mip import commands as cmd
from orientbridge.protocols.mip.setup import MipSetup
from orientbridge.protocols.mip.sim import SimulatedMip
from orientbridge.protocols.setups import BadRequest, DeviceRefused, Link, SetupRequest
from orientbridge.setup import run_setup, setup

URL = "imusim://mip?rate=50&speed=max"


def h(text):
    return bytes.fromhex(text)


def replies(device, data, t):
    device.write(data, t)
    out = []
    while device._replies:
        data = device.pop()[1]
        if data[2] in (0x01, 0x0C):  # not the data packets streaming meanwhile
            out.append(data)
    return out


@pytest.mark.parametrize(
    ("command", "ack"),
    [  # 3DM-GX5-45 DCP manual examples (checksums as printed)
        ("75 65 01 02 02 01 E0 C6", "75 65 01 04 04 F1 01 00 D5 6A"),  # Ping
        ("75 65 01 02 02 06 E5 CB", "75 65 01 04 04 F1 06 00 DA 74"),  # Resume
        ("75 65 0C 03 03 30 03 1F 45", "75 65 0C 04 04 F1 30 00 0F 0A"),  # save all settings
        ("75 65 0C 07 07 40 01 00 01 C2 00 F8 DA", "75 65 0C 04 04 F1 40 00 1F 2A"),  # 115200
    ],
)
def test_the_simulated_unit_answers_the_manuals_examples(command, ack):
    truth = SimulatedImu("mip", rate=50).samples_at
    assert replies(SimulatedMip(truth, rate=50), h(command), 0.0) == [h(ack)]


def test_commands_are_the_manuals_bytes():
    assert cmd.command(cmd.PING) == h("75 65 01 02 02 01 E0 C6")
    assert cmd.command(cmd.SET_IDLE) == h("75 65 01 02 02 02 E1 C7")
    assert cmd.command(cmd.DEVICE_SETTINGS, b"\x03") == h("75 65 0C 03 03 30 03 1F 45")


def test_unknown_command_bad_field_and_bad_checksum():
    device = SimulatedMip(SimulatedImu("mip").samples_at)
    (nack,) = replies(device, cmd.command((0x0C, 0x7A)), 0.0)
    assert cmd.split_packets(nack)[0].ack(0x7A) == 1  # unknown command
    bad = cmd.command(cmd.MESSAGE_FORMAT, bytes((1, 0x82, 1, 0x99, 0, 1)))
    (nack,) = replies(device, bad, 0.0)
    assert cmd.split_packets(nack)[0].ack(0x0F) == 3  # no field 0x99 in the filter set
    broken = bytearray(cmd.command(cmd.PING))
    broken[-1] ^= 1
    assert replies(device, bytes(broken) + bytes(range(256)), 0.0) == []  # ignored


def test_setup_rate_200_on_a_50_hz_unit_streams_200_samples_a_second(clock):
    report = setup(URL, "mip", rate=200)
    # the filter set at 200 Hz; the sensor set's factory accel and mag stream on, and are said
    assert report.rate == 200
    assert report.outputs == ("quaternion", "accel", "gyro", "mag", "time")
    # idle, base rate, read both formats, write format, datastream, resume: 1 ms each
    assert report.round_trips == 7
    assert report.measured_rate == pytest.approx(200, rel=1e-6)
    assert report.first_sample_s == pytest.approx(0.007 + 0.005 - 0.001, abs=2e-4)
    assert not report.saved


def test_outputs_change_the_fields_and_the_query_reads_them_back():
    port = open_port(URL)
    link = Link(port, get_parser("mip"), timeout=0.2)
    run_setup(link, "mip", SetupRequest(rate=100, outputs=("euler", "accel", "mag")))
    assert port.device.formats[0x82] == [(0x05, 10), (0x1C, 10)]
    assert port.device.formats[0x80] == [(0x06, 10)]
    samples = [s for _, s in link.watch(0.2)]
    assert len(samples) >= 15 and all(s.euler is not None and s.accel for s in samples)
    config = run_setup(link, "mip", SetupRequest(query=True)).config
    # the query reads back every set: the magnetometer asked for streams in the sensor set
    assert config.rate == 100 and config.outputs == ("euler", "accel", "mag")
    assert config.model == "3DM-GX5-25" and config.baud == 115200
    assert config.firmware == "1.0.00"  # u16 1000 in MicroStrain's X.Y.ZZ
    assert port.device.nvm_writes == 0 and not port.device.idle


def test_outputs_without_mag_quiet_the_sensor_set():
    """The factory stream carries accel and mag in the sensor set: --outputs quaternion leaves
    only what was asked (the unit sends what --outputs lists, nothing more)."""
    port = open_port(URL)
    link = Link(port, get_parser("mip"), timeout=0.2)
    run_setup(link, "mip", SetupRequest(rate=100, outputs=("quaternion",)))
    assert port.device.formats[0x80] == []
    samples = [s for _, s in link.watch(0.2)]
    assert len(samples) >= 15 and all(s.mag is None and s.accel is None for s in samples)
    config = run_setup(link, "mip", SetupRequest(query=True)).config
    assert config.outputs == ("quaternion",)


@pytest.mark.parametrize(
    ("sets", "outputs", "rate"),
    [  # what each factory stream carries (see SimulatedMip): read back, not assumed
        ("filter", ("quaternion", "accel", "gyro", "mag", "time"), 50),
        ("both", ("quaternion", "euler", "accel", "gyro", "mag", "time"), 50),
        ("sensor", ("euler", "accel", "gyro", "mag", "time"), 125),  # the sensor set's rate
    ],
)
def test_the_query_of_a_factory_unit_names_what_it_streams(sets, outputs, rate):
    url = f"imusim://mip?rate=50&sensor_rate=125&sets={sets}&speed=max"
    port = open_port(url)
    link = Link(port, get_parser("mip"), timeout=0.2)
    streamed = {
        name for _, s in link.watch(0.1) for name in ("accel", "gyro", "mag") if getattr(s, name)
    }
    config = run_setup(link, "mip", SetupRequest(query=True)).config
    assert config.outputs == outputs and config.rate == rate
    assert streamed <= set(config.outputs)


def test_save_only_with_save_and_the_nearest_decimation_said():
    port = open_port(URL)
    link = Link(port, get_parser("mip"), timeout=0.2)
    report = run_setup(link, "mip", SetupRequest(rate=300))
    assert report.rate == pytest.approx(1000 / 3) and "decimation 3" in report.notes[0]
    assert port.device.nvm_writes == 0
    assert run_setup(link, "mip", SetupRequest(rate=100, save=True)).saved
    assert port.device.nvm_writes == 1


def test_a_nack_is_decoded_and_the_unit_still_resumed():
    port = open_port(URL)
    link = Link(port, get_parser("mip"), timeout=0.2)
    family = MipSetup(link)
    family._idle()
    with pytest.raises(DeviceRefused, match=r"NACK 3 \(invalid parameter\)"):
        family.write_format(0x82, [(0x99, 1)])
    family.finish()
    assert not port.device.idle


def test_streams_by_their_legacy_ids_as_a_generation_5_unit_takes_them():
    device = SimulatedMip(SimulatedImu("mip").samples_at)
    # GX5-35 DCP p.42: IMU stream off / on (Datastream Control, legacy stream id 1); the ACK
    # computed from the DCP's ACK field layout
    assert replies(device, h("75 65 0C 05 05 11 01 01 00 03 19"), 0.0) == [
        h("75 65 0C 04 04 F1 11 00 F0 CC")
    ]
    assert device.enabled[0x80] is False and device.enabled[0x82] is True
    replies(device, h("75 65 0C 05 05 11 01 01 01 04 1A"), 0.1)
    assert device.enabled[0x80] is True
    (nack,) = replies(device, cmd.command(cmd.DATASTREAM, bytes((1, 2, 1))), 0.2)
    assert cmd.split_packets(nack)[0].ack(0x11) == 3  # no GNSS stream on this unit


def test_a_unit_that_takes_only_legacy_stream_ids_is_set_up_with_them():
    port = open_port(URL)
    device = port.device
    seen = []

    def generation_5(self, data, now):  # the descriptor set refused, as a 3DM-GX5 does
        seen.append(data[1])
        return (3, []) if data[1] >= 0x80 else SimulatedMip._datastream(self, data, now)

    device._HANDLERS = {**SimulatedMip._HANDLERS, cmd.DATASTREAM: generation_5}
    link = Link(port, get_parser("mip"), timeout=0.2)
    report = run_setup(link, "mip", SetupRequest(rate=100, outputs=("quaternion", "mag")))
    assert report.rate == 100 and report.measured_rate == pytest.approx(100, rel=1e-3)
    # the sensor set's try by its set number, then legacy 1; the filter's straight by legacy 3
    assert seen == [0x80, 1, 3]
    assert device.enabled == {0x80: True, 0x82: True}


def test_baud_moves_and_the_unit_is_heard_there():
    port = open_port(URL, baudrate=115200)
    link = Link(port, get_parser("mip"), timeout=0.2)
    report = run_setup(link, "mip", SetupRequest(baud=921600, query=True))
    assert port.baudrate == 921600 and report.config.baud == 921600


def test_outputs_without_attitude_are_refused_before_a_byte():
    with pytest.raises(BadRequest, match="quaternion or euler"):
        setup(URL, "mip", outputs="accel,gyro")
