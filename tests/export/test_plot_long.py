"""Plots of long logs: read chunk by chunk, curves as a per-column envelope, and the marks
(gimbal-lock spans, dropouts, errors) the same as computed over the whole log at once."""

import numpy as np
import pytest

from orientbridge.export import chunks, decode_log
from orientbridge.imusim.synth_log import write_synth_log
from orientbridge.logs import RX, create_log, open_log
from orientbridge.plot import summary as summary_mod
from orientbridge.plot.summary import PlotSummary
from orientbridge.plot.timeline import dropouts, spans
from orientbridge.rotation import gimbal_margin


@pytest.fixture(scope="module")
def long_log(tmp_path_factory):
    """60 s of an Xsens at 100 Hz over the zenith, with two gaps and a corrupt frame."""
    folder = tmp_path_factory.mktemp("long")
    clean = folder / "clean.oblog"
    write_synth_log(clean, "xsens", 60.0, 100.0, motion="zenith-pass", seed=2, garbage=0.01)
    path = folder / "long.oblog"
    with open_log(clean) as log, create_log(path, protocol="xsens") as out:
        for k, r in enumerate(log):
            t = r.t_ns / 1e9
            if 20.0 <= t < 20.5 or 41.0 <= t < 41.05:
                continue  # dropouts
            data = bytearray(r.data)
            if r.direction == RX and k == 3000:
                data[-1] ^= 0xFF
            out.write(r.direction, bytes(data), r.t_ns)
    return path


def gather(path, raw_limit, chunk_bytes, monkeypatch):
    monkeypatch.setattr(summary_mod, "RAW_LIMIT", raw_limit)
    monkeypatch.setattr(chunks, "CHUNK_BYTES", chunk_bytes)
    summary = PlotSummary("ZYX", 5.0)
    for chunk in chunks.LogChunks(path, "xsens"):
        summary.add(chunk.t_ns, chunk.batch.q, chunk.batch.seq, "ENU/FLU")
        summary.add_errors(chunk.errors)
    return summary.finish()


@pytest.mark.parametrize("chunk_bytes", [997, 1 << 18])
def test_marks_equal_the_whole_log_computation(long_log, chunk_bytes, monkeypatch):
    whole = decode_log(long_log, "xsens")
    t = whole.t_ns / 1e9
    q = np.array([s.q for s in whole.samples])
    got = gather(long_log, 500, chunk_bytes, monkeypatch)
    assert got.envelope is not None and got.count == len(t)
    assert got.lock_spans == spans(t, np.degrees(gimbal_margin(q, "ZYX")) < 5.0)
    assert len(got.lock_spans) >= 10
    want = dropouts(t, [s.seq for s in whole.samples])
    # the two gaps, and the frame lost to the corrupt byte
    assert got.dropouts == want and len(want) == 3 and got.dropout_count == 3
    assert sum(e.checksum_errors for e in got.errors) == whole.stats.checksum_errors == 1


def test_the_envelope_keeps_a_one_sample_spike(long_log, monkeypatch):
    got = gather(long_log, 500, 4096, monkeypatch)
    env = got.envelope
    assert 1500 <= len(env.lo) <= 3000  # about a pixel per column
    whole = decode_log(long_log, "xsens")
    dt_ms = np.diff(whole.t_ns) / 1e6
    assert np.nanmax(env.hi[:, 7]) == pytest.approx(dt_ms.max())  # the 500 ms gap
    assert np.nanmin(env.lo[:, 7]) == pytest.approx(dt_ms.min())
    q = np.array([s.q for s in whole.samples])
    for k in range(4):  # every component's extremes survive (up to the sign choice)
        top = max(np.nanmax(env.hi[:, k]), -np.nanmin(env.lo[:, k]))
        assert top == pytest.approx(np.abs(q[:, k]).max(), abs=1e-9)


def test_a_long_plot_is_drawn_and_says_so(long_log, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib", reason="the plot extra (matplotlib) is not installed")
    from orientbridge.plot import plot_file

    monkeypatch.setattr(summary_mod, "RAW_LIMIT", 500)
    out = tmp_path / "long.png"
    drawn = plot_file(long_log, out, "xsens")
    assert drawn["envelope"] and drawn["samples"] > 5000 and len(drawn["dropouts"]) == 3
    assert out.stat().st_size > 50_000


def test_the_marks_are_an_artist_per_kind_whatever_their_number(long_log, tmp_path, monkeypatch):
    """Lock spans and error marks are drawn as one collection each: an artist per mark grew
    the plot's memory with the log (a long log has one in almost every pixel column)."""
    pytest.importorskip("matplotlib", reason="the plot extra (matplotlib) is not installed")
    from orientbridge.plot import figure, plot_file

    made = []
    real = figure._figure
    monkeypatch.setattr(figure, "_figure", lambda **kw: made.append(real(**kw)) or made[-1])
    monkeypatch.setattr(summary_mod, "RAW_LIMIT", 500)
    drawn = plot_file(long_log, tmp_path / "long.png", "xsens")
    marks = len(drawn["lock_spans"]) + len(drawn["errors"])
    assert marks > 30
    _, ax_e, ax_dt = made[0].axes
    for ax in (ax_e, ax_dt):  # curves, legend entries, the 3 dropouts' shading, 1 per kind
        assert len(ax.lines) + len(ax.collections) + len(ax.patches) <= 10
    labels = ax_dt.get_legend_handles_labels()[1]
    assert "checksum errors (1)" in labels and any(s.startswith("skipped bytes") for s in labels)
    # the marks are all there, in the collections
    assert sum(len(c.get_paths()) for c in ax_e.collections) >= 10  # lock spans
    assert sum(len(c.get_paths()) for c in ax_dt.collections) > 20  # error marks
