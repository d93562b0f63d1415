"""Flat memory: decoding and writing a log many chunks long takes no more memory (traced
Python and numpy allocations) for a log three times as long."""

import io
import tracemalloc

import pytest

from orientbridge.export import chunks
from orientbridge.export.writer import WriteOptions, writer_class
from orientbridge.imusim.synth_log import write_synth_log
from orientbridge.plot.summary import PlotSummary

CHUNK = 1 << 15  # the logs below are 30 to 300 chunks long


class Sink(io.RawIOBase):
    """A binary stream that forgets what it is given."""

    def writable(self):
        return True

    def write(self, data):
        return len(data)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("flat")
    out = {}
    for name, seconds in (("short", 40.0), ("long", 120.0)):
        for suffix in (".oblog", ".bin"):
            path = folder / f"{name}{suffix}"
            write_synth_log(path, "xsens", seconds, 200.0, garbage=0.01, max_split=100)
            out[name, suffix] = path
    return out


def peak(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def export(path, fmt, tmp_path):
    log = chunks.LogChunks(path, "xsens", keep_records=fmt == "mcap")
    target = str(tmp_path / f"out.{fmt}") if fmt == "mcap" else Sink()
    writer = writer_class(fmt)(target, log, WriteOptions())
    for chunk in log:
        writer.write(chunk)
    writer.close()


def plot_summary(path):
    summary = PlotSummary()
    for chunk in chunks.LogChunks(path, "xsens"):
        summary.add(chunk.t_ns, chunk.batch.q, chunk.batch.seq)
        summary.add_errors(chunk.errors)
    summary.finish()


@pytest.mark.parametrize("suffix", [".oblog", ".bin"])
@pytest.mark.parametrize("what", ["jsonl", "csv", "mcap", "plot"])
def test_memory_does_not_grow_with_the_log(logs, suffix, what, tmp_path, monkeypatch):
    monkeypatch.setattr(chunks, "CHUNK_BYTES", CHUNK)
    if what == "plot":
        monkeypatch.setattr("orientbridge.plot.summary.RAW_LIMIT", 1000)
        run = plot_summary
    else:
        run = lambda path: export(path, what, tmp_path)  # noqa: E731
    short = peak(lambda: run(logs["short", suffix]))
    long = peak(lambda: run(logs["long", suffix]))
    assert long < short * 1.10 + (256 << 10), f"{what}: {short} -> {long} bytes"


def _gzipped(path, folder):
    import gzip

    out = folder / f"{path.name}.gz"
    if not out.exists():
        with open(path, "rb") as f, gzip.open(out, "wb", compresslevel=1) as g:
            while block := f.read(1 << 20):
                g.write(block)
    return out


@pytest.mark.parametrize("suffix", [".oblog", ".bin"])
def test_a_gzipped_log_is_read_in_flat_memory(logs, suffix, tmp_path_factory, monkeypatch):
    """A ``.gz`` log is decompressed as it is read: memory does not follow its length."""
    monkeypatch.setattr(chunks, "CHUNK_BYTES", CHUNK)
    monkeypatch.setattr("orientbridge.plot.summary.RAW_LIMIT", 1000)
    folder = tmp_path_factory.mktemp("gz")
    short = _gzipped(logs["short", suffix], folder)
    long = _gzipped(logs["long", suffix], folder)
    first = peak(lambda: plot_summary(short))
    second = peak(lambda: plot_summary(long))
    assert second < first * 1.10 + (256 << 10), f"{first} -> {second} bytes"
