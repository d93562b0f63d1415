"""The io subcommands in-process: stream, record, replay, ports; refusals and faults."""

import io
import json
from pathlib import Path
from types import SimpleNamespace

import pytest
from serial.tools import list_ports

from orientbridge import ports, streaming
from orientbridge.cli import main
from orientbridge.logs import NOTE, RX, create_log, open_log
from orientbridge.output import LiveTable
from orientbridge.protocols import Sample
from orientbridge.streaming import SampleReader

SIM = "imusim://io-test?rate=100&motion=spin_z&speed=max"
FIRMWARE = Path(__file__).resolve().parents[2] / "firmware_protocols"


def test_stream_record_keeps_every_byte(tmp_path, capsys):
    rec = tmp_path / "s.oblog"
    url = f"{SIM}&duration=0.5"
    args = ["stream", "--port", url, "--protocol", "io-test", "--format", "csv", "--record", rec]
    assert main([str(a) for a in args]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert lines[0].startswith("t,device_t,seq,qw,qx,qy,qz,euler_ZYX_1_deg") and len(lines) == 52
    assert "io-test: 51 samples from 51 frames" in out.err
    records = list(open_log(rec))
    assert sum(len(r.data) for r in records if r.direction == RX) == 51 * 27


def test_stream_stops_after_count(capsys):
    args = ["stream", "--port", SIM, "--protocol", "io-test", "--format", "jsonl", "--count", "7"]
    assert main(args) == 0
    assert [json.loads(x)["seq"] for x in capsys.readouterr().out.splitlines()] == list(range(7))


def test_vanished_port_ends_stream_with_a_message_and_the_recording(tmp_path, capsys):
    rec = tmp_path / "gone.oblog"
    url = f"{SIM}&duration=0.3&eof=gone"
    args = ["stream", "--port", url, "--protocol", "io-test", "--format", "jsonl"]
    assert main([*args, "--record", str(rec)]) == 4  # the IMU port failed (docs/cli.md)
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == 31
    assert "port vanished" in out.err and "intact" in out.err and "--reconnect" in out.err
    records = list(open_log(rec))
    assert sum(len(r.data) for r in records if r.direction == RX) == 31 * 27
    assert records[-1].direction == NOTE


def test_ctrl_c_exits_cleanly_with_the_counters(monkeypatch, capsys):
    calls = {"n": 0}
    real_read = SampleReader.read

    def read_then_interrupt(self, timeout=1.0):
        calls["n"] += 1
        if calls["n"] > 3:
            raise KeyboardInterrupt
        return real_read(self, timeout)

    monkeypatch.setattr(SampleReader, "read", read_then_interrupt)
    assert main(["stream", "--port", SIM, "--protocol", "io-test", "--format", "jsonl"]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "io-test:" in err and "checksum errors" in err


def test_record_without_protocol_writes_raw_timed_bytes(tmp_path, capsys, replay_url):
    src = tmp_path / "src.oblog"
    with create_log(src) as w:
        for i in range(20):
            w.write(RX, bytes([i]) * 5, i * 1_000_000)
    out = tmp_path / "copy.oblog"
    assert main(["record", "--port", replay_url(src), "-o", str(out)]) == 0
    assert "recorded 100 bytes" in capsys.readouterr().err
    assert [(r.t_ns, r.data) for r in open_log(out)] == [(r.t_ns, r.data) for r in open_log(src)]


def test_replay_reports_a_damaged_tail_and_goes_on(tmp_path, capsys):
    log = tmp_path / "cut.oblog"
    url = f"{SIM}&duration=0.2"
    assert main(["record", "--port", url, "--protocol", "io-test", "-o", str(log)]) == 0
    data = log.read_bytes()
    log.write_bytes(data[:-10])
    capsys.readouterr()
    assert main(["replay", str(log), "--protocol", "io-test", "--format", "jsonl"]) == 0
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == 20 and "damaged tail" in out.err


def test_stream_of_a_damaged_log_through_replay_url_reports_the_damage(tmp_path, capsys):
    log = tmp_path / "cut.oblog"
    url = f"{SIM}&duration=0.2"
    assert main(["record", "--port", url, "--protocol", "io-test", "-o", str(log)]) == 0
    log.write_bytes(log.read_bytes()[:-10])
    capsys.readouterr()
    argv = ["stream", "--port", f"replay://{log}?speed=max", "--protocol", "io-test"]
    assert main([*argv, "--format", "jsonl"]) == 0
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == 20 and f"{log}: damaged: " in out.err
    assert "damaged tail: last record cut short" in out.err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["stream", "--port", SIM, "--protocol", "nope"],
            "type --protocol auto to detect it, or one of",
        ),
        (["stream", "--port", SIM, "--protocol", "io-test", "--euler", "ZZX"], "--euler ZYX"),
        (["stream", "--port", SIM, "--protocol", "io-test", "--record", "x.txt"], ".oblog"),
        (["stream", "--port", SIM, "--protocol", "io-test", "--baud", "0"], "--baud 115200"),
        (["stream", "--port", "/dev/no-such-tty", "--protocol", "io-test"], "orientbridge ports"),
        (["replay", "missing.oblog", "--protocol", "io-test"], "no such log file"),
        (["replay", "/dev/null", "--protocol", "io-test"], "orientbridge stream --port /dev/null"),
        (["replay", __file__, "--protocol", "io-test", "--speed", "fast"], "--speed max"),
        (["record", "--port", SIM, "-o", "/no/such/dir/x.oblog"], "does not exist"),
    ],
)
def test_bad_arguments_say_what_to_type(argv, message, capsys):
    assert main(argv) != 0
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["stream", "--port", f"{SIM}&duration=0.1", "--protocol", "io-test", "--record"],
        ["record", "--port", f"{SIM}&duration=0.1", "--protocol", "io-test", "-o"],
        ["record", "--port", f"{SIM}&duration=0.1", "-o"],  # raw bytes, no parser
    ],
)
def test_a_recording_file_that_cannot_be_created_is_refused_as_such(argv, tmp_path, capsys):
    taken = tmp_path / "run.oblog"
    taken.mkdir()  # cannot be opened for writing, whoever runs the test
    assert main([*argv, str(taken)]) == 2
    err = capsys.readouterr().err
    assert f"cannot record to {str(taken)!r}: it is a folder" in err
    assert "check the URL" not in err  # the port was fine


