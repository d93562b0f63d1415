"""Logs of a simulated IMU written straight to a file, for tests and benchmarks of the log tools.

`write_synth_log` writes ``seconds`` of a protocol's frames at ``rate`` Hz without a port or a
clock: as a ``.oblog`` (timed records split like a port's reads, optionally with host writes,
notes and a corrupt record) or as a raw capture (``.bin``). Everything is seeded, so the same
arguments give the same bytes. Long logs repeat a block of ``block`` samples (sequence counters
and the motion are periodic over it), so an hour of 400 Hz is written in seconds.

A BNO055 streams nothing: its log is the two-way conversation of the real driver
(`Bno055Driver`: set-up, then a read of accel, mag, gyro and quaternion per poll) with the
simulated chip (`SimulatedBno055`), on a virtual clock. Each request is a tx record at the time
it was written; the answer an rx record once the request and the answer have crossed the UART
(10 bits a byte at 115200 baud). It is polled at most at its fusion rate, 100 Hz (faster polls
read the same fusion output twice): the sample count returned says what was written.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from orientbridge.imusim.device import SimulatedImu

#: Samples encoded once and repeated for long logs (whole turns of 8- and 16-bit counters).
BLOCK = 65536
#: The BNO055's fusion output rate (Hz): the fastest a synthetic log polls it.
BNO055_FUSION_HZ = 100.0
#: What a synthetic BNO055 log reads per poll (one block of registers, 0x08..0x27).
BNO055_FIELDS = ("accel", "mag", "gyro")
#: Polls simulated once and repeated for long BNO055 logs (82 s at 100 Hz).
BNO055_BLOCK = 8192


def frame_block(protocol: str, n: int, rate: float, motion: str, seed: int, garbage: float):
    """(bytes of ``n`` frames, end offset of each frame) of a simulated ``protocol`` device."""
    imu = SimulatedImu(protocol, rate=rate, motion=motion, seed=seed, garbage=garbage)
    frames = [imu.frame(s) for s in imu.samples(0, n)]
    ends = np.cumsum([len(f) for f in frames], dtype=np.int64)
    return b"".join(frames), ends


def write_synth_log(
    path: str | os.PathLike,
    protocol: str,
    seconds: float,
    rate: float = 400.0,
    *,
    motion: str = "tumble",
    seed: int = 0,
    garbage: float = 0.0,
    max_split: int = 0,
    tx_every: int = 0,
    notes: int = 0,
    corrupt_record: int | None = None,
    block: int = BLOCK,
) -> int:
    """Write ``seconds`` of ``protocol`` at ``rate`` Hz to ``path``; returns the sample count.

    ``.oblog``: one record per frame at its time (ns since the start), or, with ``max_split``,
    the byte stream cut into records of 1 to ``max_split`` bytes (seeded) timed by the frame
    their last byte belongs to. ``tx_every``: a 2-byte host write every that many records;
    ``notes``: that many notes spread over the log; ``corrupt_record``: flip one payload byte
    of that record (its CRC then fails: a damaged stretch). Any other suffix: a raw capture.
    """
    from orientbridge.logs.base import RX, TX
    from orientbridge.logs.oblog import encode_record

    if protocol == "bno055":
        if Path(path).suffix.lower() != ".oblog" or max_split or tx_every:
            raise ValueError(
                "a BNO055 answers polls: its synthetic log is a .oblog of the conversation "
                "(no raw capture, max_split or tx_every)"
            )
        return _write_polled(path, seconds, rate, motion, seed, garbage, notes, corrupt_record,
                             block)  # fmt: skip
    n = round(seconds * rate)
    block = max(1, min(block, n))
    data, ends = frame_block(protocol, block, rate, motion, seed, garbage)
    rng = np.random.default_rng(seed + 1)
    period_ns = round(block / rate * 1e9)
    raw = Path(path).suffix.lower() != ".oblog"
    total_ns = round(n / rate * 1e9)
    note_times = [total_ns * (k + 1) // (notes + 1) for k in range(notes)]
    with open(path, "wb", buffering=1 << 20) as f:
        if not raw:
            f.write(_synth_header(protocol, 921600))
        written, index = 0, 0
        while written < n:
            count = min(block, n - written)
            end = int(ends[count - 1])
            if raw:
                f.write(data[:end])
                written += count
                continue
            k = np.arange(written, written + count)
            t_ns = (written // block) * period_ns + np.rint((k % block) / rate * 1e9)
            if max_split:
                cuts = np.cumsum(rng.integers(1, max_split + 1, size=end))
                cuts = np.concatenate(([0], cuts[cuts < end], [end]))
            else:
                cuts = np.concatenate(([0], ends[:count]))
            # a record is stamped with the time of the frame its last byte belongs to
            owner = np.searchsorted(ends[:count], cuts[1:] - 1, side="right")
            times = t_ns.astype(np.int64)[np.minimum(owner, count - 1)].tolist()
            for a, b, t in zip(cuts[:-1].tolist(), cuts[1:].tolist(), times, strict=True):
                _write_notes(f, note_times, t, notes)
                blob = encode_record(RX, data[a:b], t)
                f.write(_corrupted(blob) if index == corrupt_record else blob)
                index += 1
                if tx_every and index % tx_every == 0:
                    f.write(encode_record(TX, b"\x10\x20", t))
            written += count
    return n


def _synth_header(protocol: str, baud: int) -> bytes:
    """The .oblog header of a synthetic log: a fixed start (2026-01-01 UTC), version "synth"."""
    from orientbridge.logs.oblog import encode_header, new_header

    header = new_header(protocol=protocol, baud=baud, port=f"imusim://{protocol}")
    header.start_wall = "2026-01-01T00:00:00.000000Z"
    header.start_wall_ns = 1767225600 * 10**9
    header.orientbridge_version = "synth"
    return encode_header(header)


def _write_notes(f, note_times: list[int], t_ns: int, notes: int) -> None:
    """Write the notes due at or before ``t_ns`` (taken from ``note_times``, numbered 0 to
    ``notes - 1`` in order)."""
    from orientbridge.logs.base import NOTE
    from orientbridge.logs.oblog import encode_record

    while note_times and note_times[0] <= t_ns:
        text = f"note {notes - len(note_times)}".encode()
        f.write(encode_record(NOTE, text, note_times.pop(0)))


def _corrupted(blob: bytes) -> bytes:
    """An encoded record with its first payload byte flipped (its CRC no longer holds)."""
    return blob[:16] + bytes([blob[16] ^ 0xFF]) + blob[17:]


# --------------------------------------------------------------------------- a polled BNO055

_UART_BAUD = 115200


def _wire_ns(size: int) -> int:
    """Time (ns) ``size`` bytes take on the BNO055's UART (8N1: 10 bits a byte)."""
    return size * 10 * 1_000_000_000 // _UART_BAUD


