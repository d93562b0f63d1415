"""Sample outputs: JSON Lines (the binding format), CSV, and a live terminal table.

Every output has ``write(sample, t)`` (``t`` seconds since the stream or log started, None for
raw captures) and ``close()``. `make_output` builds one by name.
"""

from __future__ import annotations

from typing import TextIO

from orientbridge.output.records import (
    CSV_COLUMNS,
    JSONL_KEYS,
    csv_columns,
    csv_row,
    sample_record,
)
from orientbridge.output.writers import CsvOutput, JsonlOutput

__all__ = [
    "CSV_COLUMNS",
    "FORMATS",
    "JSONL_KEYS",
    "CsvOutput",
    "JsonlOutput",
    "LiveTable",
    "csv_columns",
    "csv_row",
    "make_output",
    "sample_record",
]

FORMATS = ("table", "jsonl", "csv")


def make_output(
    fmt: str, stream: TextIO, flush_every: int = 1, euler_seq: str = "ZYX", **table_options
):
    """The output ``fmt`` (one of `FORMATS`) writing to ``stream``; other options go to the
    table. ``euler_seq``: the sequence of the table's and the CSV's Euler columns.

    ``flush_every``: lines between flushes of JSONL/CSV (1 for live pipes, more for files).
    """
    if fmt == "jsonl":
        return JsonlOutput(stream, flush_every)
    if fmt == "csv":
        return CsvOutput(stream, flush_every, euler_seq)
    if fmt == "table":
        from orientbridge.output.table import LiveTable

        return LiveTable(stream, euler_seq=euler_seq, **table_options)
    raise ValueError(f"unknown output format {fmt!r}; use one of {', '.join(FORMATS)}")


def __getattr__(name: str):
    # the live table is imported when it is asked for: the log commands never draw one
    if name == "LiveTable":
        from orientbridge.output.table import LiveTable

        return LiveTable
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
