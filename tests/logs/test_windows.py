"""Time windows (--from/--to): only that part of the log is read (a .oblog is bisected by time,
a raw capture starts at the byte of that wire time), and the samples are those of the whole
log's decode inside the window."""

import json

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.export.chunks import LogChunks
from orientbridge.imusim.synth_log import write_synth_log
from orientbridge.logs import open_log
from orientbridge.logs.oblog import READ_BLOCK


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("windows")
    oblog, raw = folder / "x.oblog", folder / "x.bin"
    write_synth_log(oblog, "xsens", 120.0, 200.0, garbage=0.01, max_split=60, corrupt_record=9000)
    write_synth_log(raw, "bno08x-rvc", 120.0, 200.0, garbage=0.01)
    return oblog, raw


def times(path, protocol, **window):
    log = LogChunks(path, protocol, **window)
    got = [c.t_ns for c in log]
    return (np.concatenate(got) if got else np.zeros(0, np.int64)), log


@pytest.mark.parametrize("which, protocol", [(0, "xsens"), (1, "bno08x-rvc")])
@pytest.mark.parametrize("window", [(30.0, 40.0), (0.0, 1.0), (119.0, 200.0), (50.0, None)])
def test_a_window_holds_the_whole_decode_inside_it(logs, which, protocol, window):
    path = logs[which]
    full, _ = times(path, protocol)
    start, stop = (None if w is None else round(w * 1e9) for w in window)
    got, _ = times(path, protocol, start_ns=start, stop_ns=stop)
    keep = (full >= (start or 0)) & (full <= (stop if stop is not None else full.max()))
    np.testing.assert_array_equal(got, full[keep])


def test_a_short_window_reads_a_small_part_of_the_file(logs):
    path = logs[0]
    reader = open_log(path)
    _, log = times(path, "xsens", start_ns=60 * 10**9, stop_ns=61 * 10**9, reader=reader)
    first = reader._seek_to
    assert first is not None and first > 0
    read = reader.offset - first  # the bytes read past the place the bisection found
    window_bytes = reader.size / 120  # one second of the two minutes
    assert read < window_bytes + 2 * READ_BLOCK and log.samples == 201
    assert first > reader.size * 59 / 120 - (1 << 16)  # the bisection stopped close before


def test_a_short_window_of_a_raw_capture_stops_reading_after_it(logs):
    """A raw capture's window is a byte range at the wire rate: reading starts a frame before
    it and ends with the first record begun after it."""
    path = logs[1]
    reader = open_log(path)
    got, log = times(path, "bno08x-rvc", start_ns=10 * 10**9, stop_ns=11 * 10**9, reader=reader)
    per_second = log.baud / 10  # bytes of wire time
    assert len(got) > 0 and got.max() <= 11 * 10**9
    assert reader.offset < 11 * per_second + (1 << 16) + 4096 < reader.size / 2  # a block more


def test_seeking_lands_on_record_boundaries_through_damage(tmp_path):
    path = tmp_path / "d.oblog"
    write_synth_log(path, "witmotion", 60.0, 100.0, max_split=7, corrupt_record=20000)
    blob = bytearray(path.read_bytes())
    for at in range(len(blob) // 7, len(blob), len(blob) // 5):  # garbage at bisection points
        blob[at : at + 300] = bytes(range(256)) + bytes(44)
    path.write_bytes(bytes(blob))
    full = [r for r in open_log(path)]
    for t in (5, 17, 33, 58):
        reader = open_log(path)
        reader.seek_time(t * 10**9)
        records = list(reader)
        want = [r for r in full if r.t_ns >= t * 10**9]
        assert records[-len(want) :] == want and records[0].t_ns <= t * 10**9


def test_cli_windows_seconds_iso_and_refusals(logs, tmp_path, capsys):
    path = str(logs[0])
    assert main(["replay", path, "--format", "jsonl", "--from", "10", "--to", "12"]) == 0
    lines = capsys.readouterr().out.splitlines()
    t = [json.loads(line)["t"] for line in lines]
    assert len(t) >= 400 and min(t) >= 10 and max(t) <= 12
    out = tmp_path / "w.jsonl"
    iso = ["--from", "2026-01-01T00:00:10Z", "--to", "2026-01-01T00:00:12"]
    assert main(["export", path, "-o", str(out), "--quiet", *iso]) == 0
    assert out.read_text().splitlines() == lines
    for argv, said in (
        (["--from", "soon"], "neither seconds nor an ISO time"),
        (["--from", "12", "--to", "10"], "swap them"),
        (["--to", "nan"], "--to must be a number"),
    ):
        assert main(["replay", path, "--format", "jsonl", *argv]) == 2
        assert said in capsys.readouterr().err
    raw = str(logs[1])
    assert main(["export", raw, "--protocol", "bno08x-rvc", "-o", str(out), *iso]) == 2
    assert "does not know when it started" in capsys.readouterr().err
