"""The STOCK dynamixel_sdk.PortHandler(PATH) against the simulator on a pty (binding):
``orientbridge simulate servos --pty-link PATH`` in a subprocess, and `PtyServer` in a thread."""

import os
import subprocess
import sys
import time

import pytest
from dynamixel_sdk import (
    COMM_SUCCESS,
    GroupBulkRead,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)

from orientbridge.dxlsim.clock import MonotonicClock
from orientbridge.dxlsim.pty_server import PtyServer
from orientbridge.dynamixel import packets as pk
from tests.dxlsim.helpers import make_bus

pytestmark = pytest.mark.skipif(os.name != "posix", reason="ptys are POSIX only")


@pytest.fixture(autouse=True)
def _patient_sdk(monkeypatch):
    """The stock PortHandler, with its reply timeout (2 x LATENCY_TIMER + 2 ms = 34 ms) widened:
    on a loaded 2-core CI box the server process may not be scheduled within 34 ms. Only the
    timeout constant changes; every transaction here succeeds at once when the box is idle."""
    from dynamixel_sdk import port_handler

    monkeypatch.setattr(port_handler, "LATENCY_TIMER", 250)


@pytest.fixture
def simulate(tmp_path):
    """Start the CLI; yield (link path, process); stop it with SIGTERM."""
    link = tmp_path / "dxl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orientbridge", "simulate", "servos", "--ids", "1,2",
         "--model", "XM430-W350", "--baud", "1000000", "--pty-link", str(link)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        printed = proc.stdout.readline().strip()
        yield link, printed, proc
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_stock_port_handler_through_the_cli_pty(simulate):
    link, printed, proc = simulate
    assert printed == str(link) and os.path.islink(link)
    port = PortHandler(str(link))
    assert port.openPort() and port.setBaudRate(1_000_000)
    ph = PacketHandler(2.0)
    try:
        assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
        assert ph.ping(port, 2) == (1020, COMM_SUCCESS, 0)
        assert ph.read1ByteTxRx(port, 1, 11) == (3, COMM_SUCCESS, 0)
        for dxl_id in (1, 2):
            assert ph.write4ByteTxRx(port, dxl_id, 112, 0) == (COMM_SUCCESS, 0)
            assert ph.write1ByteTxRx(port, dxl_id, 64, 1) == (COMM_SUCCESS, 0)
        writer = GroupSyncWrite(port, ph, 116, 4)
        writer.addParam(1, pk.le_bytes(2100, 4))
        writer.addParam(2, pk.le_bytes(2000, 4))
        assert writer.txPacket() == COMM_SUCCESS
        reader = GroupSyncRead(port, ph, 132, 4)
        reader.addParam(1)
        reader.addParam(2)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:  # 50 counts at the velocity limit: ~10 ms
            assert reader.txRxPacket() == COMM_SUCCESS
            positions = reader.getData(1, 132, 4), reader.getData(2, 132, 4)
            if positions == (2100, 2000):
                break
        assert positions == (2100, 2000)
        bulk = GroupBulkRead(port, ph)
        bulk.addParam(1, 116, 4)
        bulk.addParam(2, 146, 1)
        assert bulk.txRxPacket() == COMM_SUCCESS
        assert (bulk.getData(1, 116, 4), bulk.getData(2, 146, 1)) == (2100, 35)
        assert ph.write1ByteTxRx(port, 1, 64, 0) == (COMM_SUCCESS, 0)
    finally:
        port.closePort()
    proc.terminate()
    assert proc.wait(timeout=5) == 143  # SIGTERM, as a shell reports it (docs/cli.md)
    assert not os.path.lexists(link)  # the link is removed on exit
    summary = proc.stderr.read()
    assert "served" in summary
    assert "ID 1 XM430-W350: torque off, position 2100" in summary
    assert "ID 2 XM430-W350: torque on, position 2000" in summary


