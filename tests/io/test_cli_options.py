"""``--option KEY=VALUE``: parser and driver options of real protocols through the CLI, and the
refusals of bad arguments that reach no port."""

import json
from pathlib import Path

import numpy as np
import pytest

from orientbridge.cli import _options, main
from orientbridge.logs import open_log
from orientbridge.protocols import resolve
from orientbridge.streaming import SampleReader

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware_protocols"
SHTP = FIRMWARE / "bno08x-shtp" / "captures"
SPI_CAPTURE = SHTP / "bno080_spi_rotation_vector_6pkts.spi"
SIM = "imusim://witmotion?speed=max&duration=0.1"


def _golden(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_a_parser_option_decodes_an_spi_capture_the_default_cannot(capsys):
    assert main(["replay", str(SPI_CAPTURE), "--protocol", "bno08x-shtp"]) == 1  # no sample
    assert capsys.readouterr().out == ""
    argv = ["replay", str(SPI_CAPTURE), "--protocol", "bno08x-shtp", "--option", "transport=spi"]
    assert main(argv) == 0
    got = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    want = _golden(SPI_CAPTURE.with_name("bno080_spi_rotation_vector_6pkts.expected.jsonl"))
    assert [g["seq"] for g in got] == [w["seq"] for w in want]
    for g, w in zip(got, want, strict=True):
        assert g["q"] == pytest.approx(w["q"], abs=1e-9)
        assert g["device_t"] == pytest.approx(w["device_t"], abs=1e-12)


def test_options_are_converted_to_the_annotated_types():
    cls = resolve("bno08x-shtp")  # a name resolved once, or the name itself, as here below
    parser, driver = _options.split_options(
        cls,
        ["transport=spi", "imu=no", "max-norm-error=0.1", "report=0x08", "interval_us=none"],
    )
    assert parser == {"transport": "spi", "imu": False, "max_norm_error": 0.1}
    assert driver == {"imu": False, "report": 8, "interval_us": None}
    _, driver = _options.split_options("bno08x-shtp", ["report=game_rotation_vector"])
    assert driver == {"report": "game_rotation_vector"}
    _, driver = _options.split_options("bno055", ["fields=euler, accel"])
    assert driver == {"fields": ("euler", "accel")}


def test_driver_options_reach_the_driver(monkeypatch, capsys):
    seen = {}
    real_init = SampleReader.__init__

    def spy(self, port, protocol, baudrate=None, record=None, *, driver_options=None, **options):
        seen.update(driver=driver_options, parser=options)
        real_init(self, port, protocol, baudrate, record, driver_options=driver_options, **options)

    # header_extra, sniffed and setup are plumbing (what a recording keeps, what detection
    # read, --setup), not parser options
    def spy_without_header(self, *args, header_extra=None, sniffed=None, setup=None, **kwargs):
        spy(self, *args, **kwargs)

    monkeypatch.setattr(SampleReader, "__init__", spy_without_header)
    url = "imusim://bno08x-shtp?speed=max&duration=0.1"
    argv = ["stream", "--port", url, "--protocol", "bno08x-shtp", "--format", "jsonl"]
    argv += ["-O", "rate_hz=50", "-O", "imu=false"]
    assert main(argv) == 0
    assert seen == {"driver": {"rate_hz": 50.0, "imu": False}, "parser": {"imu": False}}
    # the simulated hub streams nothing until the driver's Set Feature, then at its 50 Hz
    times = [json.loads(line)["t"] for line in capsys.readouterr().out.splitlines()]
    assert len(times) >= 2 and np.allclose(np.diff(times), 1 / 50)


def test_a_key_of_parser_and_driver_sets_both_and_help_says_so(capsys):
    # BNO08x imu: the driver enables the accel/gyro/mag reports, the parser attaches them
    cls = resolve("bno08x-shtp")
    parser, driver = _options.split_options(cls, ["imu=true"])
    assert parser == {"imu": True} and driver == {"imu": True}
    parser, driver = _options.split_options(cls, ["imu=true"], drivers=False)
    assert parser == {"imu": True} and driver == {}  # replay: no device to configure
    url = "imusim://bno08x-shtp?speed=max&duration=0.1"
    assert main(["stream", "--port", url, "--protocol", "bno08x-shtp", "--option", "help"]) == 0
    out = capsys.readouterr().out
    assert "--option imu=VALUE: attach the latest accelerometer" in out
    assert (
        "(takes true or false, default true; parser; the driver's default false; one value " in out
    )
    assert out.count("--option imu=") == 1


def test_option_help_lists_parser_and_driver_options(capsys):
    assert main(["stream", "--port", SIM, "--protocol", "bno055", "--option", "help"]) == 0
    out = capsys.readouterr().out
    # what the values mean, in words, not Python types
    assert "--option max_norm_error=VALUE: refuse a quaternion" in out
    assert "(takes a number, default 0.05; parser)" in out
    assert "--option fields=VALUE: also read any of accel, mag, gyro, euler, temp, calib" in out
    assert "(takes comma-separated names or a word, default none; driver)" in out
    assert "tuple[" not in out and "str=" not in out
    assert "clock" not in out  # plumbing, not a setting


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--option", "transprt=spi"], "options of bno08x-shtp: transport; max_norm_error"),
        (["--option", "transport"], "type KEY=VALUE"),
        (["--option", "transport=can"], "transport must be uart, spi or i2c"),
        (["--option", "imu=maybe"], "imu takes true or false, not 'maybe'"),
        (["--option", "max_norm_error=big"], "takes a number"),
        (["--option", "report=0x05"], "drop --option report"),
    ],
)
def test_bad_options_are_refused_with_what_to_type(argv, message, capsys):
    assert main(["replay", str(SPI_CAPTURE), "--protocol", "bno08x-shtp", *argv]) == 2
    assert message in capsys.readouterr().err


