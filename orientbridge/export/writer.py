"""The writer interface of the export formats: one module per format, fed chunks of arrays.

A format is a `ChunkWriter` subclass registered in `WRITERS` by output suffix: ``open`` it on
the output and the `LogChunks` being read, ``write`` each `Chunk` as it comes (then it is let
go), ``close`` to finish the file; it returns what was written (rows, or messages per topic).
A writer whose format keeps the serial bytes (MCAP's raw topic) sets ``wants_records``.
Adding a format is one module: the class and a line in `WRITERS`.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import BinaryIO, ClassVar

from orientbridge.export.chunks import Chunk, LogChunks


@dataclass(frozen=True)
class WriteOptions:
    """What the formats may be asked for: the Euler sequence of CSV/Parquet angle columns and
    the MCAP tf frames."""

    euler_seq: str = "ZYX"
    parent_frame: str = "world"
    child_frame: str = "imu_link"


class ChunkWriter(ABC):
    """Writes one output file (or stream) from the chunks of a log."""

    #: the pip extra the format needs ("mcap"), and the module it needs from it
    extra: ClassVar[str | None] = None
    extra_module: ClassVar[str | None] = None
    #: True when `Chunk.records` (the raw serial records) are needed
    wants_records: ClassVar[bool] = False

    def __init__(self, out: str | BinaryIO, log: LogChunks, options: WriteOptions):
        self.log = log
        self.options = options
        self.rows = 0

    @abstractmethod
    def write(self, chunk: Chunk) -> None:
        """Append the samples (and records) of ``chunk``."""

    def close(self) -> dict[str, int]:
        """Finish the output; what was written (default: {"rows": N})."""
        return {"rows": self.rows}


#: Output suffix -> (format name, "module:Class").
WRITERS: dict[str, tuple[str, str]] = {
    ".mcap": ("mcap", "orientbridge.export.mcap_file:McapWriter"),
    ".csv": ("csv", "orientbridge.export.csv_file:CsvWriter"),
    ".jsonl": ("jsonl", "orientbridge.export.jsonl_file:JsonlWriter"),
    ".parquet": ("parquet", "orientbridge.export.parquet_file:ParquetWriter"),
}


#: Formats whose output is a folder (no suffix names them: ``--format NAME``) -> "module:Class".
FOLDER_WRITERS: dict[str, str] = {
    "rosbag2": "orientbridge.export.rosbag2_file:Rosbag2Writer",
}


def writer_class(fmt: str) -> type[ChunkWriter]:
    """The writer class of format ``fmt`` (a name from `WRITERS` or `FOLDER_WRITERS`)."""
    targets = [t for name, t in WRITERS.values() if name == fmt]
    if fmt in FOLDER_WRITERS:
        targets.append(FOLDER_WRITERS[fmt])
    if not targets:
        raise ValueError(f"unknown export format {fmt!r}")
    module, cls = targets[0].split(":")
    return getattr(importlib.import_module(module), cls)
