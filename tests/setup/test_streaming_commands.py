"""``--setup`` on follow and view (stream and record: test_cli.py): the device is set up on the
IMU port before the command runs, said on stderr; refusals exit 2 before anything opens."""

import uuid

from orientbridge.cli import main
from orientbridge.dxlsim import registry

IMU = "imusim://um7?rate=50"
SAID = "set up: um7: rate 100 Hz, outputs quaternion, time, not saved"


def servo_url() -> str:
    return f"dxlsim://setup-{uuid.uuid4().hex[:8]}?ids=1,2&model=XM430-W350"


def test_follow_sets_the_imu_up_first(capsys):
    url = servo_url()
    argv = ["follow", "--imu-port", IMU, "--protocol", "um7", "--servo-port", url]
    try:
        assert main([*argv, "--setup", "rate=100", "--duration", "0.3", "--quiet"]) == 0
    finally:
        registry.clear()
    assert SAID in capsys.readouterr().err


def test_view_sets_the_imu_up_first(capsys):
    argv = ["view", "--port", IMU, "--protocol", "um7", "--http", "127.0.0.1:0"]
    assert main([*argv, "--setup", "rate=100", "--duration", "0.3"]) == 0
    assert SAID in capsys.readouterr().err


def test_a_bad_setup_is_refused_before_the_servos_are_touched(capsys):
    url = servo_url()
    argv = ["follow", "--imu-port", IMU, "--protocol", "text", "--servo-port", url]
    assert main([*argv, "--setup", "outputs=quaternion,mag"]) == 2
    assert "--setup: text has no output mag" in capsys.readouterr().err
    argv = ["view", "--port", "zenoh", "--setup", "rate=50"]
    assert main(argv) == 2
    assert "a network source has nothing to set up" in capsys.readouterr().err