def test_ports_lists_usb_ids_and_known_protocols(monkeypatch, capsys):
    fake = [
        SimpleNamespace(device="/dev/ttyUSB0", vid=0x1A86, pid=0x7523, description="USB Serial"),
        SimpleNamespace(device="/dev/ttyACM0", vid=0x2639, pid=0x0300, description="MTi-630"),
        SimpleNamespace(device="/dev/ttyS0", vid=None, pid=None, description="n/a"),
    ]
    monkeypatch.setattr(list_ports, "comports", lambda: fake)
    monkeypatch.setattr(
        "orientbridge.cli.ports.read_latency_ms", lambda dev: 16 if dev.endswith("USB0") else None
    )
    assert main(["ports"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:2] == ["PORT", "VID:PID"] and len(out) == 3
    ch340 = next(line for line in out if "ttyUSB0" in line)
    assert "1a86:7523" in ch340 and "CH340" in ch340 and "witmotion" in ch340
    assert "latency timer 16 ms" in ch340
    assert "xsens" in next(line for line in out if "ttyACM0" in line)
    assert main(["ports", "--all"]) == 0
    assert "/dev/ttyS0" in capsys.readouterr().out


def test_live_table_redraws_in_place_and_marks_gimbal_lock():
    buf = io.StringIO()
    now = [0.0]
    table = LiveTable(buf, euler_seq="ZYX", ansi=True, clock=lambda: now[0], width=120)
    level = Sample("io-test", (1.0, 0.0, 0.0, 0.0), 0)
    s = 0.5**0.5
    nose_down = Sample("io-test", (s, 0.0, s, 0.0), 0)  # 90 deg about Y: ZYX pitch at the pole
    table.write(level, 0.0)
    first = buf.getvalue()
    assert first.startswith("\x1b[2K") and "GIMBAL LOCK" not in first  # no cursor-up yet
    now[0] = 1.0
    table.write(nose_down, 0.01)
    second = buf.getvalue()[len(first) :]
    assert second.startswith(f"\x1b[{first.count(chr(10))}F")  # back up over the old block
    assert "GIMBAL LOCK" in second and "Y   +90.00" in second
    # on 80 columns the lock line is abbreviated, not wrapped (which would shift the redraw)
    narrow = io.StringIO()
    LiveTable(narrow, euler_seq="ZYX", ansi=True, width=80).write(nose_down, 0.0)
    lines = narrow.getvalue().replace("\x1b[2K", "").splitlines()
    assert max(map(len, lines)) < 80 and any("GIMBAL LOCK" in line for line in lines)


def test_reconnect_resumes_after_the_port_comes_back(tmp_path, capsys):
    rec = tmp_path / "re.oblog"
    url = f"{SIM}&duration=0.3&eof=gone"  # 31 samples, then the port "vanishes"
    args = ["stream", "--port", url, "--protocol", "io-test", "--format", "jsonl"]
    assert main([*args, "--reconnect", "--count", "50", "--record", str(rec)]) == 0
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == 50
    assert "reconnecting" in out.err and "reconnected" in out.err
    notes = [r.data for r in open_log(rec) if r.direction == NOTE]
    assert notes[0].startswith(b"port gone") and notes[1] == b"reconnected"


def test_protocol_auto_detects_a_simulated_witmotion(capsys):
    url = "imusim://witmotion?rate=100&speed=max"  # endless: sniffing stops at 64 KB
    args = ["stream", "--port", url, "--protocol", "auto", "--format", "jsonl", "--count", "5"]
    assert main(args) == 0
    out = capsys.readouterr()
    assert "detected witmotion" in out.err
    assert json.loads(out.out.splitlines()[0])["protocol"] == "witmotion"


def test_baud_auto_finds_a_rate(capsys):
    # a simulated port answers at any rate: detection stops at the first convincing one
    url = "imusim://mavlink?rate=100&speed=max"
    args = ["stream", "--port", url, "--protocol", "auto", "--baud", "auto", "--count", "3"]
    assert main([*args, "--format", "jsonl"]) == 0
    err = capsys.readouterr().err
    assert "detected mavlink" in err and "baud" in err


def spy_on_port_openings(monkeypatch, right_rate=None, noise_file=None):
    """The baud rates ports are opened at; at any rate but ``right_rate`` (if given) the port
    plays ``noise_file`` instead, as a UART read at the wrong rate gives garbage."""
    opened = []
    real_open = ports.open_port

    def spy(url, **kwargs):
        opened.append(kwargs["baudrate"])
        if right_rate is not None and kwargs["baudrate"] != right_rate:
            url = f"replay://{noise_file}?speed=max"
        return real_open(url, **kwargs)

    monkeypatch.setattr(ports, "open_port", spy)
    monkeypatch.setattr(streaming, "open_port", spy)
    return opened


def test_protocol_auto_stops_at_the_first_sure_rate_and_records_at_it(
    monkeypatch, tmp_path, capsys
):
    # garbage keeps the confidence below "certain": the many valid frames must still end the
    # baud sweep at the first rate instead of sniffing every other one (a unit set to 115200,
    # the sweep's first rate)
    opened = spy_on_port_openings(monkeypatch)
    url = "imusim://witmotion?rate=100&baud=115200&speed=max&duration=0.5&garbage=0.2&seed=1"
    log = tmp_path / "w.oblog"
    assert main(["record", "--port", url, "--protocol", "auto", "-o", str(log)]) == 0
    err = capsys.readouterr().err
    sniffed = opened[0]
    assert "detected witmotion" in err and f"at {sniffed} baud" in err
    # one sniff, whose port stays open for the recording, at the rate the bytes were detected
    # at (not the protocol's default 9600, which would garble a board found at another rate)
    assert opened == [sniffed] and open_log(log).header.baud == sniffed


def test_protocol_auto_finds_a_board_at_another_rate_and_runs_at_it(monkeypatch, tmp_path, capsys):
    noise = tmp_path / "wrong-rate.bin"
    noise.write_bytes(bytes((i * 73 + 19) % 251 for i in range(3000)))
    opened = spy_on_port_openings(monkeypatch, right_rate=9600, noise_file=noise)
    url = "imusim://witmotion?rate=100&speed=max"
    log = tmp_path / "w.oblog"
    argv = ["stream", "--port", url, "--protocol", "auto", "--count", "3", "--record", str(log)]
    assert main([*argv, "--format", "jsonl"]) == 0
    out = capsys.readouterr()
    assert "detected witmotion" in out.err and "at 9600 baud" in out.err
    assert len(out.out.splitlines()) == 3
    assert opened == [115200, 9600] and open_log(log).header.baud == 9600


def test_replay_takes_the_protocol_from_the_header_or_detects_it(tmp_path, capsys):
    log = tmp_path / "w.oblog"
    url = "imusim://witmotion?rate=100&speed=max&duration=0.2"
    assert main(["record", "--port", url, "--protocol", "witmotion", "-o", str(log)]) == 0
    capsys.readouterr()
    assert main(["replay", str(log), "--format", "jsonl"]) == 0  # header says witmotion
    from_header = capsys.readouterr().out
    assert main(["replay", str(log), "--protocol", "auto", "--format", "jsonl"]) == 0
    detected = capsys.readouterr()
    assert "detected witmotion" in detected.err and detected.out == from_header
    assert len(from_header.splitlines()) == 21


def test_replay_table_counts_the_frames_of_the_batch_decoder(capsys):
    # --speed max decodes through witmotion's batch decoder, not the streaming parser
    capture = FIRMWARE / "witmotion" / "captures" / "synthetic_quaternion_stream.bin"
    argv = ["replay", str(capture), "--protocol", "witmotion", "--format", "table"]
    assert main([*argv, "--speed", "max"]) == 0
    out = capsys.readouterr()
    frames = int(out.err.split(" frames (")[0].rsplit(" ", 1)[1])
    assert frames > 0 and out.out.rstrip().rsplit(" | ", 1)[1].startswith(f"frames {frames} ")


def test_replay_of_a_raw_capture_without_protocol_says_what_to_type(tmp_path, capsys):
    raw = tmp_path / "x.bin"
    raw.write_bytes(b"\x00" * 10)
    assert main(["replay", str(raw)]) == 2
    assert "--protocol auto" in capsys.readouterr().err


def test_auto_refuses_noise_with_advice(tmp_path, capsys, replay_url):
    raw = tmp_path / "noise.bin"
    raw.write_bytes(bytes((i * 73 + 19) % 251 for i in range(3000)))
    assert main(["replay", str(raw), "--protocol", "auto"]) == 1
    assert "--protocol NAME" in capsys.readouterr().err


def test_ports_probe_detects_the_protocol(monkeypatch, capsys, replay_url):
    path = FIRMWARE / "mavlink" / "captures" / "pymavlink_v2_ATTITUDE_QUATERNION.bin"
    fake = [SimpleNamespace(device=replay_url(path), vid=0x26AC, pid=0x0011, description="PX4")]
    monkeypatch.setattr(list_ports, "comports", lambda: fake)
    assert main(["ports", "--probe", "--seconds", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "DETECTED" in out and "mavlink @" in out


@pytest.mark.parametrize("decoded", [True, False])
def test_record_ends_cleanly_when_the_port_vanishes(tmp_path, capsys, decoded):
    out = tmp_path / "r.oblog"
    args = ["record", "--port", f"{SIM}&duration=0.2&eof=gone", "-o", str(out)]
    assert main(args + (["--protocol", "io-test"] if decoded else [])) == 4
    assert "intact" in capsys.readouterr().err
    records = list(open_log(out))
    assert sum(len(r.data) for r in records if r.direction == RX) == 21 * 27
    assert records[-1].direction == NOTE and records[-1].data.startswith(b"port gone")


def test_bytes_without_frames_hint_at_a_wrong_protocol(capsys):
    url = "imusim://witmotion?rate=100&speed=max&duration=1"  # witmotion bytes, wrong parser
    assert main(["stream", "--port", url, "--protocol", "io-test", "--format", "jsonl"]) == 1
    out = capsys.readouterr()
    assert out.out == "" and "no io-test frame decoded: wrong --protocol or --baud?" in out.err
    assert "no sample decoded" in out.err


def test_progress_bar_only_on_a_terminal(monkeypatch):
    from orientbridge.cli.replay import Progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    err = Tty()
    monkeypatch.setattr("sys.stderr", err)
    bar = Progress(total=2_000_000, enabled=True)
    bar.update(1_000_000)
    bar.close()
    assert "[###############               ]  50.0%" in err.getvalue()
    plain = io.StringIO()
    monkeypatch.setattr("sys.stderr", plain)
    quiet = Progress(total=2_000_000, enabled=True)
    quiet.update(1_000_000)
    assert plain.getvalue() == ""
