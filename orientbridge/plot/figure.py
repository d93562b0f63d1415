"""The plot of a decoded log (matplotlib, Agg backend): orientation, Euler angles, intervals.

Panels, sharing the time axis (s since the log started; wire-time estimate for raw captures):
1. quaternion components w, x, y, z (unitless);
2. Euler angles (deg) in the chosen sequence from the orientation core, with the spans where
   its gimbal-lock margin is below the band shaded red;
3. sample intervals (ms), dropouts marked (and shaded grey on every panel), checksum errors
   and skipped bytes as vertical lines.

A long log's curves are drawn as their per-column envelope (`orientbridge.plot.summary`): the
minimum and maximum of each column joined, so it looks like a short log's plot, spikes
included; the lock spans, dropouts and error marks are drawn where they are.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from orientbridge.extras import require
from orientbridge.plot.summary import PlotSummary
from orientbridge.plot.timeline import break_wraps, intervals
from orientbridge.rotation import quat_to_euler

QUAT_COLORS = ("#222222", "#d62728", "#2ca02c", "#1f77b4")  # w black, x red, y green, z blue
EULER_COLORS = ("#9467bd", "#ff7f0e", "#17becf")
LOCK_COLOR = "#ffb3b3"
DROPOUT_COLOR = "#d9d9d9"
#: Dropouts shaded at most (a very irregular stream would grey the whole plot).
MAX_SHADED = 100
#: legends right of the panels, off the data
LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.005, 1.0), "fontsize": 9, "borderaxespad": 0}
#: Vertices Agg strokes at a time when drawing an envelope: a zigzag crossing the panel in
#: every pixel column, stroked whole, takes ~40 MB of coverage cells (more as a longer log
#: fills the columns); in pieces, a few MB, and the joints differ by a few hundred pixels.
ENVELOPE_CHUNK = 1000


def _figure(**kw):
    """A matplotlib figure on an Agg canvas (no pyplot: no global figure list, no GUI)."""
    require("matplotlib", "plot", "orientbridge plot")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def _vlines(ax, xs, label: str | None = None, **style) -> None:
    """Vertical lines across ``ax`` at data ``xs``, as one collection: a long log has a mark
    in almost every pixel column, and an artist each (as ``axvline`` makes) costs ~10 KB and
    its own draw call. ``label``: the legend's entry, a line of that style."""
    from matplotlib.collections import LineCollection

    if not len(xs):
        return
    xs = np.asarray(xs, dtype=float)
    segments = np.zeros((len(xs), 2, 2))
    segments[:, :, 0] = xs[:, None]
    segments[:, 1, 1] = 1.0
    lines = LineCollection(segments, transform=ax.get_xaxis_transform(), **style)
    ax.add_collection(lines, autolim=False)
    ax.update_datalim(np.column_stack((xs, np.zeros(len(xs)))), updatey=False)
    if label:  # a collection's legend entry is drawn as a dashed line: ends cut square
        ax.plot([], [], label=label, **style)


def _vspans(ax, spans, **style) -> None:
    """Shaded spans (start, end) across ``ax``, as one collection (see `_vlines`)."""
    from matplotlib.collections import PolyCollection

    if not len(spans):
        return
    spans = np.asarray(spans, dtype=float)
    a, b = spans[:, 0], spans[:, 1]
    zero, one = np.zeros_like(a), np.ones_like(a)
    corners = np.stack([np.column_stack(xy) for xy in ((a, zero), (a, one), (b, one), (b, zero))])
    verts = corners.transpose(1, 0, 2)  # (span, corner, xy)
    ax.add_collection(
        PolyCollection(verts, transform=ax.get_xaxis_transform(), **style), autolim=False
    )
    ax.update_datalim(np.column_stack((spans.ravel(), np.zeros(spans.size))), updatey=False)


@dataclass
class LogInfo:
    """What the plot's titles say about the log."""

    name: str
    protocol: str
    stats: object
    damage: int
    timed: bool
    baud: int


