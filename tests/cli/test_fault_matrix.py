"""The command-line contract (docs/cli.md) as a matrix: every subcommand crossed with the faults
that apply to it, run as subprocesses as a user would.

Each test runs its cases in parallel and reports every broken promise at once: no traceback on
stderr, the documented exit status, the message that says what happened, no recorded record
lost, and the torque where the contract puts it, read back from `simulate servos` over its pty
with the stock dynamixel-sdk.
"""

from __future__ import annotations

import re
import signal
import subprocess
import threading
from collections.abc import Callable
from pathlib import Path

import pytest

from orientbridge.logs import RX, open_log
from tests.cli.harness import DISK_FULL, ENV, IN_USE, PY, ROOT, Case, run, run_cases, run_matrix

INT, TERM, HUP = signal.SIGINT, signal.SIGTERM, signal.SIGHUP
#: a simulated xsens that streams in real time until stopped, and one that ends after 1 s
LIVE = "imusim://xsens?rate=100"
SHORT = "imusim://xsens?rate=100&speed=max&duration=1"
ABSENT = "/dev/ttyNOPE-orientbridge"
#: a gimbal that moves slowly, so that a signal surely lands mid-move
SLOW_GIMBAL = """
[pan]
max_speed_deg_s = 15.0
[tilt]
max_speed_deg_s = 15.0
"""


def _no_error_line(result):
    return "an error line after a broken pipe" if "error:" in result.err else None


def _rx_bytes(path: Path) -> tuple[int, int]:
    """(received bytes, damaged stretches) of the log at ``path``."""
    log = open_log(path)
    total = sum(len(r.data) for r in log if r.direction == RX)
    return total, len(log.damage)


def _log_intact(path: Path):
    """A check: the log holds every byte the command says it recorded, and no damage."""

    def check(result):
        said = re.search(r"recorded (\d+) bytes to", result.err)
        if not path.exists():
            return f"{path.name} was not written"
        got, damaged = _rx_bytes(path)
        if damaged:
            return f"{path.name} has {damaged} damaged stretches"
        if said is None or int(said.group(1)) != got or got == 0:
            return f"{path.name} holds {got} received bytes; the command said {said and said[0]}"
        return None

    return check


def _header_protocol(path: Path, protocol: str):
    def check(result):
        named = open_log(path).header.protocol
        return None if named == protocol else f"{path.name} names protocol {named!r}"

    return check


def _lines(count: int):
    def check(result):
        got = len(result.out.splitlines())
        return None if got == count else f"{got} lines on stdout, expected {count}"

    return check


def _untouched(path: Path, before: bytes):
    def check(result):
        return None if path.read_bytes() == before else f"{path.name} was changed"

    return check