def test_a_protocol_without_options_says_so(capsys):
    assert main(["stream", "--port", SIM, "--protocol", "witmotion", "-O", "x=1"]) == 2
    assert "it takes no --option" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["stream", "--port", SIM, "--protocol", "witmotion", "--duration", "-1"], "--duration 10"),
        (["stream", "--port", SIM, "--protocol", "witmotion", "--count", "0"], "--count 100"),
        (["record", "--port", SIM, "-o", "x.oblog", "--duration", "0"], "--duration 10"),
        (["ports", "--probe", "--seconds", "0"], "--seconds 1"),
        (["replay", str(FIRMWARE), "--protocol", "witmotion"], "is a folder"),
        (["stream", "--port", "imusim://witmotion?rate=abc", "--protocol", "witmotion"], "URL"),
        (["stream", "--port", SIM, "--protocol", "auto", "--option", "help"], "--protocol NAME"),
    ],
)
def test_bad_arguments_are_refused_before_any_port_opens(argv, message, capsys, monkeypatch):
    assert main(argv) != 0
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("protocol", "option", "message"),
    [
        ("bno055", "rate_hz=0", "rate_hz must be in (0, 200]"),
        ("bno055", "fields=eulr", "choose from accel"),
        ("bno08x-shtp", "report=rotation", "use one of: accelerometer"),
    ],
)
def test_bad_driver_options_are_refused_before_any_port_opens(protocol, option, message, capsys):
    # the port does not exist: only a check made before opening it can name the option
    argv = ["stream", "--port", "/dev/no-such-tty", "--protocol", protocol, "--option", option]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"bad --option for {protocol}" in err and message in err and "cannot open" not in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["stream", "--port", SIM, "--protocol", "witmotion", "--count", "ten"], "--count 100"),
        (["stream", "--port", SIM, "--protocol", "witmotion", "--duration", "5s"], "--duration 10"),
        (["record", "--port", SIM, "-o", "x.oblog", "--duration", "1m"], "--duration 10"),
        (["ports", "--probe", "--seconds", "two"], "--seconds 1"),
    ],
)
def test_a_number_that_is_no_number_says_what_to_type(argv, message, capsys):
    assert main(argv) == 2  # argparse's own refusal: usage, then the message
    assert f"type e.g. {message}" in capsys.readouterr().err


