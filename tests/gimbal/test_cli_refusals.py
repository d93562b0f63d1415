"""goto / follow / demo refuse bad arguments with a message that says what to type instead
(exit status 2, or 3 when the servos themselves refuse), never with a traceback."""

import pytest

import orientbridge.ports  # noqa: F401  (registers the URL handlers)
from orientbridge.cli import main
from orientbridge.dxlsim import registry

SERVOS = "dxlsim://?ids=1,2"
IMU = "imusim://xsens?motion=sweep&rate=200"
GOTO = ["goto", "--servo-port", SERVOS]
FOLLOW = ["follow", "--imu-port", IMU, "--protocol", "xsens", "--servo-port", SERVOS]


@pytest.mark.parametrize(
    ("argv", "status", "message"),
    [
        ([*GOTO, "--quat", "0,0,0,0"], 2, "non-zero quaternion, e.g. 1,0,0,0"),
        ([*GOTO, "--quat", "nan,0,0,1"], 2, "4 comma-separated finite numbers"),
        ([*GOTO, "--quat", "1,0,0"], 2, "e.g. --quat 0.924,0,0,0.383"),
        ([*GOTO, "--look-at", "0,0,0"], 2, "give a direction, e.g. 1,0,0.5"),
        ([*GOTO, "--look-at", "1e400,0,0"], 2, "3 comma-separated finite numbers"),
        ([*GOTO, "--euler", "QQQ:1,2,3"], 2, "e.g. --euler ZYX:90,-30,0 --degrees"),
        ([*GOTO, "--euler", "1,2,3"], 2, "--euler needs SEQ:A,B,C"),
        ([*GOTO, "--quat", "1,0,0,0", "--degrees"], 2, "--degrees applies to --euler only"),
        ([*GOTO, "--quat", "1,0,0,0", "--timeout", "0"], 2, "--timeout must be > 0"),
        (["goto", "--quat", "1,0,0,0"], 2, "add --servo-port PORT"),
        (["goto", "--servo-port", "/dev/nonexistent-ob", "--quat", "1,0,0,0"], 3, "dialout"),
        (["goto", "--servo-port", "dxlsim://?ids=3,4", "--quat", "1,0,0,0"], 3, "[pan] id"),
        ([*FOLLOW, "--imu-baud", "0"], 2, "--imu-baud must be a positive rate"),
        ([*FOLLOW, "--duration", "-1"], 2, "--duration must be > 0"),
        ([*FOLLOW[:3], "--protocol", "nosuch", "--servo-port", SERVOS], 2, "xsens (Xsens MTi"),
        (["demo", "--duration", "0"], 2, "e.g. --duration 5"),
        ([*FOLLOW, "--mode", "stabilize"], 2, "needs the world target to hold: --look-at X,Y,Z"),
        ([*FOLLOW, "--look-at", "1,0,0"], 2, "--look-at is a stabilize target: add --mode"),
        ([*FOLLOW, "--degrees"], 2, "--degrees is a stabilize target: add --mode stabilize"),
        ([*FOLLOW, "--mode", "stabilize", "--look-at", "0,0,0"], 2, "give a direction"),
        ([*FOLLOW, "--mode", "stabilize", "--quat", "1,0"], 2, "4 comma-separated finite"),
        # every refusal says what to type instead
        ([*GOTO, "--quat", "1,0,0,0", "--timeout", "-1"], 2, "e.g. --timeout 10"),
        ([*FOLLOW, "--duration", "0"], 2, "e.g. --duration 10"),
        ([*FOLLOW, "--imu-baud", "-5"], 2, "e.g. --imu-baud 115200"),
        (
            [
                "follow",
                "--imu-port",
                "/dev/nonexistent-imu",
                "--protocol",
                "xsens",
                "--servo-port",
                SERVOS,
            ],
            4,  # the IMU port, not the servo bus (docs/cli.md)
            "orientbridge ports",
        ),
    ],
)
def test_refused_with_advice(capsys, argv, status, message):
    assert main(argv) == status
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[tilt\nmin_deg = -30\n", "not valid TOML"),
        ("[pan]\nmodel = 'XM999'\n", "leave model out to detect it by ping"),
        ("[tilt]\nmin_deg = 50\nmax_deg = 10\n", "must be below tilt.max_deg"),
    ],
)
def test_bad_gimbal_files_are_refused_before_the_bus_is_touched(tmp_path, capsys, text, message):
    path = tmp_path / "rig.toml"
    path.write_text(text)
    url = "dxlsim://refuse-cfg?ids=1,2"
    assert main(["goto", "--servo-port", url, "--config", str(path), "--quat", "1,0,0,0"]) == 2
    assert message in capsys.readouterr().err
    assert registry.lookup("refuse-cfg") is None  # never opened


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["demo", "--rig", "4axis"], "'2axis', '3axis'"), (["demo", "--mode", "x"], "'stabilize'")],
)
def test_demo_names_its_rigs_and_modes(capsys, argv, message):
    assert main(argv) == 2  # argparse's refusal, as the contract's usage status
    assert message in capsys.readouterr().err


def test_euler_angles_that_look_like_degrees_get_a_note(capsys):
    assert main([*GOTO, "--euler", "ZYX:-6.3,0,0", "--release"]) == 0
    assert "add --degrees" in capsys.readouterr().err
    assert main([*GOTO, "--euler", "ZYX:0.02,0,0", "--release"]) == 0
    assert "add --degrees" not in capsys.readouterr().err


def _degrees(out: str, name: str) -> float:
    line = next(line for line in out.splitlines() if line.startswith(name))
    return float(line.split()[-2])


@pytest.mark.parametrize(
    ("target", "pan", "tilt"),
    [
        (["--quat", "1e200,0,0,0"], 0.0, 0.0),
        (["--quat", "1e-200,0,0,0"], 0.0, 0.0),
        (["--look-at", "1e200,0,0"], 0.0, 0.0),
        (["--look-at", "1e308,1e308,0"], 45.0, 0.0),
        (["--look-at", "-1e308,0,1e308"], 180.0, 45.0),
    ],
)
def test_large_and_small_finite_targets_are_normalised_as_convert_does(capsys, target, pan, tilt):
    """Scaled by the largest entry before the norm: no overflow to a refusal or a traceback."""
    assert main([*GOTO, *target, "--wait", "--release"]) == 0
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "could not switch torque off" not in err
    off = (_degrees(out, "pan") - pan + 180.0) % 360.0 - 180.0
    assert abs(off) < 1.5  # the default 1 deg tolerance
    assert _degrees(out, "tilt") == pytest.approx(tilt, abs=1.5)
