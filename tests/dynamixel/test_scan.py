"""`servos scan` against simulated buses: baud rates, protocols, models, the CLI."""

import time

import pytest

from orientbridge.cli import main
from orientbridge.dxlsim import registry
from orientbridge.dynamixel.scan import P2_BAUD_RATES, broadcast_ping, format_table, scan


@pytest.fixture(autouse=True)
def _clear_registry():
    yield
    registry.clear()


def test_scan_finds_p2_servos_at_a_non_default_baud():
    url = "dxlsim://scan1?ids=1,3,7&model=1:XM430-W350,3:XL330-M288,7:XL430-W250&baud=115200"
    found = scan(url, protocols=(2.0,), ids=range(0, 11))
    assert [(s.dxl_id, s.model, s.baudrate, s.protocol) for s in found] == [
        (1, "XM430-W350", 115200, 2.0),
        (3, "XL330-M288", 115200, 2.0),
        (7, "XL430-W250", 115200, 2.0),
    ]
    assert found[0].model_number == 1020 and found[0].firmware == 52
    # one broadcast ping per baud rate, not one ping per ID: counted on the simulated bus
    # (a wall-clock bound here measured the machine's load)
    assert registry.get_bus("scan1").stats.instructions == len(P2_BAUD_RATES)


def test_scan_finds_ax12a_at_its_factory_baud_when_the_url_names_none():
    # the scan opens the port at 115200, a rate an AX-12A cannot run at: the simulated
    # servos keep their factory 1 Mbps, where the scan must find them (and only there)
    found = scan(
        "dxlsim://scan8?ids=3&model=AX-12A",
        baudrates=[115_200, 1_000_000],
        protocols=(1.0,),
        ids=range(5),
    )
    assert [(s.dxl_id, s.model, s.baudrate) for s in found] == [(3, "AX-12A", 1_000_000)]


def test_scan_finds_p1_servos():
    found = scan("dxlsim://scan2?ids=2,4&model=AX-12A&baud=1000000", protocols=(1.0,), ids=range(6))
    assert [(s.dxl_id, s.model, s.model_number, s.baudrate) for s in found] == [
        (2, "AX-12A", 12, 1_000_000),
        (4, "AX-12A", 12, 1_000_000),
    ]
    assert found[0].firmware == 40


def test_scan_both_protocols_finds_mx28_at_its_57142_default():
    # 57,142 baud is outside dynamixel-sdk's whitelist; UrlPortHandler accepts it.
    found = scan("dxlsim://scan3?ids=5&model=MX-28&baud=57142", ids=range(8))
    assert [(s.dxl_id, s.model, s.baudrate, s.protocol) for s in found] == [
        (5, "MX-28", 57142, 1.0)
    ]


def test_broadcast_ping_window_follows_the_highest_id():
    from dynamixel_sdk import PacketHandler

    from orientbridge.dynamixel.port import UrlPortHandler

    port = UrlPortHandler("dxlsim://scan4?ids=1,2&model=XM430-W350", latency_ms=1)
    port.openPort()
    ph = PacketHandler(2.0)
    t0 = time.perf_counter()
    assert broadcast_ping(port, ph, max_id=5) == {1: (1020, 52), 2: (1020, 52)}
    short = time.perf_counter() - t0
    t0 = time.perf_counter()
    assert set(broadcast_ping(port, ph, max_id=100)) == {1, 2}
    full = time.perf_counter() - t0
    port.closePort()
    # 6 slots vs 101 slots of 3 ms: the full window must be waited out; scheduling delay
    # on a loaded machine only adds, so compare the two rather than to a fixed bound
    assert full >= 101 * 0.003 and short < full / 2


def test_format_table():
    found = scan("dxlsim://scan5?ids=1&model=XM430-W350&baud=1000000", protocols=(2.0,), ids=[1])
    table = format_table(found).splitlines()
    assert table[0].split() == ["ID", "MODEL", "NUMBER", "FIRMWARE", "BAUD", "PROTOCOL"]
    assert table[1].split() == ["1", "XM430-W350", "1020", "52", "1000000", "2.0"]


def test_cli_scan(capsys):
    status = main(
        [
            "servos",
            "scan",
            "--port",
            "dxlsim://scan6?ids=1,2&baud=57600",
            "--ids",
            "0-3",
            "--protocol",
            "2",
            "--baud",
            "57600,1000000",
        ]
    )
    out, err = capsys.readouterr()
    assert status == 0
    assert [line.split()[0] for line in out.splitlines()[1:]] == ["1", "2"]
    assert "protocol 2.0 at 57600 baud" in err


def test_cli_scan_nothing_found(capsys):
    status = main(
        [
            "servos",
            "scan",
            "--port",
            "dxlsim://scan7?ids=1&baud=57600",
            "--ids",
            "1",
            "--protocol",
            "2",
            "--baud",
            "1000000",
            "-q",
        ]
    )
    assert status == 3  # the servo bus (docs/cli.md)
    assert "no servo answered" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--ids", "5-2"], "give IDs in 0-252"),
        (["--ids", "300"], "give IDs in 0-252"),
        (["--ids", "x"], "such as --ids 1,2,5-9"),
        (["--protocol", "3"], "use 1, 2 or both"),
        (["--baud", "fast"], "bits per second"),
        (["--latency-ms", "-3"], "--latency-ms -3: give the adapter latency in ms"),
    ],
)
def test_cli_scan_refuses_bad_arguments(capsys, argv, message):
    status = main(["servos", "scan", "--port", "dxlsim://?ids=1", *argv])
    assert status == 2
    assert message in capsys.readouterr().err


def test_cli_scan_bad_port_is_a_clear_error(capsys):
    status = main(
        [
            "servos",
            "scan",
            "--port",
            "/dev/nonexistent-orientbridge",
            "--ids",
            "1",
            "--protocol",
            "2",
            "--baud",
            "57600",
        ]
    )
    assert status == 3  # the servo bus (docs/cli.md)
    assert "cannot open" in capsys.readouterr().err


def test_default_and_all_baud_rates():
    from orientbridge.dynamixel import scan as scan_module

    assert 57600 in scan_module._rates(None, 2.0) and 9600 not in scan_module._rates(None, 2.0)
    assert 9600 in scan_module._rates("all", 2.0) and 9615 in scan_module._rates("all", 1.0)
    assert scan_module._rates([1_000_000], 1.0) == [1_000_000]


def test_cli_torque_off_finds_and_releases_servos_left_powered(capsys):
    url = "dxlsim://rescue?ids=1,2,4&baud=57600"
    scan(url, baudrates=[57600], protocols=(2.0,), ids=[1])  # creates the named bus
    sim = registry.get_bus("rescue")
    for dxl_id in (1, 2, 4):
        sim.servo(dxl_id).set("torque_enable", 1)  # as a crashed program left them
    status = main(["servos", "torque-off", "--port", url, "--protocol", "2", "--ids", "0-5"])
    out = capsys.readouterr().out
    assert status == 0
    assert out.count("torque off") == 3
    assert not any(sim.servo(i).torque_enabled for i in (1, 2, 4))
