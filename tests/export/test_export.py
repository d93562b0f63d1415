"""`orientbridge export`: JSONL is the replay format, CSV reads back as a table, refusals."""

import csv
import json
import math
import shutil
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from orientbridge.cli import main
from orientbridge.export import export_log
from orientbridge.export.csv_file import csv_columns
from orientbridge.logs import RX, open_log

from .conftest import FIRMWARE


def run(capsys, *args):
    status = main([str(a) for a in args])
    return status, capsys.readouterr()


def test_jsonl_export_is_the_replay_output(xsens_log, tmp_path, capsys):
    out = tmp_path / "x.jsonl"
    status, res = run(capsys, "export", xsens_log, "--protocol", "xsens", "-o", out)
    assert status == 0 and "wrote" in res.err
    status, replay = run(capsys, "replay", xsens_log, "--protocol", "xsens", "--format", "jsonl")
    assert status == 0
    exported = out.read_text().splitlines()
    assert exported == replay.out.splitlines() and len(exported) == 501


def test_raw_capture_exports_with_null_times(tmp_path, capsys):
    capture = FIRMWARE / "bno08x-rvc" / "captures" / "synthetic_stream.bin"
    expected = (capture.parent / "synthetic_stream.expected.jsonl").read_text().splitlines()
    out = tmp_path / "rvc.jsonl"
    status, res = run(capsys, "export", capture, "--protocol", "bno08x-rvc", "-o", out)
    assert status == 0 and "raw capture without timing" in res.err
    got = [json.loads(line) for line in out.read_text().splitlines()]
    want = [json.loads(line) for line in expected]
    assert len(got) == len(want) and all(g["t"] is None for g in got)
    for g, w in zip(got, want, strict=True):
        assert g["q"] == pytest.approx(w["q"], abs=1e-9)


def test_csv_header_and_rows(xsens_log, tmp_path, capsys):
    out = tmp_path / "x.csv"
    status, _ = run(capsys, "export", xsens_log, "--protocol", "xsens", "-o", out, "--euler", "ZYX")
    assert status == 0
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
        f.seek(0)
        header = next(csv.reader(f))
    assert header[:7] == ["t", "device_t", "seq", "qw", "qx", "qy", "qz"]
    assert header == csv_columns("ZYX") and len(rows) == 501
    jsonl = tmp_path / "x.jsonl"
    export_log(xsens_log, jsonl, "xsens")
    records = [json.loads(line) for line in jsonl.read_text().splitlines()]
    for row, rec in zip(rows, records, strict=True):
        assert float(row["t"]) == rec["t"] and int(row["seq"]) == rec["seq"]
        assert [float(row[k]) for k in ("qw", "qx", "qy", "qz")] == rec["q"]
        assert [float(row[f"accel_{a}"]) for a in "xyz"] == rec["accel"]
        assert row["device_euler_1_deg"] == "" and row["protocol"] == "xsens"
    # the angle columns against scipy (oracle): intrinsic ZYX, degrees; away from the lock
    q = np.array([[float(r[k]) for k in ("qw", "qx", "qy", "qz")] for r in rows])
    angles = np.array([[float(r[f"euler_ZYX_{k}_deg"]) for k in (1, 2, 3)] for r in rows])
    margin = np.array([float(r["gimbal_margin_deg"]) for r in rows])
    ok = margin > 1.0
    want = Rotation.from_quat(q[ok][:, [1, 2, 3, 0]]).as_euler("ZYX", degrees=True)
    diff = (angles[ok] - want + 180.0) % 360.0 - 180.0
    assert np.abs(diff).max() < 1e-6
    pitch = np.degrees(np.arcsin(np.clip(2 * (q[:, 0] * q[:, 2] - q[:, 1] * q[:, 3]), -1, 1)))
    assert margin == pytest.approx(90.0 - np.abs(pitch), abs=1e-4)  # arcsin: ill-conditioned at 90
    assert margin.min() < 1.0  # the zenith pass reaches the lock


def test_csv_reads_with_pandas_as_is(xsens_log, tmp_path):
    pd = pytest.importorskip("pandas", reason="pandas not installed (it is in the test extra)")
    out = tmp_path / "x.csv"
    export_log(xsens_log, out, "xsens")
    frame = pd.read_csv(out)
    assert list(frame.columns[:7]) == ["t", "device_t", "seq", "qw", "qx", "qy", "qz"]
    assert frame["qw"].dtype.kind == "f" and len(frame) == 501


def test_damaged_log_exports_what_was_valid_and_says_what_was_not(xsens_log, tmp_path, capsys):
    damaged = tmp_path / "damaged.oblog"
    shutil.copy(xsens_log, damaged)
    data = bytearray(damaged.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 40] = b"\x00" * 40  # a corrupt stretch inside
    damaged.write_bytes(bytes(data[:-30]))  # and a torn last record
    out = tmp_path / "d.jsonl"
    status, res = run(capsys, "export", damaged, "--protocol", "xsens", "-o", out)
    assert status == 0
    assert "damaged, not exported" in res.err and "damaged tail" in res.err
    got = [json.loads(line) for line in out.read_text().splitlines()]
    # every record that survived is exported: as many samples as its rx bytes hold frames
    log = open_log(damaged)
    rx = sum(len(r.data) for r in log if r.direction == RX)
    assert len(log.damage) == 2
    assert 400 < len(got) < 501 and len(got) == rx // 88
    seqs = [g["seq"] for g in got]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


