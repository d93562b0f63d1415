"""Parquet export: the CSV's columns, typed, read back by pandas and by polars (two readers
that share no code with the writer's pyarrow calls beyond the file format)."""

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.export import export_log
from orientbridge.imusim.synth_log import write_synth_log
from orientbridge.output.records import csv_columns

pd = pytest.importorskip("pandas")
pq = pytest.importorskip("pyarrow.parquet", reason="the parquet extra (pyarrow) is not installed")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """One log (a factory-fresh witmotion: sensors carried from earlier packets, the first
    sample before any magnetometer packet, no time packets) as CSV and Parquet, read in small
    chunks gathered into small row groups: several row groups of whole chunks."""
    from orientbridge.export import chunks, parquet_file

    folder = tmp_path_factory.mktemp("parquet")
    log = folder / "w.oblog"
    write_synth_log(log, "witmotion", 4.0, 200.0, seed=3, garbage=0.02, max_split=30)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(chunks, "CHUNK_BYTES", 4096)
        mp.setattr(parquet_file, "GROUP_ROWS", 100)
        for suffix in (".csv", ".parquet"):
            export_log(log, folder / f"w{suffix}", "witmotion", euler_seq="XYZ")
    return folder / "w.csv", folder / "w.parquet"


def test_pandas_reads_the_csv_columns_with_the_csv_values(exported):
    csv, parquet = exported
    want = pd.read_csv(csv)
    got = pd.read_parquet(parquet)
    assert list(got.columns) == csv_columns("XYZ") == list(want.columns)
    assert len(got) == len(want) > 700
    for name in want.columns:
        if want[name].dtype == object or name in ("device_euler_seq", "protocol"):
            assert got[name].astype(object).where(got[name].notna(), None).tolist() == (
                want[name].astype(object).where(want[name].notna(), None).tolist()
            ), name
        else:
            np.testing.assert_array_equal(got[name].to_numpy(float), want[name].to_numpy(float))


def test_types_row_groups_and_metadata(exported):
    _, parquet = exported
    f = pq.ParquetFile(parquet)
    schema = f.schema_arrow
    assert str(schema.field("seq").type) == "int64" and str(schema.field("qw").type) == "double"
    assert str(schema.field("protocol").type).startswith("dictionary<values=string")
    sizes = [f.metadata.row_group(k).num_rows for k in range(f.num_row_groups)]
    assert len(sizes) > 3 and sum(sizes) == f.metadata.num_rows
    assert all(n >= 100 for n in sizes[:-1])  # whole chunks up to GROUP_ROWS rows, then written
    meta = {k.decode(): v.decode() for k, v in schema.metadata.items()}
    assert meta["protocol"] == "witmotion" and meta["start_wall"].startswith("2026-01-01")
    assert meta["orientbridge_version"] and meta["timed"] == "true"


def test_polars_reads_it_too(exported):
    pl = pytest.importorskip("polars")
    csv, parquet = exported
    got = pl.read_parquet(parquet)
    want = pd.read_csv(csv)
    assert got.columns == list(want.columns)
    np.testing.assert_array_equal(got["t"].to_numpy(), want["t"].to_numpy())
    # absent values are nulls, as the CSV's cells: no time packets (device_t), and no
    # magnetometer packet yet before the first angle packet
    assert got["device_t"].null_count() == int(want["device_t"].isna().sum()) == len(want)
    assert got["mag_x"].null_count() == int(want["mag_x"].isna().sum()) == 1
    assert got["accel_x"].null_count() == 0 and got["device_euler_seq"].null_count() == 0
    assert set(got["protocol"].to_list()) == {"witmotion"}


def test_cli_writes_parquet_and_a_missing_extra_names_it(exported, tmp_path, capsys, monkeypatch):
    log = tmp_path / "x.oblog"
    write_synth_log(log, "xsens", 1.0, 100.0)
    out = tmp_path / "x.parquet"
    assert main(["export", str(log), "-o", str(out), "--quiet"]) == 0
    assert "wrote" in capsys.readouterr().err and pq.read_table(out).num_rows == 100
    import sys

    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    assert main(["export", str(log), "-o", str(tmp_path / "y.parquet"), "--quiet"]) == 1
    assert "pip install 'orientbridge[parquet]'" in capsys.readouterr().err


def test_samples_with_several_euler_sequences_and_nan_values_match_the_csv(tmp_path):
    """The streaming path's chunks (samples, not arrays): several Euler sequences in one chunk
    and a NaN where a value is present (both null in Parquet, empty cells in the CSV)."""
    from orientbridge.export.chunks import Chunk, LogChunks
    from orientbridge.export.csv_file import CsvWriter
    from orientbridge.export.parquet_file import ParquetWriter
    from orientbridge.export.writer import WriteOptions
    from orientbridge.protocols import Sample

    log_path = tmp_path / "x.oblog"
    write_synth_log(log_path, "xsens", 0.1, 100.0)
    q = (0.9, 0.1, -0.3, 0.2)
    samples = [
        Sample("text", q, 0, euler=(0.1, 0.2, 0.3), euler_seq="ZYX", seq=4, temp_c=21.5),
        Sample("text", q, 1, euler=(0.3, 0.2, 0.1), euler_seq="XYZ", seq=None, temp_c=None),
        Sample("text", q, 2, euler=None, accel=(float("nan"), 1.0, 2.0), status=7),
        Sample("text", q, 3, euler=(0.0, 0.5, 1.0), euler_seq="ZYX", temp_c=float("nan")),
    ]
    chunk = Chunk(np.array([s.t_ns for s in samples]), True, samples=samples)
    for cls, suffix in ((CsvWriter, ".csv"), (ParquetWriter, ".parquet")):
        writer = cls(str(tmp_path / f"x{suffix}"), LogChunks(log_path), WriteOptions())
        writer.write(chunk)
        writer.close()
    want = pd.read_csv(tmp_path / "x.csv")
    got = pd.read_parquet(tmp_path / "x.parquet")
    table = pq.read_table(tmp_path / "x.parquet")
    assert table["device_euler_seq"].to_pylist() == ["ZYX", "XYZ", None, "ZYX"]
    assert got["seq"].isna().tolist() == [False, True, True, True] and got["seq"][0] == 4
    for name in want.columns:
        if name not in ("device_euler_seq", "protocol"):
            np.testing.assert_array_equal(got[name].to_numpy(float), want[name].to_numpy(float))


def test_export_does_not_import_pandas(tmp_path):
    """pyarrow imports pandas (half a second) when handed numpy arrays; the writer hands it
    buffers, so an export starts as fast as pyarrow alone allows."""
    import subprocess
    import sys

    log = tmp_path / "x.oblog"
    write_synth_log(log, "xsens", 1.0, 100.0)
    code = (
        "import sys; from orientbridge.cli import main; "
        f"status = main(['export', {str(log)!r}, '-o', {str(tmp_path / 'x.parquet')!r}, "
        "'--quiet']); print(status, 'pandas' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["0", "False"]
