"""A synthetic BNO055 log: the real driver's conversation with the simulated chip, timed as
the UART carries it, replayed like any two-way recording (in chunks of any size)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orientbridge.export.chunks import LogChunks
from orientbridge.imusim.device import SimulatedImu
from orientbridge.imusim.synth_log import BNO055_FUSION_HZ, _wire_ns, write_synth_log
from orientbridge.logs import RX, TX, open_log
from orientbridge.protocols.bno055.parser import read_request


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("bno055") / "b.oblog"
    n = write_synth_log(path, "bno055", 3.0, 400.0, garbage=0.02, seed=4, block=120)
    return path, n


def test_it_is_polled_no_faster_than_the_chip_fuses(log):
    path, n = log
    assert n == round(3.0 * BNO055_FUSION_HZ)  # 400 Hz asked: 100 Hz is what the chip gives
    polls = [r for r in open_log(path) if r.direction == TX and r.data == read_request(0x08, 32)]
    gaps = np.diff([r.t_ns for r in polls])
    assert len(polls) >= n and gaps.min() >= 1e9 / BNO055_FUSION_HZ - 1


def test_every_answer_follows_its_request_after_the_wire_time(log):
    path, _ = log
    records = [r for r in open_log(path) if r.direction in (RX, TX)]
    assert records[0].direction == TX  # the host speaks first: the chip never streams
    for request, answer in zip(records[::2], records[1::2], strict=False):
        assert (request.direction, answer.direction) == (TX, RX)
        wire = _wire_ns(len(request.data) + len(answer.data))
        assert answer.t_ns - request.t_ns == wire


def test_the_replay_gives_the_samples_counted_along_the_motion(log):
    path, n = log
    with LogChunks(path) as chunks:
        samples = [s for chunk in chunks for s in chunk.as_samples()]
        stats = chunks.stats
    assert len(samples) == n and stats.samples == n and stats.bad_quaternions == 0
    assert stats.skipped_bytes > 0  # the line noise asked for (garbage) was counted, skipped
    # the chip sampled the motion when each poll arrived: Q14 registers, same sign
    truth = SimulatedImu("bno055", rate=BNO055_FUSION_HZ, motion="tumble", seed=4)
    polls = [r.t_ns for r in open_log(path) if r.direction == TX and r.data[1] == 0x01]
    q = np.array([s.q for s in samples[:50]])
    t_rx = np.array([s.t_ns for s in samples[:50]])
    asked = np.array([max(t for t in polls if t < at) for at in t_rx])
    want = np.array([s.q for s in truth.samples_at(asked / 1e9)])
    want *= np.sign(want[:, :1])
    np.testing.assert_allclose(q, want, atol=2e-4)
    assert all(s.accel is not None and s.gyro is not None and s.mag is not None for s in samples)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chunk=st.integers(1, 3000))
def test_chunks_of_any_size_give_the_same_samples(log, chunk):
    path, _ = log

    def decoded(size):
        with LogChunks(path, chunk_bytes=size) as chunks:
            rows = [(s.t_ns, s.q, s.accel) for c in chunks for s in c.as_samples()]
            return rows, chunks.stats

    assert decoded(chunk) == decoded(None)


def test_a_raw_capture_of_a_polled_chip_is_refused(tmp_path):
    with pytest.raises(ValueError, match="answers polls"):
        write_synth_log(tmp_path / "b.bin", "bno055", 1.0)
