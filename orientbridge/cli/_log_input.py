"""The log a command reads (replay, export, plot): one FILE or several read as one, and the
``--from`` / ``--to`` time window.

Several files (the parts of a split recording, ``run_*.oblog``) are read as one log in the
order given, with time continuous across them (`orientbridge.logs.open_logs`).

A bound is seconds since the log started (``--from 90``, ``--to 95.5``) or, for a log whose
header knows its wall-clock start, an ISO 8601 time (``--from 2026-01-01T12:00:00Z``; no
zone: UTC). Only that part of the log is read: a ``.oblog`` is bisected by time, a raw
capture starts at the byte of that wire time.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

from orientbridge.cli.common import CliError

EXAMPLE = "--from 90 --to 95.5 (seconds since the log started) or --from 2026-01-01T12:00:00Z"


def take_files(args) -> list[str]:
    """The FILE arguments; ``args.file`` becomes the first (for detection, header, messages)
    and ``args.label`` the name to show ("run_000.oblog (+3 files)")."""
    files = args.file if isinstance(args.file, list) else [args.file]
    args.files, args.file = files, files[0]
    args.label = files[0] if len(files) == 1 else f"{files[0]} (+{len(files) - 1} files)"
    return files


def add_window_arguments(p) -> None:
    p.add_argument(
        "--from",
        dest="start",
        metavar="S",
        help="start at S seconds since the log started, or at an ISO time (2026-01-01T12:00:00Z)",
    )
    p.add_argument("--to", dest="stop", metavar="S", help="end at S seconds (or an ISO time)")


def parse_bound(text: str | float | None, flag: str, start_wall_ns: int | None) -> float | None:
    """Seconds since the log started for ``text`` (None: no bound); refused with an example."""
    if text is None:
        return None
    try:
        seconds = float(text)
    except ValueError:
        seconds = None
    if seconds is not None:
        if math.isnan(seconds) or math.isinf(seconds):
            raise CliError(f"{flag} must be a number of seconds, got {text}; e.g. {flag} 1.5")
        return seconds
    try:
        when = datetime.fromisoformat(str(text))
    except ValueError:
        raise CliError(
            f"{flag} {text!r} is neither seconds nor an ISO time; e.g. {EXAMPLE}"
        ) from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    if start_wall_ns is None:
        raise CliError(
            f"{flag} {text}: this log does not know when it started (a raw capture, or an old "
            f"header); give seconds since its start instead, e.g. {flag} 90"
        )
    epoch_ns = round(when.timestamp() * 1e6) * 1000
    return (epoch_ns - start_wall_ns) / 1e9


def window(args, start_wall_ns: int | None) -> tuple[int | None, int | None]:
    """(start_ns, stop_ns) of ``--from``/``--to`` (ns since the log started)."""
    start = parse_bound(getattr(args, "start", None), "--from", start_wall_ns)
    stop = parse_bound(getattr(args, "stop", None), "--to", start_wall_ns)
    if start is not None and stop is not None and stop <= start:
        raise CliError(f"--to {stop:g} is not after --from {start:g}; swap them")
    to_ns = lambda s: None if s is None else round(s * 1e9)  # noqa: E731
    return to_ns(start), to_ns(stop)