def bno055_conversation(
    polls: int, rate: float, motion: str = "tumble", seed: int = 0, garbage: float = 0.0
):
    """(set-up, polls): the driver's conversation with a simulated BNO055 as lists of
    (t_ns, direction, bytes, samples decoded from them); each poll is its request and its
    answer (``garbage``: the probability that 1 to 8 random bytes precede an answer on the
    line). ``polls`` polls at ``rate`` Hz (at most `BNO055_FUSION_HZ`), along ``motion``."""
    from orientbridge.logs.base import RX, TX
    from orientbridge.protocols.bno055.driver import Bno055Driver
    from orientbridge.protocols.bno055.parser import Bno055Parser
    from orientbridge.protocols.bno055.sim import SimulatedBno055, SimulatedBno055Port

    rate = min(rate, BNO055_FUSION_HZ)
    truth = _Truth(SimulatedImu("bno055", rate=rate, motion=motion, seed=seed), rate)
    now = [0]  # the virtual clock, ns
    chip = SimulatedBno055(truth.orientation, sensors=truth.sensors)
    port = SimulatedBno055Port(chip, clock=lambda: now[0] / 1e9)
    parser = Bno055Parser()
    driver = Bno055Driver(port, parser, rate_hz=rate, fields=BNO055_FIELDS,
                          clock=lambda: now[0])  # fmt: skip
    rng = np.random.default_rng(seed)
    setup: list[tuple[int, str, bytes]] = []
    done: list[tuple[int, str, bytes]] = []
    seen = 0
    driver.start()
    while len(done) < 2 * polls:
        records, seen = port.records[seen:], len(port.records)
        sent = [data for _, direction, data in records if direction == "tx"]
        if not sent:  # nothing asked: on to the next poll, or 1 ms on (set-up, timeouts)
            step = now[0] + 1_000_000
            due = driver.next_poll_ns if driver.ready else None
            now[0] = due if due is not None and now[0] < due < step else step
            driver.poll(now[0])
            continue
        out = done if driver.ready else setup
        out.append((now[0], TX, b"".join(sent), 0))
        answer = port.read(port.in_waiting)
        if answer:
            if garbage and rng.random() < garbage:
                junk = rng.integers(0, 256, size=int(rng.integers(1, 9)), dtype=np.uint8)
                answer = junk.tobytes() + answer
            now[0] += _wire_ns(sum(map(len, sent)) + len(answer))
            out.append((now[0], RX, answer, len(parser.feed(answer, now[0]))))
        driver.poll(now[0])
    return setup, done[: 2 * polls]


