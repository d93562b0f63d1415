"""`orientbridge view` on the command line: URL printed, loopback by default, refusals with
what to type, torque off at the end (also on SIGTERM)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import urllib.request

import pytest

from orientbridge.cli import main
from orientbridge.cli.view import parse_http
from orientbridge.dxlsim import registry
from orientbridge.view.server import is_loopback
from tests.view.helpers import IMU_URL

BASE = ["view", "--port", IMU_URL, "--protocol", "xsens"]


def test_serves_prints_the_url_and_releases_the_gimbal(capsys, servo_url):
    status = main([*BASE, "--servo-port", servo_url, "--http", "127.0.0.1:0", "--duration", "0.6"])
    out, err = capsys.readouterr()
    assert status == 0, err
    assert "orientbridge view: open http://127.0.0.1:" in out and "gimbal: torque off" in out
    assert "warning" not in err
    bus = registry.get_bus(servo_url.split("//")[1].split("?")[0])
    assert not bus.servo(1).torque_enabled and not bus.servo(2).torque_enabled


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--http", "8765"], "HOST:PORT"),
        (["--http", "127.0.0.1:99999"], "0..65535"),
        (["--http", "127.0.0.1:web"], "0..65535"),
        (["--euler", "ZZY"], "--euler"),
        (["--lock-margin", "95"], "--lock-margin"),
        (["--duration", "0"], "--duration"),
    ],
)
def test_bad_arguments_are_refused_with_a_hint(capsys, args, words):
    assert main([*BASE, *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("orientbridge view: error:") and words in err


def test_unknown_protocol_and_busy_address(capsys):
    assert main(["view", "--port", IMU_URL, "--protocol", "nosuch", "--http", "127.0.0.1:0"]) == 2
    err = capsys.readouterr().err
    assert "unknown protocol 'nosuch'" in err and "xsens" in err
    # auto works for view as for every command that takes --protocol
    auto = ["view", "--port", IMU_URL, "--protocol", "auto", "--http", "127.0.0.1:0"]
    assert main([*auto, "--duration", "0.2"]) == 0
    assert "detected xsens" in capsys.readouterr().err
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main([*BASE, "--http", f"127.0.0.1:{port}"]) == 1  # neither IMU nor servos
    err = capsys.readouterr().err
    assert f"127.0.0.1:{port}" in err and "--http 127.0.0.1:PORT" in err


def test_another_address_only_when_asked_and_with_a_warning(capsys, monkeypatch):
    assert parse_http("127.0.0.1:8765") == ("127.0.0.1", 8765)
    assert parse_http("[::1]:0") == ("::1", 0)
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.3.2.1", "::1", "[::1]", "localhost"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "192.168.1.20", "::", "example.org"))
    # no traffic leaves the machine: the address stays loopback, the check is made to say no
    monkeypatch.setattr("orientbridge.view.server.is_loopback", lambda host: False)
    assert main([*BASE, "--http", "127.0.0.1:0", "--duration", "0.2"]) == 0
    err = capsys.readouterr().err
    assert "warning: serving on 127.0.0.1, not loopback" in err and "--http 127.0.0.1" in err


def test_the_command_serves_the_page_and_stops_on_sigterm(tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "orientbridge", *BASE, "--http", "127.0.0.1:0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))),
    )
    try:
        line = proc.stdout.readline()
        assert "orientbridge view: open http://127.0.0.1:" in line, proc.stderr.read()
        url = line.split("open ", 1)[1].split()[0]
        with urllib.request.urlopen(url + "state", timeout=5) as resp:
            assert json.loads(resp.read())["imu"]["protocol"] == "xsens"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 128 + signal.SIGTERM  # as goto and follow exit
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_gimbal_that_does_not_answer_is_reported(capsys):
    name = "view-missing"
    url = f"dxlsim://{name}?ids=5"  # no pan (ID 1) or tilt (ID 2) on this bus
    try:
        status = main([*BASE, "--servo-port", url, "--http", "127.0.0.1:0", "--duration", "1"])
        err = capsys.readouterr().err
        assert status == 3
        assert "pan servo ID 1" in err and "servos scan" in err
        assert not registry.get_bus(name).servo(5).torque_enabled
    finally:
        registry.clear()


def test_a_second_ctrl_c_while_shutting_down_still_releases_the_torque(
    capsys, servo_url, monkeypatch
):
    """The impatient second Ctrl-C (or a SIGTERM) arrives while the view switches torque off:
    it must wait until the servos are released, as in goto/follow."""
    from orientbridge.view.gimbal_drive import GimbalDrive

    stop = GimbalDrive.stop

    def interrupted_stop(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        return stop(self, *args, **kwargs)

    monkeypatch.setattr(GimbalDrive, "stop", interrupted_stop)
    args = [*BASE, "--servo-port", servo_url, "--http", "127.0.0.1:0", "--duration", "0.3"]
    try:
        status = main(args)
    except KeyboardInterrupt:
        pytest.fail("the second Ctrl-C aborted the shutdown")
    finally:
        bus = registry.get_bus(servo_url.split("//")[1].split("?")[0])
        torque = (bus.servo(1).torque_enabled, bus.servo(2).torque_enabled)
    assert torque == (False, False)
    assert status == 130 and "gimbal: torque off" in capsys.readouterr().out