def _io_cases(logs, tmp_path) -> list[Case]:
    """stream, record, replay, export, plot."""
    existing = tmp_path / "kept.oblog"
    existing.write_bytes(b"an earlier recording")
    noise = tmp_path / "noise.bin"
    noise.write_bytes(bytes((i * 73 + 19) % 251 for i in range(3000)))
    raw = logs["raw"]
    rec = {name: tmp_path / f"{name}.oblog" for name in ("int", "term", "imusim", "detect")}
    rec["raw"] = tmp_path / "fallback.oblog"
    stream = ["stream", "--port", LIVE, "--protocol", "xsens", "--format", "jsonl"]
    short = ["stream", "--port", SHORT, "--protocol", "xsens", "--format", "jsonl"]
    good = str(logs["good"])
    cases = [
        # stream: output faults, signals at every moment, ports, names, numbers
        Case("stream >&-", short, 1, stdout="closed", err_has=("stdout is closed",)),
        Case("stream | head", stream, 141, stdout="head", check=_no_error_line),
        Case("stream > /dev/full", short, 1, stdout="full", err_has=("No space left",)),
        Case("stream SIGINT 0.1 s", stream, 130, sig=INT, at=0.1),
        Case("stream SIGINT mid-run", stream, 130, sig=INT, at="line", err_has=("xsens: ",)),
        Case("stream SIGTERM mid-run", stream, 143, sig=TERM, at="line"),
        Case(
            "stream port absent",
            ["stream", "--port", ABSENT, "--protocol", "xsens"],
            4,
            err_has=("orientbridge ports",),
        ),
        Case(
            "stream --reconnect, port absent",
            [*stream[:2], ABSENT, *stream[3:], "--reconnect"],
            130,
            sig=INT,
            at="err:waiting for it",
        ),
        Case("stream unknown protocol", [*short[:4], "nope"], 2, err_has=("xsens (Xsens MTi",)),
        Case("stream wrong protocol", [*short[:4], "witmotion"], 1, err_has=("no sample",)),
        Case(
            "stream auto keeps the sniffed samples",
            [*short[:4], "auto", *short[5:]],
            0,
            err_has=("detected xsens",),
            check=_lines(101),
        ),
        Case("stream --count 0", [*short, "--count", "0"], 2, err_has=("--count 100",)),
        Case(
            "stream imusim rate=inf",
            ["stream", "--port", "imusim://xsens?rate=inf", "--protocol", "xsens"],
            4,
            err_has=("is not finite",),
        ),
        Case(
            "stream --record over a log",
            [*short, "--record", str(existing)],
            2,
            err_has=("--force",),
            check=_untouched(existing, existing.read_bytes()),
        ),
        # record: signals keep every record; the log always knows its protocol when it can
        Case(
            "record SIGINT mid-run",
            ["record", "--port", LIVE, "-o", str(rec["int"])],
            130,
            sig=INT,
            at=f"file:{rec['int']}",
            check=_log_intact(rec["int"]),
        ),
        Case(
            "record SIGTERM mid-run",
            ["record", "--port", LIVE, "-o", str(rec["term"])],
            143,
            sig=TERM,
            at=f"file:{rec['term']}",
            check=_log_intact(rec["term"]),
        ),
        Case(
            "record over a log",
            ["record", "--port", SHORT, "-o", str(existing)],
            2,
            err_has=("--force",),
            check=_untouched(existing, existing.read_bytes()),
        ),
        Case(
            "record port absent", ["record", "--port", ABSENT, "-o", str(tmp_path / "a.oblog")], 4
        ),
        Case(
            "record >&- (nothing on stdout)",
            ["record", "--port", SHORT, "-o", str(rec["imusim"])],
            0,
            stdout="closed",
            check=_header_protocol(rec["imusim"], "xsens"),
        ),
        Case(
            "record detects, keeping every byte",
            ["record", "--port", f"replay://{raw}?speed=max", "-o", str(rec["detect"])],
            0,
            err_has=("detected xsens",),
            check=lambda r: (
                _header_protocol(rec["detect"], "xsens")(r)
                or (
                    None
                    if _rx_bytes(rec["detect"])[0] == raw.stat().st_size
                    else "the detected recording lost bytes"
                )
            ),
        ),
        Case(
            "record raw when nothing fits",
            [
                "record",
                "--port",
                f"replay://{noise}?speed=max",
                "--baud",
                "115200",
                "-o",
                str(rec["raw"]),
            ],
            0,
            err_has=("replay will need --protocol",),
            check=lambda r: None if _rx_bytes(rec["raw"])[0] == 3000 else "bytes lost",
        ),
        # replay: output faults, every damaged file named for what it is
        Case("replay >&-", ["replay", good], 1, stdout="closed", err_has=("stdout is closed",)),
        Case(
            "replay | head",
            ["replay", str(logs["long"])],
            141,
            stdout="head",
            check=_no_error_line,
        ),
        Case("replay empty", ["replay", str(logs["empty"])], 4, err_has=("is empty",)),
        Case("replay cut header", ["replay", str(logs["cut"])], 4, err_has=("cut short",)),
        Case(
            "replay flipped header",
            ["replay", str(logs["flipped"])],
            2,
            err_has=("header is damaged", "--protocol NAME"),
        ),
        Case("replay not gzip", ["replay", str(logs["notgzip"])], 4, err_has=("not gzip",)),
        Case(
            "replay missing",
            ["replay", str(tmp_path / "none.oblog")],
            4,
            err_has=("no such log file",),
        ),
        Case(
            "replay .oblog.gz",
            ["replay", str(logs["good"].with_suffix(".oblog.gz"))],
            0,
            check=_lines(200),
        ),
        Case("replay raw, no protocol", ["replay", str(raw)], 2, err_has=("raw capture",)),
        Case("replay raw, auto", ["replay", str(raw), "--protocol", "auto"], 0, check=_lines(100)),
        Case(
            "replay -O messages= (empty)",
            ["replay", good, "--protocol", "mavlink", "-O", "messages="],
            2,
            err_has=("comma-separated names",),
        ),
        Case(
            "replay SIGINT mid-run",
            ["replay", good, "--speed", "1", "--format", "jsonl"],
            130,
            sig=INT,
            at="line",
        ),
        # export and plot: the same diagnosis and status as replay
        Case(
            "export flipped header",
            ["export", str(logs["flipped"]), "-o", str(tmp_path / "f.csv")],
            2,
        ),
        Case("export raw, no protocol", ["export", str(raw), "-o", str(tmp_path / "r.csv")], 2),
        Case(
            "export SIGINT 0.1 s",
            ["export", good, "-o", str(tmp_path / "s.csv")],
            130,
            sig=INT,
            at=0.1,
        ),
        Case(
            "export to csv",
            ["export", good, "-o", str(tmp_path / "ok.csv")],
            0,
            err_has=("200 samples",),
        ),
        Case(
            "export raw, auto",
            ["export", str(raw), "--protocol", "auto", "-o", str(tmp_path / "a.csv")],
            0,
            err_has=("detected xsens",),
        ),
        Case("plot cut header", ["plot", str(logs["cut"]), "-o", str(tmp_path / "c.png")], 4),
        Case(
            "plot --lock-band 1000",
            ["plot", good, "-o", str(tmp_path / "l.png"), "--lock-band", "1000"],
            2,
            err_has=("0..90",),
        ),
        Case(
            "plot SIGINT 0.5 s", ["plot", good, "-o", str(tmp_path / "p.png")], 130, sig=INT, at=0.5
        ),
    ]
    return cases