def plot_log(
    summary: PlotSummary,
    info: LogInfo,
    out: str | os.PathLike,
    *,
    title: str | None = None,
) -> dict:
    """Draw ``summary`` (gathered from a log) into ``out`` (.png, .svg, .pdf).

    Returns what was drawn: sample count, dropouts, lock spans, error events.
    """
    fig = _figure(figsize=(13, 8.5), layout="constrained")
    euler_seq, lock_band_deg = summary.euler_seq, summary.lock_band_deg
    raw = summary.raw
    ax_q, ax_e, ax_dt = fig.subplots(3, 1, sharex=True, height_ratios=(1.0, 1.2, 0.8))
    name = title or info.name
    s = info.stats
    fig.suptitle(f"{name}  —  protocol {info.protocol}", fontsize=13, fontweight="bold")
    drawn_as = "" if raw is not None else ", drawn as per-pixel min/max"
    ax_q.text(
        0.5,
        1.13,
        f"{summary.count} samples, {summary.rate:.1f} Hz, {s.checksum_errors} checksum errors, "
        f"{s.skipped_bytes} bytes skipped, {info.damage} damaged log stretches{drawn_as}",
        transform=ax_q.transAxes,
        ha="center",
        fontsize=10,
    )
    if raw is not None:
        t, q, _ = raw
        angles = quat_to_euler(q, euler_seq, degrees=True)[0] if len(q) else np.zeros((0, 3))
        for k, (label, color) in enumerate(zip("wxyz", QUAT_COLORS, strict=True)):
            ax_q.plot(t, q[:, k], color=color, lw=1.2, label=f"q{label}")
    else:
        env = summary.envelope
        x = np.repeat(env.t + env.width / 2, 2)
        for k, (label, color) in enumerate(zip("wxyz", QUAT_COLORS, strict=True)):
            ax_q.plot(x, _zigzag(env, k), color=color, lw=1.0, label=f"q{label}")
    ax_q.set_ylabel("quaternion (unitless)")
    ax_q.set_ylim(-1.08, 1.08)
    ax_q.legend(**LEGEND)
    ax_q.set_title(
        f"orientation q = (w, x, y, z), body to world ({summary.frame or 'no samples'}); "
        "sign kept continuous (q and -q are one rotation)",
        fontsize=10,
    )

    lock = summary.lock_spans
    merged = _merged(lock, _pixel(summary))
    _vlines(ax_e, [a for a, b in merged if b - a < 1e-9], color=LOCK_COLOR, lw=2, zorder=0)
    _vspans(ax_e, [(a, b) for a, b in merged if b - a >= 1e-9], color=LOCK_COLOR, zorder=0, lw=0)
    labels = _euler_labels(euler_seq)
    if raw is not None:
        for k in range(3):
            tk, ak = break_wraps(t, angles[:, k])
            ax_e.plot(tk, ak, color=EULER_COLORS[k], lw=1.2, marker=".", ms=1.5, label=labels[k])
    else:
        for k in range(3):
            ax_e.plot(x, _zigzag(env, 4 + k), color=EULER_COLORS[k], lw=1.0, label=labels[k])
    if lock:
        ax_e.axvspan(np.nan, np.nan, color=LOCK_COLOR, label=f"gimbal lock (< {lock_band_deg:g}°)")
    ax_e.set_ylabel("angle (deg)")
    ax_e.set_ylim(-190, 190)
    ax_e.set_yticks(range(-180, 181, 90))
    if summary.count:  # an empty range has no angles to label
        ax_e.legend(**LEGEND)
    kind = "intrinsic" if euler_seq.isupper() else "extrinsic"
    ax_e.set_title(f"Euler angles {euler_seq} ({kind})", fontsize=10)

    drops = summary.dropouts
    if summary.count > 1:
        if raw is not None:
            dt_ms = intervals(t) * 1e3
            ax_dt.plot(t[1:], dt_ms, ".", ms=2.5, color="#1f77b4", label="interval")
            top, median = float(np.max(dt_ms)), float(np.median(dt_ms))
        else:
            ax_dt.plot(x, _zigzag(env, 7), "-", lw=0.8, color="#1f77b4", label="interval")
            top = float(np.nanmax(env.hi[:, 7]))
            median = float(np.nanmedian((env.lo[:, 7] + env.hi[:, 7]) / 2))
        shaded = [(d.start, d.end) for d in drops[:MAX_SHADED]]  # markers show the rest
        for ax in (ax_q, ax_e, ax_dt):  # gaps shaded on every panel
            _vspans(ax, shaded, color=DROPOUT_COLOR, zorder=0, lw=0)
        if drops:
            more = summary.dropout_count - len(drops)
            counted = f"{summary.dropout_count}" + (f", {len(drops)} longest shown" if more else "")
            ax_dt.plot(
                [d.end for d in drops],
                [(d.end - d.start) * 1e3 for d in drops],
                "v",
                color="#d62728",
                ms=6,
                label=f"dropout ({counted}, {summary.missing} samples missing)",
            )
        if median > 0 and top > 5 * median:
            ax_dt.set_yscale("log")  # dropouts far above, the regular beat still readable
            from matplotlib.ticker import FuncFormatter

            ax_dt.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        else:
            ax_dt.set_ylim(0, max(top * 1.25, 1e-3))
    errors = summary.errors
    pixel = _pixel(summary)
    bad = _columns([e.t_ns / 1e9 for e in errors if e.checksum_errors], pixel)
    skipped = _columns(
        [e.t_ns / 1e9 for e in errors if e.skipped_bytes and not e.checksum_errors], pixel
    )
    n_bad = sum(e.checksum_errors for e in errors)
    n_skipped = sum(e.skipped_bytes for e in errors)
    for times, style, label in (
        (skipped, {"color": "#ff7f0e", "ls": ":", "alpha": 0.8}, f"skipped bytes ({n_skipped} B)"),
        (bad, {"color": "#d62728", "ls": "-", "alpha": 0.7}, f"checksum errors ({n_bad})"),
    ):
        _vlines(ax_dt, times, lw=0.9, label=label, zorder=2, **style)
    ax_dt.set_ylabel("interval (ms)")
    if ax_dt.get_legend_handles_labels()[0]:  # an empty range has nothing to label
        ax_dt.legend(**LEGEND)
    ax_dt.set_title("sample intervals: dropouts and checksum errors", fontsize=10)
    if info.timed:
        ax_dt.set_xlabel("time since the log started (s)")
    else:
        ax_dt.set_xlabel(f"wire time, estimated at {info.baud} baud (s) — raw capture, no timing")
    for ax in (ax_q, ax_e, ax_dt):
        ax.grid(True, alpha=0.3)
    if summary.count > 1:
        ax_dt.set_xlim(summary.first_t, summary.last_t)
    from matplotlib import rc_context

    with rc_context({"agg.path.chunksize": ENVELOPE_CHUNK if raw is None else 0}):
        fig.savefig(out, dpi=110)
    return {
        "samples": summary.count,
        "dropouts": drops,
        "lock_spans": lock,
        "errors": errors,
        "envelope": raw is None,
    }


