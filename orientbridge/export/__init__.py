"""Export a recorded log to the tools robotics people use: MCAP (Foxglove), CSV, JSON Lines,
Parquet.

`export_log(path, out, protocol)` reads the log chunk by chunk (`LogChunks`) and hands each
chunk to the writer of the format its suffix names (`orientbridge.export.writer.WRITERS`), so
memory stays bounded whatever the log's length. A damaged log exports what was valid; the
damage is returned in the `ExportReport` (and written into MCAP's metadata and log topic).
MCAP needs the ``mcap`` extra, Parquet the ``parquet`` extra.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from orientbridge.export.chunks import Chunk, LogChunks
from orientbridge.export.decode import DecodedLog, decode_log
from orientbridge.export.writer import FOLDER_WRITERS, WRITERS, WriteOptions, writer_class
from orientbridge.logs import LogDamage
from orientbridge.protocols import ParserStats, ResolvedProtocol

__all__ = [
    "FORMATS",
    "Chunk",
    "DecodedLog",
    "ExportReport",
    "LogChunks",
    "decode_log",
    "export_log",
    "format_for",
]

#: Output suffix -> format name.
FORMATS = {suffix: name for suffix, (name, _) in WRITERS.items()}


@dataclass
class ExportReport:
    """What an export wrote (``messages`` per MCAP topic; rows for CSV/JSONL) and found wrong."""

    path: str
    fmt: str
    protocol: str
    samples: int
    timed: bool
    stats: ParserStats
    damage: list[LogDamage] = field(default_factory=list)
    messages: dict[str, int] = field(default_factory=dict)


def format_for(path: str | os.PathLike, fmt: str | None = None) -> str:
    """The export format: ``fmt`` when given (e.g. ``rosbag2``, whose output is a folder),
    else the one ``path``'s suffix names; ValueError for an unknown one."""
    if fmt is not None:
        known = sorted({*FORMATS.values(), *FOLDER_WRITERS})
        if fmt not in known:
            raise ValueError(f"unknown export format {fmt!r}; use one of {', '.join(known)}")
        return fmt
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        known = ", ".join(f"OUT{s}" for s in FORMATS)
        raise ValueError(f"cannot export to {suffix or 'a file without suffix'}; name it {known}")
    return FORMATS[suffix]


def export_log(
    path: str | os.PathLike,
    out: str | os.PathLike,
    protocol: str | ResolvedProtocol | None = None,
    *,
    euler_seq: str = "ZYX",
    parent_frame: str = "world",
    child_frame: str = "imu_link",
    start_ns: int | None = None,
    stop_ns: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    log: LogChunks | None = None,
    fmt: str | None = None,
) -> ExportReport:
    """Decode ``path`` with ``protocol`` and write ``out`` (.mcap, .csv, .jsonl or .parquet,
    or the format ``fmt`` names: ``rosbag2`` writes the folder ``out``).

    ``start_ns``/``stop_ns``: only that window of the log (ns since it started). ``log``: an
    already opened `LogChunks` to read instead of ``path`` (e.g. several files as one).
    """
    fmt = format_for(out, fmt)
    cls = writer_class(fmt)
    if cls.extra_module is not None:  # refuse before decoding a long file
        from orientbridge.extras import require

        require(cls.extra_module, cls.extra, f"{fmt.upper()} export")
    if log is None:
        log = LogChunks(
            path, protocol, keep_records=cls.wants_records, start_ns=start_ns, stop_ns=stop_ns,
            progress=progress,
        )  # fmt: skip
    options = WriteOptions(euler_seq, parent_frame, child_frame)
    writer = cls(os.fspath(out), log, options)
    try:
        for chunk in log:
            writer.write(chunk)
    finally:
        written = writer.close()
    messages = written if fmt in ("mcap", "rosbag2") else {}
    return ExportReport(
        os.fspath(out), fmt, log.protocol, log.samples, log.timed, log.stats, list(log.damage),
        messages,
    )  # fmt: skip