def test_pty_server_in_a_thread_protocol_1(tmp_path):
    bus = make_bus((1,), model="AX-12A")
    bus.clock = MonotonicClock()  # real time, as in live use
    with PtyServer(bus, tmp_path / "ax") as server:
        port = PortHandler(server.path)
        assert port.openPort()
        ph = PacketHandler(1.0)
        try:
            assert ph.ping(port, 1) == (12, COMM_SUCCESS, 0)
            assert ph.write2ByteTxRx(port, 1, 32, 300) == (COMM_SUCCESS, 0)
            assert ph.read2ByteTxRx(port, 1, 32) == (300, COMM_SUCCESS, 0)
        finally:
            port.closePort()
    assert not os.path.lexists(tmp_path / "ax")


def test_cli_refuses_bad_arguments(tmp_path, capsys):
    from orientbridge.cli import main

    assert main(["simulate", "servos", "--model", "XQ1", "--pty-link", str(tmp_path / "x")]) == 2
    assert "unknown Dynamixel model" in capsys.readouterr().err
    (tmp_path / "file").write_text("keep me")
    assert main(["simulate", "servos", "--pty-link", str(tmp_path / "file")]) == 2
    assert "not a symlink" in capsys.readouterr().err
    assert (tmp_path / "file").read_text() == "keep me"
    assert main(["simulate", "servos", "--ids", "1,1", "--pty-link", str(tmp_path / "y")]) == 2
    assert "repeat" in capsys.readouterr().err
    assert main(["simulate", "servos", "--ids", "x", "--pty-link", str(tmp_path / "z")]) == 2
    assert "type e.g. --ids 1,2" in capsys.readouterr().err
    assert main(["simulate", "servos", "--ids", "4-1", "--pty-link", str(tmp_path / "v")]) == 2
    assert "runs backwards; type --ids 1-4" in capsys.readouterr().err  # was an empty bus
    assert main(["simulate", "servos", "--duration", "-1", "--pty-link", str(tmp_path / "w")]) == 2
    assert "--duration must be > 0" in capsys.readouterr().err
    assert not os.path.lexists(tmp_path / "w")


def test_cli_per_id_model_and_protocol_make_a_mixed_bus(tmp_path, capsys):
    """The binding spelling of issue 12: --model per ID gives each servo its model's protocol,
    --protocol per ID switches an X servo to 1.0; a protocol a model cannot speak is refused."""
    from orientbridge.cli import main

    link = tmp_path / "dxl"
    args = ["simulate", "servos", "--ids", "1,2,3", "--model", "1:AX-12A,2:XM430-W350,3:XM430-W350"]
    assert main([*args, "--protocol", "3:1", "--pty-link", str(link), "--duration", "0.05"]) == 0
    assert "1:AX-12A (P1), 2:XM430-W350 (P2), 3:XM430-W350 (P1)" in capsys.readouterr().err
    assert main([*args, "--protocol", "1:2", "--pty-link", str(link), "--duration", "0.05"]) == 2
    assert "AX-12A speaks Protocol 1.0, not 2" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--baud", "0"], "e.g. --baud 1000000"),  # the pty died at the first byte (1 / 0)
        (["--baud", "-57600"], "e.g. --baud 1000000"),
        (["--boot-ms", "-1"], "e.g. --boot-ms 100"),
        (["--ids", "1,2", "--overload", "5"], "not in --ids"),
        (["--firmware", "300"], "e.g. --firmware 52"),
    ],
)
def test_cli_refuses_bad_numbers_before_serving(tmp_path, capsys, args, message):
    from orientbridge.cli import main

    link = tmp_path / "dxl"
    assert main(["simulate", "servos", *args, "--pty-link", str(link), "--duration", "0.05"]) == 2
    assert message in capsys.readouterr().err
    assert not os.path.lexists(link)