def _zigzag(env, k: int) -> np.ndarray:
    """Column k's minimum then maximum for each column: the line that covers what it spans."""
    out = np.empty(2 * len(env.lo))
    out[0::2], out[1::2] = env.lo[:, k], env.hi[:, k]
    return out


def _pixel(summary: PlotSummary) -> float:
    """About one pixel of the time axis (s); 0 for a short log (nothing merged)."""
    if summary.envelope is None or summary.first_t is None:
        return 0.0
    return summary.envelope.width


def _merged(spans, gap: float):
    """Spans closer than ``gap`` drawn as one (they share a pixel); all of them if gap is 0."""
    out = []
    for a, b in spans:
        if out and a - out[-1][1] <= gap:
            out[-1] = (out[-1][0], max(b, out[-1][1]))
        else:
            out.append((a, b))
    return out


def _columns(times, pixel: float):
    """Event times, one per pixel column when ``pixel`` > 0."""
    if not pixel:
        return times
    seen, out = set(), []
    for x in times:
        key = int(x // pixel)
        if key not in seen:
            seen.add(key)
            out.append(x)
    return out


def _euler_labels(seq: str) -> list[str]:
    if seq.upper() == "ZYX":
        names = ("yaw", "pitch", "roll")
        return [f"{n} ({a})" for n, a in zip(names, seq, strict=True)]
    return [f"{k} ({a})" for k, a in zip(("1st", "2nd", "3rd"), seq, strict=True)]


__all__ = ["plot_log"]