def _other_cases(tmp_path) -> list[Case]:
    """convert, ports, servos, simulate, listen."""
    convert = ["convert", "--from", "quat", "1", "0", "0", "0"]
    scan = ["servos", "scan", "--port", "dxlsim://?ids=1", "--ids", "1", "--baud", "1000000"]
    link = tmp_path / "dxl-matrix"
    cases = [
        Case("convert >&-", convert, 1, stdout="closed", err_has=("stdout is closed",)),
        Case("convert > /dev/full", convert, 1, stdout="full", err_has=("No space",)),
        Case("convert nan", [*convert[:3], "nan", "0", "0", "0"], 2),
        Case(
            "convert 1e308",
            [*convert[:3], "1e308", "1e308", "0", "0", "--to", "quat"],
            0,
            out_has=("0.707107",),
        ),
        Case("convert zero", [*convert[:3], "0", "0", "0", "0"], 2),
        Case("convert wrong count", convert[:-1], 2, err_has=("needs 4 numbers",)),
        Case("convert --degrees on a quat", [*convert, "--degrees"], 2, err_has=("--degrees",)),
        Case("convert --from twice", [*convert, "--from", "euler:ZYX", "1", "2", "3"], 2),
        Case("ports >&-", ["ports", "--all"], 1, stdout="closed"),
        Case("ports --seconds nan", ["ports", "--probe", "--seconds", "nan"], 2),
        Case("servos scan port absent", ["servos", "scan", "--port", ABSENT, "--ids", "1"], 3),
        Case("servos scan bad ids", ["servos", "scan", "--port", ABSENT, "--ids", "x"], 2),
        Case("servos scan >&-", scan, 1, stdout="closed"),
        Case("servos torque-off", ["servos", "torque-off", *scan[2:]], 0),
        Case(
            "simulate --positions 1:99999",
            ["simulate", "servos", "--pty-link", str(tmp_path / "p"), "--positions", "1:99999"],
            2,
            err_has=("one turn",),
        ),
        Case(
            "simulate SIGINT mid-run",
            ["simulate", "servos", "--pty-link", str(link)],
            130,
            sig=INT,
            at="err:Ctrl-C to stop",
            err_has=("served",),
        ),
        Case("listen, not zenoh", ["listen", "udp"], 2, err_has=("zenoh",)),
    ]
    return cases


