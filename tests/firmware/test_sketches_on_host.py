"""The sketches themselves (.ino) built for the host and run against scripted fake sensors.

`sketch_host/` holds stand-ins for the Arduino core and fakes of the vendor libraries with
their method names. Each sketch's setup() and loop() run on a simulated millisecond clock, and
what it prints over "Serial" goes to orientbridge's parsers and protocol detection, so the
sketch logic (component order, counter, pacing, comment lines, reset handling) is tested along
with the framing C.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from orientbridge.protocols import get_parser
from orientbridge.protocols.detect import detect
from tests.firmware import host_build
from tests.firmware.host_build import TEAPOT_DIR, TEXT_DIRS

QUATERNION, OTHER_REPORT, RESET = 0, 1, 2


def unit_quaternions(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.astype(np.float32).astype(float)  # what a float on the board holds


def script_of(q: np.ndarray) -> list[tuple]:
    return [(QUATERNION, *row) for row in q.tolist()]


def test_mpu6050_sketch_streams_teapot_frames_with_a_wrapping_counter(build):
    q = unit_quaternions(300, seed=41)
    out, _ = host_build.run_sketch(build(TEAPOT_DIR), script_of(q))
    assert out.startswith(b"# orientbridge mpu6050-dmp firmware")  # boot text, then binary
    parser = get_parser("mpu6050-dmp")
    samples = parser.feed(out, t_ns=0)
    assert [s.seq for s in samples] == [k & 0xFF for k in range(len(q))]
    # The frame keeps the high 16 bits of the DMP's Q30 words: within 2^-14 before normalising.
    np.testing.assert_allclose([s.q for s in samples], q, atol=3.0 / 16384)
    assert parser.stats.checksum_errors == 0
    assert detect(out).protocol == "mpu6050-dmp"
    assert detect(out[len(out) // 3 :]).protocol == "mpu6050-dmp"  # port opened mid-stream


def test_bno055_sketch_prints_checked_lines_at_100_hz(build):
    q = unit_quaternions(250, seed=42)
    out, _ = host_build.run_sketch(build(TEXT_DIRS[0]), script_of(q))
    assert b"\r\n# calibration system=3 gyro=3 accel=3 mag=3\r\n" in out  # every 2 s
    parser = get_parser("text")
    samples = parser.feed(out, t_ns=0)
    got = np.array([s.q for s in samples])
    np.testing.assert_allclose(got[: len(q)], q, atol=2e-6)  # 6 decimals, then normalised
    np.testing.assert_allclose(got[len(q) :], np.repeat(q[-1:], len(got) - len(q), 0), atol=2e-6)
    times = np.array([s.device_t for s in samples])
    np.testing.assert_allclose(np.diff(times), 0.010, atol=1e-9)  # one line per 10 ms
    stats = parser.stats
    assert stats.checksum_errors == stats.unknown_frames == stats.bad_quaternions == 0
    assert detect(out).protocol == "text"
    assert detect(out[777:]).protocol == "text"


def test_bno08x_sketch_reorders_to_scalar_first_skips_other_reports_and_survives_a_reset(build):
    q = unit_quaternions(200, seed=43)
    script = []
    for k, row in enumerate(script_of(q)):
        script.append(row)
        if k % 7 == 3:
            script.append((OTHER_REPORT, 9.0, 9.0, 9.0, 9.0))  # e.g. an accelerometer report
        if k == 120:
            script.append((RESET, 0.0, 0.0, 0.0, 0.0))
    out, err = host_build.run_sketch(build(TEXT_DIRS[1]), script)
    assert b"\r\n# BNO08x was reset: enabling the report again\r\n" in out
    assert "reports_enabled 2" in err  # once at start, once after the reset
    parser = get_parser("text")
    samples = parser.feed(out, t_ns=0)
    # The fake hands the sketch (i, j, k, real) like the chip; the line must be (w, x, y, z).
    np.testing.assert_allclose([s.q for s in samples], q, atol=2e-6)
    assert np.all(np.diff([s.device_t for s in samples]) >= 0)
    stats = parser.stats
    assert stats.checksum_errors == stats.unknown_frames == stats.bad_quaternions == 0
    assert detect(out).protocol == "text"


STUCK_BUS = 3


@pytest.mark.parametrize("sketch", [TEAPOT_DIR, *TEXT_DIRS], ids=lambda d: d.name)
def test_a_stuck_i2c_bus_gives_the_error_line_not_a_silent_hang(build, sketch):
    """SDA held low (an unpowered breakout clamping the lines, a short): the AVR core's Wire
    has no timeout by default and would spin forever after the banner, so the sketch must set
    one and then print its `# error:` line like for a sensor that does not answer."""
    program = build(sketch)
    try:
        out, _ = host_build.run_sketch(program, [(STUCK_BUS, 0.0, 0.0, 0.0, 0.0)])
    except subprocess.CalledProcessError as hung:
        pytest.fail(f"{sketch.name}: {hung.stderr.decode().strip()}; it printed {hung.stdout!r}")
    assert out.startswith(b"# orientbridge")
    assert b"\r\n# error: no " in out
    parser = get_parser("text" if sketch in TEXT_DIRS else "mpu6050-dmp")
    assert parser.feed(out, t_ns=0) == []
    assert parser.stats.checksum_errors == 0
