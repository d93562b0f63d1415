"""Serial logs: the native ``.oblog`` format, raw captures, and a registry by file suffix.

`open_log` picks a reader for any file: a native log by its magic, a registered suffix (e.g.
``.tlog``), else a raw capture; ``.gz`` files are decompressed first (``.oblog.gz``,
``.bin.gz``). `create_log` picks a writer by suffix (``.oblog`` native, ``.bin`` raw).
Readers yield `Record` (t_ns since the log start or None, direction, bytes).

Adding a format: subclass `LogReader` / `LogWriter` and call `register_reader(".ext", Cls)` /
`register_writer(".ext", Cls)`, or declare them in the entry-point groups
``orientbridge.logs.readers`` / ``orientbridge.logs.writers`` (``ext = "pkg.mod:Cls"``, the name
without its dot). A module listed in `PLUGIN_MODULES` is imported the first time its suffix is
asked for; it defines ``LOG_READERS = {".ext": Cls}`` (or calls `register_reader`).
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path

from orientbridge.logs.base import (
    DIRECTIONS,
    NOTE,
    RX,
    TX,
    LogDamage,
    LogHeader,
    LogReader,
    LogWriter,
    Record,
)
from orientbridge.logs.gz import GzipOblogReader, GzipRawReader, is_gzip_oblog
from orientbridge.logs.oblog import OblogReader, OblogWriter, is_oblog, new_header
from orientbridge.logs.raw import RawReader, RawWriter

__all__ = [
    "DIRECTIONS",
    "NOTE",
    "RX",
    "TX",
    "GzipOblogReader",
    "GzipRawReader",
    "LogDamage",
    "LogHeader",
    "LogReader",
    "LogWriter",
    "OblogReader",
    "OblogWriter",
    "RawReader",
    "RawWriter",
    "Record",
    "create_log",
    "new_header",
    "open_log",
    "open_logs",
    "register_reader",
    "register_writer",
]

READERS: dict[str, type[LogReader]] = {".oblog": OblogReader, ".bin": RawReader}
WRITERS: dict[str, type[LogWriter]] = {".oblog": OblogWriter, ".bin": RawWriter}
#: Modules that may provide a reader for a suffix (``LOG_READERS``), tried in order on first use.
PLUGIN_MODULES: dict[str, tuple[str, ...]] = {
    ".tlog": ("orientbridge.protocols.mavlink.tlog",),  # the mavlink protocol's TlogReader
}
_entry_points_loaded = False


def register_reader(suffix: str, cls: type[LogReader]) -> None:
    """Read files ending in ``suffix`` (e.g. ``".tlog"``) with ``cls(path)``."""
    READERS[suffix.lower()] = cls


def register_writer(suffix: str, cls: type[LogWriter]) -> None:
    """Write files ending in ``suffix`` with ``cls(path, header)``."""
    WRITERS[suffix.lower()] = cls


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    from importlib.metadata import entry_points  # 25 ms and a scan of site-packages: on demand

    groups = (("orientbridge.logs.readers", READERS), ("orientbridge.logs.writers", WRITERS))
    for group, table in groups:
        for ep in entry_points(group=group):
            table.setdefault("." + ep.name.lstrip(".").lower(), ep.load())


def _reader_for_suffix(suffix: str) -> type[LogReader] | None:
    if suffix not in READERS:  # an entry point never replaces a built-in reader (setdefault)
        _load_entry_points()
    for name in PLUGIN_MODULES.get(suffix, ()) if suffix not in READERS else ():
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        for ext, cls in getattr(module, "LOG_READERS", {}).items():
            READERS.setdefault(ext.lower(), cls)
        if suffix in READERS:
            break
    return READERS.get(suffix)


def open_log(path: str | os.PathLike) -> LogReader:
    """A reader for ``path``: native by magic, else by suffix, else a raw capture.

    A ``.oblog`` without the magic raises ValueError (damaged beyond use, or misnamed).
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder, not a log file")
    if path.exists() and not path.is_file():  # a serial port (/dev/ttyUSB0), a pipe ...
        raise ValueError(
            f"{path} is a device, not a log file; to read it live, type: orientbridge stream "
            f"--port {path} --protocol NAME"
        )
    if not path.is_file():
        raise FileNotFoundError(f"no such log file: {path}")
    if is_oblog(path):
        return OblogReader(path)
    suffix = path.suffix.lower()
    if suffix == ".gz":  # peel the compression off, as can.io does
        return GzipOblogReader(path) if is_gzip_oblog(path) else GzipRawReader(path)
    cls = _reader_for_suffix(suffix)
    return (cls or RawReader)(path)


def create_log(
    path: str | os.PathLike,
    *,
    split_bytes: int | None = None,
    split_seconds: float | None = None,
    **header_fields,
) -> LogWriter:
    """A writer for ``path`` chosen by suffix; header fields as in `LogHeader`.

    ``split_bytes`` / ``split_seconds``: write ``run_000.oblog``, ``run_001.oblog``, ... each at
    most that large or long (`orientbridge.logs.split.SplitLogWriter`).
    """
    _load_entry_points()
    suffix = Path(path).suffix.lower()
    cls = WRITERS.get(suffix)
    if cls is None:
        known = ", ".join(sorted(WRITERS))
        what = suffix or "(no suffix)"
        raise ValueError(f"cannot write logs ending in {what!r}; name the file *.oblog ({known})")
    header = new_header(**header_fields)
    if split_bytes is None and split_seconds is None:
        return cls(path, header)
    from orientbridge.logs.oblog import RECORD_OVERHEAD
    from orientbridge.logs.split import SplitLogWriter

    overhead = RECORD_OVERHEAD if cls is OblogWriter else 0
    return SplitLogWriter(path, header, cls, split_bytes, split_seconds, overhead)


def open_logs(paths) -> LogReader:
    """One reader for one or several log files (several: read as one log in the order given,
    with time continuous; see `orientbridge.logs.split.MultiLogReader`)."""
    paths = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    if len(paths) == 1:
        return open_log(paths[0])
    from orientbridge.logs.split import MultiLogReader

    return MultiLogReader(paths, open_log)