def _torque(sim, expected: list[bool]):
    def check(result):
        got = sim.torques()
        return None if got == expected else f"torque {got} after the command, promised {expected}"

    return check


def _undisturbed(sim):
    """The first program of a port in use: its bus never failed under the refused ones (a
    missed reply or a port that went away would show in its summary and messages), and its
    torque went off at its own end."""
    torque = _torque(sim, [False, False])

    def check(result):
        for sign in ("went away", "port gone", "in use"):
            if sign in result.err:
                return f"the first program was disturbed: its stderr says {sign!r}"
        if "0 hardware errors" not in result.out:
            return "the first program's bus had hardware errors under the refused programs"
        return torque(result)

    return check


def _gimbal_cases(servo_sims, tmp_path) -> tuple[list[list[Case]], list[Case]]:
    """goto, follow, demo, view: (lanes, refusals). Each lane shares one simulator, one case at
    a time, and reads the torque back after each; refusals never reach a bus."""
    slow = tmp_path / "slow.toml"
    slow.write_text(SLOW_GIMBAL)
    lanes = []
    for lane in range(4):
        sim = servo_sims(f"lane{lane}")
        lanes.append((sim, str(sim.link)))
    (a, la), (b, lb), (c, lc), (_, ld) = lanes

    def follow(link, *extra):
        return ["follow", "--imu-port", LIVE, "--protocol", "xsens", "--servo-port", link, *extra]

    view = ["view", "--port", LIVE, "--protocol", "xsens", "--http", "127.0.0.1:0"]
    off, on = [False, False], [True, True]
    per_lane = [
        [
            Case("follow | head", follow(la), 141, stdout="head", check=_torque(a, off)),
            Case(
                "follow SIGINT mid-run",
                follow(la),
                130,
                sig=INT,
                at="line",
                check=_torque(a, off),
                out_has=("summary",),
            ),
            Case(
                "follow SIGTERM mid-run",
                follow(la),
                143,
                sig=TERM,
                at="line",
                check=_torque(a, off),
            ),
            Case(
                "follow SIGHUP mid-run", follow(la), 129, sig=HUP, at="line", check=_torque(a, off)
            ),
            Case(
                "follow --protocol auto",
                [*follow(la)[:4], "auto", *follow(la)[5:], "--duration", "1.5"],
                0,
                err_has=("detected xsens",),
                check=_torque(a, off),
            ),
        ],
        [
            Case(
                "follow >&-",
                follow(lb),
                1,
                stdout="closed",
                err_has=("stdout is closed",),
                check=_torque(b, off),
            ),
            Case(
                "follow wrong protocol",
                [*follow(lb)[:4], "witmotion", *follow(lb)[5:], "--duration", "1.5"],
                1,
                err_has=("no IMU sample decoded",),
                check=_torque(b, off),
            ),
            Case("follow SIGINT 0.1 s", follow(lb), 130, sig=INT, at=0.1),
            Case(
                "view SIGTERM mid-run",
                [*view, "--servo-port", lb],
                143,
                sig=TERM,
                at="line",
                check=_torque(b, off),
            ),
        ],
        [
            Case(
                "goto 1e308 holds",
                ["goto", "--servo-port", lc, "--quat", "1e308,1e308,0,0", "--wait"],
                0,
                out_has=("pan",),
                check=_torque(c, on),
            ),
            Case(
                "goto SIGTERM mid-move holds",
                [
                    "goto",
                    "--servo-port",
                    lc,
                    "--config",
                    str(slow),
                    "--look-at",
                    "-1,0.2,0",
                    "--wait",
                    "--timeout",
                    "60",
                ],
                143,
                sig=TERM,
                at="err:goto: moving",
                delay=1.0,
                err_has=("holding there",),
                check=_torque(c, on),
            ),
            Case(
                "goto >&- holds the finished move",
                ["goto", "--servo-port", lc, "--quat", "1,0,0,0", "--wait"],
                1,
                stdout="closed",
                check=_torque(c, on),
            ),
            Case(
                "goto --release",
                ["goto", "--servo-port", lc, "--quat", "1,0,0,0", "--release"],
                0,
                check=_torque(c, off),
            ),
            Case(
                "goto SIGINT 0.1 s",
                ["goto", "--servo-port", lc, "--quat", "1,0,0,0"],
                130,
                sig=INT,
                at=0.1,
            ),
        ],
        [
            Case("view SIGINT 0.5 s", [*view, "--servo-port", ld], 130, sig=INT, at=0.5),
            Case(
                "view --protocol auto",
                [*view[:4], "auto", *view[5:], "--duration", "2"],
                0,
                err_has=("detected xsens",),
            ),
            Case("demo | head", ["demo", "--duration", "1.5"], 141, stdout="head"),
            Case("demo SIGINT mid-run", ["demo"], 130, sig=INT, at="line"),
            Case("demo >&-", ["demo", "--duration", "1.5"], 1, stdout="closed"),
        ],
    ]
    refusals = [
        Case("goto nan", ["goto", "--servo-port", ld, "--quat", "nan,0,0,1"], 2),
        Case("goto zero", ["goto", "--servo-port", ld, "--quat", "0,0,0,0"], 2),
        Case("goto wrong count", ["goto", "--servo-port", ld, "--look-at", "1,0"], 2),
        Case("goto servo port absent", ["goto", "--servo-port", ABSENT, "--quat", "1,0,0,0"], 3),
        Case(
            "follow IMU port absent",
            ["follow", "--imu-port", ABSENT, "--protocol", "xsens", "--servo-port", ld],
            4,
        ),
        Case("follow servo port absent", follow(ABSENT), 3),
        Case(
            "follow unknown protocol",
            [*follow(ld)[:4], "nope", *follow(ld)[5:]],
            2,
            err_has=("auto",),
        ),
        Case("view IMU port absent", [*view[:2], ABSENT, *view[3:]], 4),
        Case("demo --duration nan", ["demo", "--duration", "nan"], 2),
    ]
    return per_lane, refusals


