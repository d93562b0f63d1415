"""The TOML gimbal file: defaults, the example file, and clear refusals."""

import math
import re
from pathlib import Path

import pytest

from orientbridge.gimbal.config import ConfigError, GimbalConfig, load_config, parse_config

ROOT = Path(__file__).resolve().parents[2]


def test_defaults_follow_the_issue():
    cfg = load_config(None)
    assert cfg.ids == (1, 2)
    assert cfg.protocol == 2.0 and cfg.baudrate == 1_000_000
    assert cfg.pan.direction == cfg.tilt.direction == 1
    assert cfg.pan.to_servo(math.radians(30)) == pytest.approx(math.radians(30))
    assert cfg.mount == (1.0, 0.0, 0.0, 0.0)
    assert cfg.control.servo_timeout == 0.5  # follow's patience with a silent servo, seconds


def test_example_file_loads_and_equals_the_defaults():
    cfg = load_config(ROOT / "examples" / "gimbal.toml")
    default = GimbalConfig()
    assert cfg.pan == default.pan and cfg.tilt == default.tilt
    assert cfg.control == default.control


def test_demo_file_loads():
    cfg = load_config(ROOT / "orientbridge" / "gimbal" / "demo.toml")
    assert math.degrees(cfg.tilt.max_angle) == pytest.approx(165)


def test_values_are_converted_to_radians_and_mapping_applies(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text(
        "[pan]\nid = 7\ndirection = -1\ncentre_offset_deg = 90\nmin_deg = -100\nmax_deg = 120\n"
        "[tilt]\nid = 8\nmax_speed_deg_s = 90\n[bus]\nport = 'dxlsim://'\nprotocol = 1.0\n"
        "[mount]\nquat = [0, 0, 0, 2]\n[control]\nwatchdog_ms = 200\n"
        "servo_timeout_s = 1.5\n"
    )
    cfg = load_config(path)
    assert cfg.ids == (7, 8) and cfg.protocol == 1.0 and cfg.port == "dxlsim://"
    assert cfg.pan.to_servo(math.radians(10)) == pytest.approx(math.radians(80))
    assert cfg.pan.from_servo(math.radians(80)) == pytest.approx(math.radians(10))
    lo, hi = cfg.pan.servo_limits()
    assert (math.degrees(lo), math.degrees(hi)) == pytest.approx((-30, 190))
    assert cfg.tilt.max_speed == pytest.approx(math.pi / 2)
    assert cfg.mount == (0.0, 0.0, 0.0, 1.0)
    assert cfg.control.watchdog == pytest.approx(0.2)
    assert cfg.control.servo_timeout == pytest.approx(1.5)
    assert cfg.with_port("/dev/ttyUSB1").port == "/dev/ttyUSB1"


@pytest.mark.parametrize(
    "text, message",
    [
        ("[pan]\nspeed = 3\n", "unknown key pan.speed"),
        ("[gimbal]\n", "unknown section"),
        ("[pan]\nmin_deg = 10\nmax_deg = 5\n", "must be below"),
        ("[tilt]\nmax_deg = 200\n", "within"),
        ("[pan]\nid = 2\n", "own ID"),
        ("[pan]\nid = 300\n", "0..252"),
        ("[pan]\ndirection = 0\n", "1 or -1"),
        ("[bus]\nprotocol = 3\n", "1.0 or 2.0"),
        ("[bus]\nbaudrate = 'fast'\n", "positive integer"),
        ("[tilt]\nmax_speed_deg_s = 0\n", "> 0"),
        ("[mount]\nquat = [0, 0, 0, 0]\n", "zero"),
        ("[mount]\nquat = [1, 0, 0]\n", "[w, x, y, z]"),
        ("[control]\nlock_margin_deg = 60\n", "below 45"),
        ("[control]\nwatchdog_ms = 5000\n", "2540"),
        ("[control]\nallow_flip = 1\n", "true or false"),
        ("[control]\nservo_timeout_s = 0\n", "control.servo_timeout_s must be > 0"),
        ("pan = 3\n", "must be a table"),
        ("[pan]\nmodel = 'XM999'\n", "pan.model: unknown Dynamixel model 'XM999'"),
        # a pan-tilt-roll: the roll table's ID (3 unless given) must be its own
        ("[roll]\nid = 2\n", "tilt.id and roll.id are both 2; give each servo its own ID"),
        ("[pan]\nid = 3\n[roll]\n", "pan.id and roll.id (the default) are both 3"),
        ("[roll]\nid = 'three'\n", "roll.id must be an integer servo ID 0..252"),
        ("[roll]\nid = true\n", "roll.id must be an integer servo ID 0..252"),
        ("roll = 3\n", "roll must be a table: write [roll] on its own line"),
        ("[roll]\nmin_deg = 30\nmax_deg = -30\n", "roll.min_deg (30) must be below"),
        ("[roll]\nmin_deg = 10\nmax_deg = 10\n", "roll.min_deg (10) must be below"),
        ("[roll]\nmax_deg = 400\n", "roll limits [-180, 400] deg reach beyond +-360"),
        ("[roll]\nroll_deg = 5\n", "unknown key roll.roll_deg"),
        ("[roll]\nmax_accel_deg_s2 = -1\n", "roll.max_accel_deg_s2 must be > 0"),
    ],
)
def test_bad_files_are_refused_with_a_clear_message(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_config(path)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")
    (tmp_path / "broken.toml").write_text("[pan\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(tmp_path / "broken.toml")


def test_parse_config_names_the_source():
    with pytest.raises(ConfigError, match=r"^rig\.toml: "):
        parse_config({"pan": {"id": -1}}, "rig.toml")


def test_a_roll_table_makes_a_three_axis_rig_with_roll_id_3_by_default(tmp_path):
    assert load_config(None).roll is None and load_config(None).axes == (
        load_config(None).pan,
        load_config(None).tilt,
    )
    path = tmp_path / "rig.toml"
    path.write_text("[roll]\n")
    cfg = load_config(path)
    assert cfg.ids == (1, 2, 3)
    assert cfg.roll.name == "roll" and cfg.roll.min_angle == -math.pi
    path.write_text("[roll]\nid = 9\ndirection = -1\nmin_deg = -45\nmax_deg = 45\n")
    cfg = load_config(path)
    assert cfg.ids == (1, 2, 9) and cfg.roll.direction == -1
    assert math.degrees(cfg.roll.max_angle) == pytest.approx(45)
    assert [a.name for a in cfg.axes] == ["pan", "tilt", "roll"]
