"""The reference sketches' ``rate`` command (ob_command.c, firmware_protocols/text/SPEC.md
"Set-up"): its parser compiled on the host against the Python mirror the simulated sketches use
(`protocols.sketches`), and the three sketches built for the host, told ``rate HZ`` while they
stream."""

from __future__ import annotations

import re
import struct

import numpy as np
import pytest

from orientbridge.protocols import get_parser
from orientbridge.protocols.sketches import (
    CommandLines,
    parse_command,
    rate_command,
    rate_reply,
    sketch_rate,
)
from tests.firmware import host_build
from tests.firmware.host_build import TEAPOT_DIR, TEXT_DIRS

KINDS = {1: "query", 2: "set", 3: "unknown"}

LINES = [
    b"rate 50\n",
    b"rate\n",
    b"rate 12.5\r\n",
    b"r" + b"rate 25\n",  # a lone start key before the command
    b"rate 0\n",
    b"rate -5\n",
    b"rate 1234567\n",
    b"rate 123456\n",
    b"rate 5.\n",
    b"rate .5\n",
    b"rate .\n",
    b"rate 1.2.3\n",
    b"rate 50 \n",
    b"rate\t7\r",
    b"rate 0.0000001\n",
    b"rate 0.0000019\n",
    b"RATE 50\n",
    b"hello\n",
    b"\n\r\n",
    b"x" * 31 + b"\nrate 9\n",  # a line at the buffer's size is dropped, the next one read
    b"x" * 40 + b" rate 5\nrate 8\n",
    b"rate 3",  # no end of line: not a command yet
]


def python_commands(data: bytes) -> list[tuple[str, float | None]]:
    return [parse_command(line) for line in CommandLines().feed(data)]


def c_commands(result: bytes | None) -> list[tuple[str, float | None]]:
    out = []
    for k in range(0, len(result or b""), 5):
        kind = KINDS[result[k]]
        (hz,) = struct.unpack(">f", result[k + 1 : k + 5])
        out.append((kind, hz if kind == "set" else None))
    return out


def test_the_c_reader_parses_lines_as_the_python_mirror(harness):
    results = harness.run([f"cmd {line.hex()}" for line in LINES])
    for line, result in zip(LINES, results, strict=True):
        want = python_commands(line)
        got = c_commands(result)
        assert [k for k, _ in got] == [k for k, _ in want], line
        for (_, a), (_, b) in zip(got, want, strict=True):
            assert a == (None if b is None else pytest.approx(b, rel=1e-6)), line


def test_the_host_sends_what_the_reader_takes():
    assert rate_command(200) == b"rate 200\n"
    assert rate_command(12.5) == b"rate 12.5\n"
    assert rate_command(1 / 3) == b"rate 0.333\n"
    assert rate_command() == b"rate\n"
    for hz in (200, 12.5, 1 / 3, 0.001):
        ((kind, value),) = python_commands(rate_command(hz))
        assert kind == "set" and value == pytest.approx(hz, abs=5e-4)
    assert rate_reply(b"\x00\x01# rate=33.333\r\n$1,2") == pytest.approx(33.333)
    assert rate_reply(b"# error: send rate HZ (e.g. rate 50) or rate\r\n").startswith("error")
    assert rate_reply(b"# rate=3") is None  # not a whole line yet


def _quaternions(n: int) -> list[tuple]:
    q = np.random.default_rng(5).normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return [(0, *row) for row in q.astype(np.float32).astype(float).tolist()]


def _replies(out: bytes) -> list[str]:
    return re.findall(r"# (rate=[0-9.]+|error: [^\r]*)\r\n", out.decode("latin-1"))


SWEEP = [1, 3, 7.5, 10, 30, 33, 49, 50, 66, 99, 100, 101, 150, 200, 333, 400, 401, 1000]


@pytest.mark.parametrize(
    ("sketch_dir", "sketch"),
    [(TEXT_DIRS[0], "bno055"), (TEXT_DIRS[1], "bno08x"), (TEAPOT_DIR, "teapot")],
    ids=["bno055", "bno08x", "teapot"],
)
def test_each_sketch_answers_the_rate_it_can_as_the_simulator_does(build, sketch_dir, sketch):
    host = [(100 + 10 * k, rate_command(hz)) for k, hz in enumerate(SWEEP)]
    host += [(400, b"rate\n"), (410, b"speed 3\n")]
    out, _ = host_build.run_sketch(build(sketch_dir), _quaternions(60), host)
    want = [f"rate={sketch_rate(sketch, hz):.3f}" for hz in SWEEP]
    want += [
        f"rate={sketch_rate(sketch, SWEEP[-1]):.3f}",
        "error: send rate HZ (e.g. rate 50) or rate",
    ]
    assert _replies(out) == want


def test_the_bno055_sketch_changes_its_line_rate(build):
    host = [(1000, b"rate 50\n"), (2500, b"rate 500\n")]
    out, _ = host_build.run_sketch(build(TEXT_DIRS[0]), _quaternions(400), host)
    assert _replies(out) == ["rate=50.000", "rate=100.000"]
    times = np.array([s.device_t for s in get_parser("text").feed(out, t_ns=0)])
    gaps = np.round(np.diff(times), 6)
    assert set(gaps[times[1:] <= 1.0]) == {0.010}
    assert set(gaps[(times[:-1] >= 1.0) & (times[1:] <= 2.5)]) == {0.020}
    assert set(gaps[times[:-1] >= 2.5]) == {0.010}  # 500 Hz asked: 100 Hz, its fastest


def test_the_bno08x_sketch_asks_the_hub_for_the_new_interval(build):
    out, err = host_build.run_sketch(build(TEXT_DIRS[1]), _quaternions(300), [(500, b"rate 200\n")])
    assert _replies(out) == ["rate=200.000"]
    assert "reports_enabled 2" in err and "report_interval_us 5000" in err
    times = np.array([s.device_t for s in get_parser("text").feed(out, t_ns=0)])
    assert set(np.round(np.diff(times[times > 0.6]), 6)) == {0.005}


def test_the_teapot_sketch_sets_the_dmp_fifo_rate_between_its_frames(build):
    n = 200
    out, err = host_build.run_sketch(build(TEAPOT_DIR), _quaternions(n), [(500, b"rate 50\n")])
    assert _replies(out) == ["rate=50.000"]
    parser = get_parser("mpu6050-dmp")
    frames = parser.feed(out, t_ns=0)
    assert len(frames) == n and parser.stats.checksum_errors == 0
    # 100 Hz for 0.5 s (~50 frames), the rest at 50 Hz, then the run's 50 ms tail
    end_ms = int(re.search(r"end_ms (\d+)", err).group(1))
    assert end_ms == pytest.approx(500 + (n - 50) * 20 + 50, abs=25)