def test_every_subcommand_under_its_faults(logs, servo_sims, held_port, tmp_path):
    """The whole matrix at once: the gimbal lanes in order on their simulators and the ports
    in use, every other case beside them at a lower priority (their timing does not matter; the
    control loops' does)."""
    lanes, refusals = _gimbal_cases(servo_sims, tmp_path)
    background = [*_io_cases(logs, tmp_path), *_other_cases(tmp_path), *refusals]
    imu, our_pid = held_port
    in_use = _ports_in_use(servo_sims("shared"), imu, our_pid, tmp_path)
    failures = run_matrix(background, lanes, [in_use])
    assert not failures, f"{len(failures)} broken promises:\n" + "\n".join(failures)


def _ports_in_use(sim, imu: str, our_pid: int, tmp_path) -> Callable[[], list[str]]:
    """The scenario of a port in use: a follow drives the servos on ``sim``; meanwhile goto,
    scan and a second follow on its servo port, and stream, record, follow and view on the IMU
    port ``imu`` (which this test process holds), are refused at once with the holder's PID.
    The first follow goes on undisturbed (a tilt axis must not drop under it)."""
    link = str(sim.link)
    following, refused = threading.Event(), threading.Event()
    first = Case(
        "the first follow keeps running",
        ["follow", "--imu-port", LIVE, "--protocol", "xsens", "--servo-port", link],
        130,
        sig=INT,
        at=refused,
        started=following,
        out_has=("summary",),
        check=_undisturbed(sim),
        timeout=400,  # it runs until the refusals are all done, however loaded the machine
    )
    cases = [
        Case(
            "goto on a servo port in use",
            ["goto", "--servo-port", link, "--quat", "1,0,0,0"],
            3,
            err_has=("is in use by another program (PID",),
        ),
        Case(
            "servos scan on a port in use",
            ["servos", "scan", "--port", link, "--ids", "1", "--baud", "1000000"],
            3,
            err_has=("is in use by another program (PID",),
        ),
        Case(
            "follow on a servo port in use",
            [
                "follow",
                "--imu-port",
                SHORT,
                "--protocol",
                "xsens",
                "--servo-port",
                link,
                "--duration",
                "2",
            ],
            3,
            err_has=("is in use by another program (PID",),
        ),
        Case(
            "stream on an IMU port in use",
            ["stream", "--port", imu, "--protocol", "xsens"],
            4,
            err_has=(f"is in use by another program (PID {our_pid}",),
        ),
        Case(
            "record on an IMU port in use",
            ["record", "--port", imu, "-o", str(tmp_path / "u.oblog")],
            4,
            err_has=(f"(PID {our_pid}",),
        ),
        Case(
            "follow on an IMU port in use",
            ["follow", "--imu-port", imu, "--protocol", "xsens", "--servo-port", ABSENT],
            4,
            err_has=("in use",),
        ),
        Case(
            "view on an IMU port in use",
            ["view", "--port", imu, "--protocol", "xsens", "--http", "127.0.0.1:0"],
            4,
            err_has=("in use",),
        ),
    ]
    for case in cases:
        case.background = True  # the first follow's loop keeps its CPU

    def scenario() -> list[str]:
        failures: list[str] = []
        runner = threading.Thread(target=lambda: failures.extend(run_cases([first], 1)))
        runner.start()
        if not following.wait(timeout=180):
            refused.set()
            runner.join()
            return [*failures, "the first follow never started following"]
        failures += run_cases(cases, 2)
        refused.set()  # now stop the first one: it kept following all along
        runner.join()
        holders = {int(m[2]) for c in cases[:3] for m in IN_USE.finditer(c.result.err)}
        if first.result and holders != {first.result.pid}:
            failures.append(f"the servo refusals named PIDs {holders}, not {first.result.pid}")
        return failures

    return scenario