def test_bad_euler_is_refused_before_the_port_opens(capsys):
    argv = ["stream", "--port", SIM, "--protocol", "witmotion", "--euler", "ZZY"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--euler ZYX" in err and "samples from" not in err


def test_replay_of_a_file_without_frames_hints_at_the_protocol(capsys):
    assert main(["replay", __file__, "--protocol", "xsens", "--format", "jsonl"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "no xsens frame decoded: wrong --protocol? (--protocol auto" in captured.err


def test_auto_on_an_spi_capture_says_which_option_decodes_it(capsys):
    assert main(["replay", str(SPI_CAPTURE), "--protocol", "auto"]) == 1
    assert "--protocol bno08x-shtp --option transport=spi" in capsys.readouterr().err


def test_a_vanished_port_is_named_once(capsys):
    url = "imusim://witmotion?speed=max&duration=0.1&eof=gone"
    assert main(["stream", "--port", url, "--protocol", "witmotion", "--format", "jsonl"]) == 4
    vanished = [line for line in capsys.readouterr().err.splitlines() if "vanished" in line]
    assert len(vanished) == 1 and vanished[0].count(url) == 1


def test_counters_survive_a_closed_stdout_in_the_batch_path(monkeypatch, capsys):
    import io
    import os

    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader went away before the first line, as `| head -0`
    monkeypatch.setattr("sys.stdout", io.TextIOWrapper(io.FileIO(write_end, "w")))
    capture = FIRMWARE / "witmotion" / "captures" / "synthetic_quaternion_stream.bin"
    # quietly, 141 as `yes | head` (docs/cli.md); the counters are said all the same
    assert main(["replay", str(capture), "--protocol", "witmotion", "--format", "jsonl"]) == 141
    err = capsys.readouterr().err
    assert "witmotion: 8 samples from" in err and "error:" not in err


def test_a_simulated_bno055_answers_its_driver_and_its_log_replays(tmp_path, capsys):
    rec = tmp_path / "bno055.oblog"
    url = "imusim://bno055?motion=nod&duration=0.3"
    argv = ["record", "--port", url, "--protocol", "bno055", "-o", str(rec), "-O", "rate_hz=50"]
    assert main(argv) == 0
    assert "recorded" in capsys.readouterr().err
    assert main(["replay", str(rec), "--format", "jsonl"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    # 0.3 s of wall clock at 50 Hz, after the set-up: at most 16 reads (the driver never bursts
    # to catch up, and 100 Hz would give ~28); a loaded machine may poll fewer, never more
    assert 2 <= len(lines) <= 16
    assert all(abs(sum(c * c for c in s["q"]) - 1.0) < 1e-3 for s in lines)
    assert {round(s["q"][1], 9) for s in lines} == {0.0}  # nod: a rotation about y only
    # replayed through replay:// the log answers the same driver's requests
    argv = ["stream", "--port", f"replay://{rec}", "--protocol", "bno055", "-O", "rate_hz=50"]
    assert main([*argv, "--format", "jsonl"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == len(lines)


@pytest.mark.parametrize("command", ["stream --record", "record -o"])
def test_a_polled_device_is_not_recorded_to_a_raw_file(command, tmp_path, capsys):
    # a .bin keeps the received bytes only: BNO055 replies do not say which registers they hold
    raw = tmp_path / "bno055.bin"
    name, flag = command.split()
    argv = [name, "--port", "imusim://bno055?duration=0.1", "--protocol", "bno055", flag, str(raw)]
    assert main(argv) == 2
    assert "name it bno055.oblog" in capsys.readouterr().err and not raw.exists()


def test_a_driver_whose_requests_the_log_cannot_answer_is_reported(tmp_path, capsys):
    rec = tmp_path / "bno055.oblog"
    url = "imusim://bno055?duration=0.2"
    argv = ["record", "--port", url, "--protocol", "bno055", "-o", str(rec), "-O", "fields=euler"]
    assert main(argv) == 0
    capsys.readouterr()
    argv = ["stream", "--port", f"replay://{rec}?tx_timeout=0.05", "--protocol", "bno055"]
    assert main([*argv, "-O", "timeout_s=0.01", "--format", "jsonl"]) == 4
    err = capsys.readouterr().err
    assert "the device stopped answering" in err
    assert "it was recorded with --option fields=euler" in err  # the header kept it


def test_a_recording_keeps_its_parser_options_and_replay_decodes_with_them(tmp_path, capsys):
    # a hobby board printing x,y,z,w in NED: without its options the log would decode wrong
    rec = tmp_path / "text.oblog"
    url = "imusim://text?motion=nod&rate=200&duration=0.2&speed=max"
    opts = ["-O", "columns=t,x,y,z,w", "-O", "world=NED"]
    argv = ["stream", "--port", url, "--protocol", "text", *opts, "--format", "jsonl"]
    assert main([*argv, "--record", str(rec)]) == 0
    live = capsys.readouterr().out.splitlines()
    assert len(live) >= 30
    header = open_log(rec).header
    assert header.extra["parser_options"] == ["columns=t,x,y,z,w", "world=NED"]
    assert main(["replay", str(rec), "--format", "jsonl"]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines() == live
    assert "--option columns=t,x,y,z,w --option world=NED" in err
    # options given at replay replace the recorded ones
    assert main(["replay", str(rec), "--format", "jsonl", "-O", "columns=t,w,x,y,z"]) == 0
    again = [json.loads(line)["q"] for line in capsys.readouterr().out.splitlines()]
    assert len(again) == len(live)
    for q_again, line in zip(again, live, strict=True):
        q = json.loads(line)["q"]  # (w, x, y, z) read from columns x, y, z, w: a rotation
        assert q_again == pytest.approx(q[1:] + q[:1], abs=1e-12)


def test_a_signing_key_never_reaches_a_log_header():
    kept = _options.recorded_options(
        "mavlink", ["signing_key=00112233", "system-id=1", "messages=ATTITUDE"]
    )
    assert kept == {"parser_options": ["system_id=1", "messages=ATTITUDE"]}
    assert _options.recorded_options("bno055", ["rate_hz=50", "max_norm_error=0.1"]) == {
        "driver_options": ["rate_hz=50"],
        "parser_options": ["max_norm_error=0.1"],
    }


def test_auto_on_a_silent_port_names_polled_devices(capsys):
    url = "imusim://bno055?duration=0.2"
    argv = ["stream", "--port", url, "--protocol", "auto", "--baud", "115200"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "nothing received" in err and "--protocol bno055" in err


def test_a_raw_capture_plays_at_the_given_baud_rate(monkeypatch, capsys):
    pauses = []

    class VirtualTime:  # the pacing on a clock of its own: a loaded machine does not shift it
        now = 0.0

        @classmethod
        def monotonic(cls):
            return cls.now

        @classmethod
        def sleep(cls, seconds):
            pauses.append(seconds)
            cls.now += seconds

    monkeypatch.setattr("orientbridge.cli.replay.time", VirtualTime)
    capture = FIRMWARE / "witmotion" / "captures" / "synthetic_quaternion_stream.bin"
    argv = ["replay", str(capture), "--protocol", "witmotion", "--format", "jsonl", "--speed", "2"]
    assert main([*argv, "--baud", "2400"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 8
    # in pieces of 16 bytes: the last one is due after all but 16 bytes went by at 240 bytes/s / 2
    wire_s = (capture.stat().st_size - capture.stat().st_size % 16) * 10 / 2400 / 2
    assert len(pauses) >= capture.stat().st_size // 16 - 1
    assert sum(pauses) == pytest.approx(wire_s, abs=0.05)


def _qs(capsys):
    return [json.loads(line)["q"] for line in capsys.readouterr().out.splitlines()]


def _dots(ps, qs):
    """|p . q| per pair: 1 for the same orientation (q and -q alike)."""
    return [abs(sum(a * b for a, b in zip(p, q, strict=True))) for p, q in zip(ps, qs, strict=True)]


@pytest.mark.parametrize("ned_protocol", ["mavlink", "vectornav"])
def test_frame_enu_puts_a_ned_device_in_the_ros_frame(ned_protocol, capsys):
    def run(protocol, *extra):
        url = f"imusim://{protocol}?motion=tumble&speed=max&duration=0.2"
        argv = ["stream", "--port", url, "--protocol", protocol, "--format", "jsonl", *extra]
        assert main(argv) == 0
        return _qs(capsys)

    truth = run("xsens")  # an ENU device: the simulated motion as it is
    as_device = run(ned_protocol)
    as_enu = run(ned_protocol, "--frame", "enu")
    assert len(truth) == len(as_enu) == len(as_device) == 21
    assert min(_dots(truth, as_enu)) > 1 - 1e-6  # the same orientation
    assert min(_dots(truth, as_device)) < 0.99  # NED/FRD as sent: another quaternion


def test_frame_enu_also_applies_to_replay_and_drops_device_euler(capsys):
    capture = FIRMWARE / "xsens" / "captures" / "synthetic_extended_and_ned.bin"
    assert main(["replay", str(capture), "--protocol", "xsens", "--format", "jsonl"]) == 0
    device = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    argv = ["replay", str(capture), "--protocol", "xsens", "--format", "jsonl", "--frame", "enu"]
    assert main(argv) == 0
    enu = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert "euler_deg" in device[1] and "euler_deg" not in enu[1]
    assert enu[0]["q"] == device[0]["q"]  # already ENU: unchanged
    assert enu[1]["q"] != device[1]["q"]  # NED: re-expressed
