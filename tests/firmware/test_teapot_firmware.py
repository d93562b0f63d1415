"""The MPU6050 sketch's teapot framing C (ob_teapot.c) against the `mpu6050-dmp` parser."""

from __future__ import annotations

import itertools
import math
import struct

import numpy as np
import pytest

from orientbridge.protocols import Sample, get_parser, get_protocol, mpu6050_dmp
from orientbridge.protocols.conversions import clamp_i16
from tests.firmware.host_build import f32_bits

NAME = "mpu6050-dmp"
EXTREMES = (-32768, -32767, -16385, -16384, -16383, -1, 0, 1, 16383, 16384, 16385, 32767)


def unit_quaternions(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def teapot(harness, cases):
    return harness.run([f"teapot {c} {' '.join(map(str, q))}" for c, q in cases])


def test_frames_are_byte_identical_to_the_parsers_layout(harness):
    rng = np.random.default_rng(1)
    corners = itertools.product(EXTREMES, repeat=4)  # every combination of the int16 edges
    cases = [(k & 0xFF, q) for k, q in enumerate(corners)]
    cases += [
        (int(c), tuple(int(v) for v in q))
        for c, q in zip(
            rng.integers(0, 256, 300), rng.integers(-32768, 32768, (300, 4)), strict=True
        )
    ]
    for (count, q14), data in zip(cases, teapot(harness, cases), strict=True):
        assert data == mpu6050_dmp.frame(count, q14)
        assert len(data) == mpu6050_dmp.FRAME_LEN


def test_unit_quaternions_decode_with_their_counter_wrapping_at_256(harness):
    q = unit_quaternions(600, seed=2)
    q14 = np.round(q * 16384).astype(int)
    cases = [(k & 0xFF, tuple(row)) for k, row in enumerate(q14.tolist())]
    stream = b"".join(teapot(harness, cases))
    parser = get_parser(NAME)
    samples = parser.feed(stream, t_ns=0)
    assert len(samples) == len(cases)
    assert [s.seq for s in samples] == [k & 0xFF for k in range(len(cases))]
    got = np.array([s.q for s in samples])
    want = q14 / np.linalg.norm(q14, axis=1, keepdims=True)
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert np.all(np.abs(got - q) < 2.0 / 16384)  # Q14 rounding, after normalising
    assert parser.stats.checksum_errors == 0 and parser.stats.skipped_bytes == 0


def test_sign_extremes_and_near_plus_minus_one_decode(harness):
    cases = [
        (7, (16384, 0, 0, 0)),
        (8, (-16384, 0, 0, 0)),  # the same rotation, sent as is
        (9, (0, -16384, 0, 0)),
        (10, (0, 0, 0, 16384)),
        (11, (16383, 1, -1, 0)),
        (12, (-16383, -1, 1, 0)),
        (13, (11585, -11585, 0, 0)),  # 90 deg about -x
        (14, (-8192, 8192, -8192, 8192)),
    ]
    samples = get_parser(NAME).feed(b"".join(teapot(harness, cases)), t_ns=0)
    assert [s.seq for s in samples] == [c for c, _ in cases]
    for (_, q14), s in zip(cases, samples, strict=True):
        n = math.sqrt(sum(v * v for v in q14))
        assert s.q == pytest.approx(tuple(v / n for v in q14), abs=1e-15)


def test_dmp_packet_gives_the_high_halves_of_the_q30_words(harness):
    rng = np.random.default_rng(3)
    packets = rng.integers(0, 256, (200, 16), dtype=np.uint8)
    packets[0] = 0xFF
    packets[1] = 0x00
    packets[2, ::4] = 0x80
    frames = harness.run([f"dmp {k} {p.tobytes().hex()}" for k, p in enumerate(packets)])
    for k, (p, data) in enumerate(zip(packets, frames, strict=True)):
        high = struct.unpack(">4h", bytes(p[[0, 1, 4, 5, 8, 9, 12, 13]]))
        assert data == mpu6050_dmp.frame(k, high)


def test_dmp_q30_quaternions_reach_the_host_within_one_q14_step(harness):
    q = unit_quaternions(300, seed=4)
    q30 = np.clip(np.round(q * 2**30), -(2**31), 2**31 - 1).astype(np.int64)
    packets = [struct.pack(">4i", *row) for row in q30.tolist()]
    frames = harness.run([f"dmp {k & 0xFF} {p.hex()}" for k, p in enumerate(packets)])
    samples = get_parser(NAME).feed(b"".join(frames), t_ns=0)
    assert len(samples) == len(q)
    np.testing.assert_allclose(np.array([s.q for s in samples]), q, atol=3.0 / 16384)


def test_float_conversion_rounds_like_the_python_encoder(harness):
    """ob_teapot_q14_from_float == clamp_i16(v * 16384), the rule of `encode_sample`."""
    ties = [(k + 0.5) / 16384 for k in range(-6, 6)]
    edges = [
        1.0,
        -1.0,
        0.99999,
        -0.99999,
        1.99993896484375,
        1.9999694824,
        2.0,
        -2.0,
        -2.0001,
        3.5,
        -1e30,
        1e30,
        math.inf,
        -math.inf,
        -0.0,
        1e-45,
        2**-15,
        -(2**-15),
    ]
    rng = np.random.default_rng(5)
    values = [float(np.float32(v)) for v in [*ties, *edges, *rng.uniform(-2.5, 2.5, 400)]]
    quads = [values[i : i + 4] for i in range(0, len(values) - 3, 4)]
    frames = harness.run([f"teapotf 0 {' '.join(f32_bits(v) for v in q)}" for q in quads])
    for q, data in zip(quads, frames, strict=True):
        want = tuple(
            clamp_i16(v * 16384.0) if math.isfinite(v) else (32767 if v > 0 else -32768) for v in q
        )
        assert data == mpu6050_dmp.frame(0, want), q


def test_float_quaternions_frame_exactly_like_encode_sample(harness):
    q = unit_quaternions(200, seed=6).astype(np.float32).astype(float)
    cmds = [f"teapotf {k & 0xFF} {' '.join(f32_bits(v) for v in row)}" for k, row in enumerate(q)]
    encode = get_protocol(NAME).encode_sample
    for k, (row, data) in enumerate(zip(q.tolist(), harness.run(cmds), strict=True)):
        assert data == encode(Sample(NAME, tuple(row), 0, seq=k))


def test_nan_quaternion_becomes_the_zero_frame_the_host_counts_as_bad(harness):
    nan = f32_bits(math.nan)
    one = f32_bits(1.0)
    frames = harness.run([f"teapotf 5 {nan} {nan} {nan} {nan}", f"teapotf 6 {one} {nan} 0 0"])
    assert frames[0] == mpu6050_dmp.frame(5, (0, 0, 0, 0))
    parser = get_parser(NAME)
    samples = parser.feed(b"".join(frames), t_ns=0)
    assert parser.stats.bad_quaternions == 1
    # A single NaN component reads as 0: the rest still makes a (valid) rotation.
    assert [(s.seq, s.q) for s in samples] == [(6, (1.0, 0.0, 0.0, 0.0))]