def test_refusals_say_what_to_type(xsens_log, tmp_path, capsys):
    status, res = run(capsys, "export", xsens_log, "--protocol", "xsens", "-o", tmp_path / "x.txt")
    assert status == 2 and "-o run.mcap" in res.err
    status, res = run(capsys, "export", xsens_log, "--protocol", "nope", "-o", tmp_path / "x.csv")
    assert status == 2 and "unknown protocol" in res.err
    status, res = run(capsys, "export", xsens_log, "--protocol", "xsens", "-o", "/no/dir/x.csv")
    assert status == 2 and "does not exist" in res.err
    missing = tmp_path / "none.oblog"
    status, res = run(capsys, "export", missing, "--protocol", "xsens", "-o", tmp_path / "x.csv")
    assert status == 4 and "no such log file" in res.err  # the source (docs/cli.md)
    status, res = run(capsys, "export", xsens_log, "-o", tmp_path / "x.csv", "--euler", "ZZX")
    assert status == 2 and "--euler ZYX" in res.err
    raw = tmp_path / "capture.bin"  # a raw capture names no protocol: say how to give one
    raw.write_bytes(b"\xfa\xff\x36")
    status, res = run(capsys, "export", raw, "-o", tmp_path / "x.csv")
    assert status != 0 and "--protocol NAME or --protocol auto" in res.err
    status, res = run(capsys, "plot", raw, "-o", tmp_path / "x.png")
    assert status != 0 and "--protocol NAME or --protocol auto" in res.err
    status, res = run(capsys, "export", xsens_log, "--protocol", "um7", "-o", tmp_path / "u.csv")
    # no sample decoded is a failure (docs/cli.md), said with the advice
    assert status == 1 and "wrong --protocol? (--protocol auto finds out)" in res.err
    # a tf from a frame to itself, or to a nameless frame, is one Foxglove cannot place
    out = tmp_path / "x.mcap"
    for frames in (["--frame-id", "world"], ["--parent-frame", ""], ["--frame-id", " "]):
        status, res = run(capsys, "export", xsens_log, "-o", out, *frames)
        assert status == 2 and "--parent-frame world --frame-id imu_link" in res.err
        assert not out.exists()


def test_missing_extra_names_the_pip_install(xsens_log, tmp_path, capsys, monkeypatch):
    # a None entry in sys.modules makes the import fail, as when the package is not installed
    monkeypatch.setitem(sys.modules, "mcap", None)
    monkeypatch.setitem(sys.modules, "mcap.writer", None)
    out = tmp_path / "x.mcap"
    status, res = run(capsys, "export", xsens_log, "--protocol", "xsens", "-o", out)
    assert status == 1 and "pip install 'orientbridge[mcap]'" in res.err
    assert not out.exists()


def test_protocol_auto_detects_it(tmp_path, capsys):
    capture = FIRMWARE / "bno08x-rvc" / "captures" / "synthetic_stream.bin"
    out = tmp_path / "auto.jsonl"
    status, res = run(capsys, "export", capture, "--protocol", "auto", "-o", out)
    assert status == 0 and "bno08x-rvc" in res.err
    assert {json.loads(x)["protocol"] for x in out.read_text().splitlines()} == {"bno08x-rvc"}
    noise = tmp_path / "noise.bin"
    noise.write_bytes(bytes(range(256)) * 4)
    status, res = run(capsys, "export", noise, "--protocol", "auto", "-o", tmp_path / "n.csv")
    assert status == 1 and "--protocol NAME" in res.err


def test_header_protocol_is_the_default(xsens_log, tmp_path, capsys):
    out = tmp_path / "x.jsonl"
    status, _ = run(capsys, "export", xsens_log, "-o", out)
    assert status == 0 and len(out.read_text().splitlines()) == 501
    assert math.isclose(json.loads(out.read_text().splitlines()[-1])["t"], 5.0)


class FakeTty:
    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, text):
        self.text += text

    def flush(self):
        pass


def test_progress_bar_only_on_a_terminal_and_only_for_long_jobs(monkeypatch):
    from orientbridge.export import progress

    clock = {"now": 100.0}
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock["now"])
    tty = FakeTty()
    bar = progress.ProgressBar("export x", stream=tty)
    bar(10, 100)  # a job done within 0.5 s draws nothing
    assert tty.text == ""
    clock["now"] += 1.0
    bar.phase = "writing"
    bar(50, 100)
    assert "export x writing" in tty.text and " 50.0%" in tty.text
    bar.close()
    assert tty.text.endswith("\r\x1b[K")
    pipe = FakeTty()
    pipe.isatty = lambda: False
    quiet = progress.ProgressBar("export x", stream=pipe)
    clock["now"] += 5.0
    quiet(50, 100)
    quiet.close()
    assert pipe.text == ""


@pytest.mark.parametrize("suffix", [".parquet", ".mcap"])
def test_a_failed_last_write_still_closes_the_file(xsens_log, tmp_path, suffix, monkeypatch):
    """A full disk at the end (the last row group, the MCAP summary) raises as it is, and the
    output file is closed all the same."""
    import errno

    from orientbridge.export.chunks import LogChunks
    from orientbridge.export.writer import WRITERS, WriteOptions, writer_class

    def full(*_args, **_kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    if suffix == ".parquet":
        pq = pytest.importorskip("pyarrow.parquet")
        monkeypatch.setattr(pq.ParquetWriter, "write_table", full)
    else:
        pytest.importorskip("zstandard")
        from orientbridge.export.mcap_records import McapFile

        monkeypatch.setattr(McapFile, "finish", full)
    log = LogChunks(xsens_log, "xsens", keep_records=suffix == ".mcap")
    writer = writer_class(WRITERS[suffix][0])(str(tmp_path / f"x{suffix}"), log, WriteOptions())
    for chunk in log:  # a short log: its rows are all in the last row group
        writer.write(chunk)
    with pytest.raises(OSError, match="No space left"):
        writer.close()
    if suffix == ".parquet":
        assert writer._writer is not None and not writer._writer.is_open
    else:
        assert writer._stream.closed