def test_a_slow_reader_of_stdout_gets_every_line(logs):
    """A pipe takes part of a large write when its reader is slow (stdout unbuffered, as under
    PYTHONUNBUFFERED): the rest is written after, never dropped."""
    script = "sleep 0.5; wc -l"
    replay = subprocess.Popen(
        [*PY, "replay", str(logs["long"]), "--format", "jsonl"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=dict(ENV, PYTHONUNBUFFERED="1"),
        cwd=ROOT,
    )
    counted = subprocess.run(["sh", "-c", script], stdin=replay.stdout, capture_output=True)
    replay.stdout.close()
    _, err = replay.communicate(timeout=120)
    assert replay.returncode == 0 and b"Traceback" not in err, err
    assert int(counted.stdout) == 6000  # 60 s at 100 Hz, every line


def test_a_full_disk_ends_the_recording_in_one_line_and_it_replays(full_disk, small_disks, logs):
    """ENOSPC in the middle of a recording: `disk full: FILE keeps N records (T s)`, status 1,
    and FILE holds those N records, readable up to where the disk ran out."""
    recorded = full_disk / "r.oblog"
    # a disk of its own: the two recordings run at once, and on one shared disk the later one
    # could find it full before its first record
    streamed = small_disks("full-stream") / "s.oblog"
    cases = [
        Case(
            "record to a full disk",
            ["record", "--port", "imusim://xsens?speed=max", "-o", str(recorded)],
            1,
        ),
        Case(
            "stream --record to a full disk",
            [
                "stream",
                "--port",
                "imusim://xsens?speed=max",
                "--protocol",
                "xsens",
                "--format",
                "csv",
                "--record",
                str(streamed),
            ],
            1,
        ),
        Case(
            "export to a full disk",
            ["export", str(logs["good"]), "-o", str(full_disk / "big.jsonl")],
            1,
            err_has=("No space left",),
        ),
    ]
    failures = run_cases(cases[:2], 2)
    failures += run_cases(cases[2:], 1)
    for case, path in zip(cases[:2], (recorded, streamed), strict=True):
        found = DISK_FULL.search(case.result.err)
        if found is None:
            failures.append(f"{case.name}: no 'disk full: ...' line in {case.result.err!r}")
            continue
        assert found[1] == str(path)
        records = list(open_log(path))
        assert len(records) == int(found[2]), (len(records), found[0])
        assert records[-1].t_ns / 1e9 == pytest.approx(float(found[3]), abs=0.05)
        assert case.result.err.count("disk full") == 1
    assert not failures, "\n".join(failures)


def test_run_reports_a_failed_promise():
    """The harness itself: a broken promise is reported, not passed over."""
    from tests.cli.harness import verdict

    case = Case("convert ok", ["convert", "--from", "quat", "1", "0", "0", "0"], 2)
    result = run(case)
    assert result.status == 0
    assert "exit status 0, promised 2" in verdict(case, result)


def test_follow_over_zenoh_starts_without_a_watchdog_trip_and_names_a_missing_publisher(
    servo_sims,
):
    """Issue 9.8 and 9.11 as a user meets them: the watchdog is armed only once the loop runs
    (a Zenoh session's slow start used to trip it), and a source with no publisher is told to
    look for one, not to check a serial baud rate. Loopback endpoints only, no multicast."""
    pytest.importorskip("zenoh", reason="the zenoh extra (eclipse-zenoh) is not installed")
    from tests.zenoh.conftest import free_endpoint

    sim = servo_sims("zenoh")
    endpoint, lonely = free_endpoint(), free_endpoint()
    publisher = subprocess.Popen(
        [*PY, "stream", "--port", LIVE, "--protocol", "xsens", "--format", "jsonl",
         "--publish", "zenoh:head/imu", "--zenoh-listen", endpoint],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV, cwd=ROOT,
    )  # fmt: skip
    try:
        cases = [
            Case(
                "follow over Zenoh",
                [
                    "follow",
                    "--imu-port",
                    "zenoh:head/imu",
                    "--zenoh-connect",
                    endpoint,
                    "--servo-port",
                    str(sim.link),
                    "--duration",
                    "2",
                ],
                0,
                out_has=("summary",),
                check=lambda r: (
                    ("watchdog" in r.err and f"watchdog trip: {r.err}")
                    or _torque(sim, [False, False])(r)
                ),
            ),
            Case(
                "follow over Zenoh, no publisher",
                [
                    "follow",
                    "--imu-port",
                    "zenoh:nobody/imu",
                    "--zenoh-listen",
                    lonely,
                    "--servo-port",
                    str(sim.link),
                    "--duration",
                    "1.5",
                ],
                1,
                err_has=("no IMU sample decoded: is anything publishing on nobody/imu",),
                check=_torque(sim, [False, False]),
            ),
            Case(
                "listen, no publisher",
                ["listen", "zenoh:nobody/imu", "--zenoh-listen", lonely, "--duration", "0.5"],
                1,
                err_has=("is anything publishing on nobody/imu",),
            ),
        ]
        failures = run_cases(cases, 1)
    finally:
        publisher.send_signal(signal.SIGINT)
        _, err = publisher.communicate(timeout=20)
    assert not failures, "\n".join(failures)
    assert publisher.returncode == 130 and b"Traceback" not in err
