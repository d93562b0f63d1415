"""The BNO055/BNO08x sketches' text-line C (ob_text_line.c) against the `text` parser."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from orientbridge.protocols import get_parser
from orientbridge.protocols.checksums import xor8
from orientbridge.protocols.text import encode_line
from tests.firmware.host_build import EDGE_FLOATS, ROOT, SHARED_C, TEXT_DIRS, f32_bits

MAX = 96  # OB_TEXT_LINE_MAX


def f32(values) -> list[float]:
    """The values as the float32 the board holds, back as exact Python floats."""
    return [float(v) for v in np.asarray(values, dtype=np.float32)]


def quads(seed: int, n: int) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    edge = f32(EDGE_FLOATS)
    rows = [f32(row) for row in q] + [edge[i : i + 4] for i in range(len(edge) - 3)]
    rows += [f32(rng.uniform(-2.0, 2.0, 4)) for _ in range(n)]
    return rows


def line0(harness, rows, size=MAX):
    return harness.run([f"line0 {size} {' '.join(f32_bits(v) for v in q)}" for q in rows])


def line(harness, items, size=MAX):
    return harness.run([f"line {size} {t} {' '.join(f32_bits(v) for v in q)}" for t, q in items])


def test_untimed_lines_are_byte_identical_to_the_python_encoder(harness):
    rows = quads(seed=11, n=400)
    for q, data in zip(rows, line0(harness, rows), strict=True):
        assert data == encode_line(q), q  # 6 decimals, ties to even, NMEA checksum


@pytest.mark.parametrize("t_ms", [0, 1, 999, 1000, 1001, 65535, 86_400_000, 2**32 - 1])
def test_timed_line_prints_the_millisecond_clock_as_seconds(harness, t_ms):
    q = f32([0.5, -0.5, 0.5, -0.5])
    (data,) = line(harness, [(t_ms, q)])
    payload = f"{t_ms // 1000}.{t_ms % 1000:03d}," + ",".join(f"{v:.6f}" for v in q)
    assert data == b"$" + payload.encode() + b"*%02X\r\n" % xor8(payload.encode())
    (s,) = get_parser("text", checksum="required").feed(data, t_ns=0)
    assert s.device_t == pytest.approx(t_ms / 1000.0, abs=1e-9)
    assert s.q == pytest.approx((0.5, -0.5, 0.5, -0.5), abs=1e-12)


def test_a_stream_of_lines_decodes_to_the_quaternions_sent(harness):
    rng = np.random.default_rng(12)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    times = np.cumsum(rng.integers(1, 40, len(q)))
    items = [(int(t), f32(row)) for t, row in zip(times, q, strict=True)]
    boot = b"# orientbridge text firmware: boot text and comments are ignored\r\n"
    stream = boot + b"".join(line(harness, items))
    parser = get_parser("text")  # checksum="auto": once a line checks out, all must
    samples = parser.feed(stream, t_ns=0)
    assert len(samples) == len(items)
    np.testing.assert_allclose([s.device_t for s in samples], times / 1000.0, atol=1e-9)
    got = np.array([s.q for s in samples])
    np.testing.assert_allclose(got, q, atol=2e-6)  # 6 decimals of a float32, then normalised
    stats = parser.stats
    assert stats.checksum_errors == stats.unknown_frames == stats.bad_quaternions == 0


def test_every_single_bit_error_in_a_line_is_caught_or_harmless(harness):
    """A flipped bit either fails the checksum or breaks the line; it never changes a value."""
    (data,) = line(harness, [(4242, f32([0.1, 0.2, -0.3, 0.9]))])
    (good,) = get_parser("text").feed(data, t_ns=0)
    for i in range(1, len(data) - 2):  # the payload, '*' and the hex digits
        for bit in range(8):
            bad = bytearray(data)
            bad[i] ^= 1 << bit
            parser = get_parser("text", checksum="required")
            assert parser.feed(bytes(bad), t_ns=0) in ([], [good]), (i, bit)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_components_are_sent_and_counted_as_bad_quaternions(harness, value):
    q = [1.0, value, 0.0, 0.0]
    (data,) = line0(harness, [q])
    assert data == encode_line(q)  # "nan" / "inf" / "-inf", as Python prints them
    parser = get_parser("text", checksum="required")
    assert parser.feed(data, t_ns=0) == []
    assert parser.stats.bad_quaternions == 1 and parser.stats.checksum_errors == 0


@pytest.mark.parametrize("value", [4294967296.0, -4294967296.0, 3e38, -1e20])
def test_finite_values_too_large_to_print_are_refused(harness, value):
    assert line0(harness, [[1.0, 0.0, value, 0.0]]) == [None]
    assert line(harness, [(5, [1.0, 0.0, 0.0, value])]) == [None]


def test_a_buffer_too_small_is_refused_without_writing_past_it(harness):
    q = f32([-0.123456, -0.654321, -0.987654, -0.111111])
    worst = [-4294967040.0] * 4
    (full,) = line(harness, [(2**32 - 1, worst)])
    assert len(full) + 1 <= MAX  # OB_TEXT_LINE_MAX holds the longest line and its NUL
    (data,) = line(harness, [(123456, q)])
    sizes = range(len(data) + 2)
    # The harness reports any write past `size` (guard bytes) and a missing NUL.
    results = harness.run([f"line {n} 123456 {' '.join(f32_bits(v) for v in q)}" for n in sizes])
    assert results[: len(data) + 1] == [None] * (len(data) + 1)
    assert results[len(data) + 1] == data


def test_every_sketch_carries_the_same_tested_c():
    for stem, folders in SHARED_C.items():
        for name in (f"{stem}.h", f"{stem}.c"):
            copies = {(folder / name).read_bytes() for folder in folders}
            assert len(copies) == 1, f"{name} differs between {[f.name for f in folders]}"


def test_the_example_lines_in_the_docs_check_out():
    docs = [TEXT_DIRS[0].parent / "README.md", ROOT / "docs" / "firmware.md"]
    examples = [m for d in docs for m in re.findall(rb"\$[-0-9.,]+\*[0-9A-F]{2}", d.read_bytes())]
    assert examples
    for example in examples:
        parser = get_parser("text", checksum="required")
        assert len(parser.feed(example + b"\r\n", t_ns=0)) == 1, example