def _start_cli(link, *extra):
    proc = subprocess.Popen(
        [sys.executable, "-m", "orientbridge", "simulate", "servos", "--pty-link", str(link),
         *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    assert proc.stdout.readline().strip() == str(link)
    return proc


def test_a_second_simulator_on_the_same_link_is_refused_and_the_first_keeps_serving(tmp_path):
    link = tmp_path / "dxl"
    first = _start_cli(link)
    try:
        target = os.readlink(link)
        second = subprocess.run(
            [sys.executable, "-m", "orientbridge", "simulate", "servos", "--pty-link", str(link),
             "--duration", "5"],
            capture_output=True,
            text=True,
            timeout=30,
        )  # fmt: skip
        assert second.returncode == 3
        assert f"{link} is in use by another program (PID {first.pid})" in second.stderr
        assert "Traceback" not in second.stderr
        assert os.readlink(link) == target  # not taken over, not deleted on the second's exit
        port = PortHandler(str(link))
        assert port.openPort()
        try:
            assert PacketHandler(2.0).ping(port, 1) == (1020, COMM_SUCCESS, 0)
        finally:
            port.closePort()
    finally:
        first.terminate()
        assert first.wait(timeout=5) == 143  # SIGTERM (docs/cli.md)
    assert not os.path.lexists(link)
    assert not os.path.lexists(f"{link}.lock")


def test_a_link_left_by_a_killed_simulator_is_taken_over(tmp_path):
    link = tmp_path / "dxl"
    first = _start_cli(link)
    first.kill()  # SIGKILL: no clean-up, the link and the lock file stay; the lock dies with it
    first.wait(timeout=5)
    assert os.path.lexists(link) and os.path.exists(f"{link}.lock")
    bus = make_bus((1,))
    bus.clock = MonotonicClock()
    with PtyServer(bus, link) as server:
        port = PortHandler(server.path)
        assert port.openPort()
        try:
            assert PacketHandler(2.0).ping(port, 1)[1] == COMM_SUCCESS
        finally:
            port.closePort()
    assert not os.path.lexists(link)


def test_the_pty_passes_the_client_baud_rate_on(tmp_path):
    """A 1 Mbps servo does not answer a client at 57600 (as on a real bus: no valid reply),
    and wire time follows the client's rate; ``follow_baud`` reads it from the pty."""
    from dynamixel_sdk import COMM_RX_TIMEOUT, port_handler

    bus = make_bus((1,))  # servos at 1 Mbps, honest matching
    bus.clock = MonotonicClock()
    with PtyServer(bus, tmp_path / "dxl") as server:
        port = PortHandler(server.path)
        assert port.openPort()
        ph = PacketHandler(2.0)
        try:
            port_handler.LATENCY_TIMER = 5  # a missing reply: ~12 ms, not 500
            assert port.setBaudRate(57600)
            assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
            deadline = time.monotonic() + 5.0  # the server thread may lag on a loaded machine
            while bus.stats.instructions < 1 and time.monotonic() < deadline:
                time.sleep(0.01)
            assert bus.baudrate == 57600
            assert port.setBaudRate(4_000_000)
            assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
            port_handler.LATENCY_TIMER = 250
            assert port.setBaudRate(1_000_000)
            assert ph.ping(port, 1) == (1020, COMM_SUCCESS, 0)
            assert bus.baudrate == 1_000_000
        finally:
            port.closePort()
    assert bus.stats.not_for_anyone >= 2


def test_baud_any_answers_every_rate_and_a_bad_rate_is_refused(tmp_path, capsys):
    from orientbridge.cli import main

    link = tmp_path / "dxl"
    proc = _start_cli(link, "--baud", "any")
    try:
        port = PortHandler(str(link))
        assert port.openPort()
        try:
            for rate in (57600, 1_000_000, 4_000_000):
                assert port.setBaudRate(rate)
                assert PacketHandler(2.0).ping(port, 1) == (1020, COMM_SUCCESS, 0), rate
        finally:
            port.closePort()
    finally:
        proc.terminate()
        proc.wait(timeout=5)
    assert main(["simulate", "servos", "--baud", "fast", "--pty-link", str(tmp_path / "x")]) == 2
    assert "or --baud any" in capsys.readouterr().err
    assert main(["simulate", "servos", "--model", "AX-12A", "--baud", "4000000",
                 "--pty-link", str(tmp_path / "x"), "--duration", "0.05"]) == 2  # fmt: skip
    assert "AX-12A cannot run at 4000000 baud" in capsys.readouterr().err