class _Truth:
    """The motion at the poll times, computed a few thousand polls at a time (the chip asks
    for one time at a time)."""

    def __init__(self, imu, rate: float):
        self.imu, self.period_ns = imu, round(1e9 / rate)
        self._at: dict[int, tuple] = {}

    def _sample(self, t: float):
        key = round(t * 1e9)
        if key not in self._at:
            if len(self._at) > 1 << 16:
                self._at.clear()
            times = key + self.period_ns * np.arange(4096)
            for at, sample in zip(times.tolist(), self.imu.samples_at(times / 1e9), strict=True):
                self._at[at] = sample
        return self._at[key]

    def orientation(self, t: float):
        return self._sample(t).q

    def sensors(self, t: float):
        sample = self._sample(t)
        return sample.gyro, sample.mag


def _write_polled(path, seconds, rate, motion, seed, garbage, notes, corrupt_record, block):
    """`write_synth_log` for a BNO055: its set-up, then polls (a block of them repeated)."""
    from orientbridge.logs.oblog import encode_record
    from orientbridge.protocols.bno055.parser import Bno055Parser

    rate = min(rate, BNO055_FUSION_HZ)
    n = round(seconds * rate)
    count = max(1, min(block, BNO055_BLOCK, n))
    setup, polls = bno055_conversation(count + 1, rate, motion, seed, garbage)
    period = polls[2 * count][0] - polls[0][0]  # a block of polls, from request to request
    # a corrupt record is skipped by the replay: a parser then counts what it decodes
    parser = Bno055Parser() if corrupt_record is not None else None
    samples, index = 0, 0
    total_ns = polls[0][0] + round(n / rate * 1e9)
    note_times = [total_ns * (k + 1) // (notes + 1) for k in range(notes)]
    with open(path, "wb", buffering=1 << 20) as f:
        f.write(_synth_header("bno055", _UART_BAUD))
        for shift, (t, direction, data, decoded) in _repeated(setup, polls[: 2 * count], period):
            t += shift
            if direction == "rx" and samples >= n:
                break
            _write_notes(f, note_times, t, notes)
            blob = encode_record(direction, data, t)
            if index == corrupt_record:
                blob = _corrupted(blob)
            elif parser is None:
                samples += decoded
            elif direction == "tx":
                parser.feed_tx(data)
            else:
                samples += len(parser.feed(data, t))
            f.write(blob)
            index += 1
    return samples


def _repeated(setup, polls, period):
    """(shift, record) of the set-up once, then the polls over and over, ``period`` ns apart."""
    for record in setup:
        yield 0, record
    shift = 0
    while True:
        for record in polls:
            yield shift, record
        shift += period
